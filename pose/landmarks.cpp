#include "pose/landmarks.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"

namespace reenact::pose {
namespace {

constexpr int kValuesPerLandmark = 5;  // x, y, z, visibility logit, presence logit

float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

void check_size(const std::vector<float>& v, size_t expected, const char* name, const char* shape) {
  if (v.size() != expected)
    throw Error(ErrorCode::kModel, std::string("landmark model output '") + name + "' has " + std::to_string(v.size()) +
                                       " values, expected " + shape + " = " + std::to_string(expected) +
                                       ": not a blazepose-lite/full/heavy model?");
}

// One landmark's refinement; false when MediaPipe would leave it (outside the map, weak peak).
bool refine_one(const float* hm, int lm, Eigen::Vector3f& p) {
  constexpr float kToHeatmap = static_cast<float>(kHeatmapSize) / kLandmarkInputSize;
  // int() truncates towards zero, as MediaPipe's implicit float → int conversion does.
  const int col = static_cast<int>(p.x() * kToHeatmap);
  const int row = static_cast<int>(p.y() * kToHeatmap);
  // MediaPipe tests `center_col >= hm_height` twice (a typo) instead of the row; we test the row.
  // It differs only for points up to 3 cells below the map, which MediaPipe refines on the edge.
  if (col < 0 || col >= kHeatmapSize || row < 0 || row >= kHeatmapSize) return false;
  constexpr int kHalf = (kHeatmapKernel - 1) / 2;
  float sum = 0, wcol = 0, wrow = 0, peak = 0;
  for (int r = std::max(0, row - kHalf); r < std::min(kHeatmapSize, row + kHalf + 1); ++r)
    for (int c = std::max(0, col - kHalf); c < std::min(kHeatmapSize, col + kHalf + 1); ++c) {
      const float h = hm[(r * kHeatmapSize + c) * kModelLandmarkCount + lm];
      sum += h;
      peak = std::max(peak, h);
      wcol += c * h;
      wrow += r * h;
    }
  if (!(peak >= kHeatmapMinConfidence && sum > 0)) return false;
  // Normalised cell index / 64 (no +0.5), back to crop px.
  p.x() = wcol / kHeatmapSize / sum * kLandmarkInputSize;
  p.y() = wrow / kHeatmapSize / sum * kLandmarkInputSize;
  return true;
}

}  // namespace

CropLandmarks decode_crop_landmarks(const std::vector<float>& ld_3d) {
  check_size(ld_3d, static_cast<size_t>(kModelLandmarkCount) * kValuesPerLandmark, "ld_3d", "39 x 5");
  CropLandmarks out;
  for (int i = 0; i < kModelLandmarkCount; ++i) {
    const float* v = ld_3d.data() + i * kValuesPerLandmark;
    out.xyz_px[i] = {v[0], v[1], v[2]};
    out.visibility[i] = sigmoid(v[3]);
    out.presence[i] = sigmoid(v[4]);
  }
  return out;
}

void refine_from_heatmap(const std::vector<float>& heatmap, CropLandmarks& landmarks) {
  check_size(heatmap, static_cast<size_t>(kHeatmapSize) * kHeatmapSize * kModelLandmarkCount, "activation_heatmap",
             "64 x 64 x 39");
  for (int i = 0; i < kModelLandmarkCount; ++i) refine_one(heatmap.data(), i, landmarks.xyz_px[i]);
}

std::array<Landmark, kModelLandmarkCount> project_landmarks(const CropLandmarks& crop, const Roi& roi) {
  const Affine2x3 m = crop_to_image(roi);
  std::array<Landmark, kModelLandmarkCount> out;
  for (int i = 0; i < kModelLandmarkCount; ++i) {
    const Eigen::Vector3f& p = crop.xyz_px[i];
    const Eigen::Vector2f xy = m.leftCols<2>() * p.head<2>() + m.col(2);
    // MediaPipe scales z like x: z/256 · rect width.
    out[i].image_px = {xy.x(), xy.y(), p.z() / kLandmarkInputSize * roi.side_px};
    out[i].visibility = crop.visibility[i];
    out[i].presence = crop.presence[i];
  }
  return out;
}

std::array<Eigen::Vector3f, kModelLandmarkCount> decode_world_landmarks(const std::vector<float>& world_3d,
                                                                       const Roi& roi) {
  check_size(world_3d, static_cast<size_t>(kModelLandmarkCount) * 3, "world_3d", "39 x 3");
  const float c = std::cos(roi.rotation_rad), s = std::sin(roi.rotation_rad);
  std::array<Eigen::Vector3f, kModelLandmarkCount> out;
  for (int i = 0; i < kModelLandmarkCount; ++i) {
    const float x = world_3d[3 * i], y = world_3d[3 * i + 1], z = world_3d[3 * i + 2];
    out[i] = {c * x - s * y, s * x + c * y, z};
  }
  return out;
}

PoseLandmarks decode_pose_landmarks(const std::vector<float>& ld_3d, const std::vector<float>& world_3d,
                                    const std::vector<float>& heatmap, const Roi& roi) {
  CropLandmarks crop = decode_crop_landmarks(ld_3d);
  if (!heatmap.empty()) refine_from_heatmap(heatmap, crop);
  const auto image = project_landmarks(crop, roi);
  const auto world = decode_world_landmarks(world_3d, roi);
  PoseLandmarks pose;
  for (int i = 0; i < kBodyLandmarkCount; ++i) {
    pose.body[i] = image[i];
    pose.world_m[i] = world[i];
  }
  for (int i = 0; i < kAuxLandmarkCount; ++i) pose.aux[i] = image[kBodyLandmarkCount + i];
  return pose;
}

Roi tracking_roi(const PoseLandmarks& pose) {
  return roi_from_alignment(pose.aux[0].image_px.head<2>(), pose.aux[1].image_px.head<2>());
}

cv::Mat segmentation_to_image(const std::vector<float>& mask, const Roi& roi, int width_px, int height_px) {
  check_size(mask, static_cast<size_t>(kLandmarkInputSize) * kLandmarkInputSize, "activation_segmentation",
             "256 x 256");
  if (width_px <= 0 || height_px <= 0)
    throw Error(ErrorCode::kInternal, "segmentation warp to a " + std::to_string(width_px) + "x" +
                                          std::to_string(height_px) + " image: the image is empty");
  const cv::Mat crop(kLandmarkInputSize, kLandmarkInputSize, CV_32FC1, const_cast<float*>(mask.data()));
  const Affine2x3 m = image_to_crop(roi);
  const cv::Matx23d image_to_crop_cv(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2));
  cv::Mat out;
  // WARP_INVERSE_MAP: the matrix maps destination (image) pixels to source (crop) pixels.
  cv::warpAffine(crop, out, image_to_crop_cv, cv::Size(width_px, height_px), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

cv::Mat person_mask(const cv::Mat& probability, float threshold) {
  cv::Mat out;
  cv::compare(probability, threshold, out, cv::CMP_GE);  // 255 / 0, CV_8UC1
  return out;
}

}  // namespace reenact::pose
