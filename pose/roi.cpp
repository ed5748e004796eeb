#include "pose/roi.h"

#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"

namespace reenact::pose {
namespace {

constexpr float kPi = 3.14159265358979323846f;
constexpr float kTargetAngle = kPi / 2;  // AlignmentPointsRects rotation_vector_target_angle_degrees 90

cv::Matx23d to_cv(const Affine2x3& m) {
  return cv::Matx23d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2));
}

}  // namespace

float wrap_angle(float rad) {
  return rad - 2 * kPi * std::floor((rad + kPi) / (2 * kPi));
}

Roi roi_from_alignment(const Eigen::Vector2f& kp0_px, const Eigen::Vector2f& kp1_px) {
  const Eigen::Vector2f d = kp1_px - kp0_px;
  Roi roi;
  roi.centre_px = kp0_px;
  // The alignment rect is a square of side 2·radius; square_long keeps it square, then ×1.25.
  roi.side_px = 2.0f * d.norm() * kRoiScale;
  // −dy: image y points down, the angle is measured counter-clockwise on screen.
  roi.rotation_rad = wrap_angle(kTargetAngle - std::atan2(-d.y(), d.x()));
  return roi;
}

Roi roi_from_detection(const Detection& det, int width_px, int height_px) {
  const Eigen::Vector2f scale(static_cast<float>(width_px), static_cast<float>(height_px));
  return roi_from_alignment(det.keypoints[kHipCentre].cwiseProduct(scale),
                            det.keypoints[kBodyScalePoint].cwiseProduct(scale));
}

Affine2x3 crop_to_image(const Roi& roi, int size) {
  const float c = std::cos(roi.rotation_rad), s = std::sin(roi.rotation_rad);
  Eigen::Matrix2f r;
  r << c, -s, s, c;
  const float k = roi.side_px / static_cast<float>(size);
  Affine2x3 m;
  m.leftCols<2>() = k * r;
  // p = 0.5·size·(1, 1) (the crop centre) must land on the ROI centre.
  m.col(2) = roi.centre_px - r * Eigen::Vector2f::Constant(0.5f * roi.side_px);
  return m;
}

Affine2x3 image_to_crop(const Roi& roi, int size) {
  const float c = std::cos(roi.rotation_rad), s = std::sin(roi.rotation_rad);
  Eigen::Matrix2f rt;  // R⁻¹ = Rᵀ
  rt << c, s, -s, c;
  const float k = static_cast<float>(size) / roi.side_px;
  Affine2x3 m;
  m.leftCols<2>() = k * rt;
  m.col(2) = Eigen::Vector2f::Constant(0.5f * size) - k * rt * roi.centre_px;
  return m;
}

Eigen::Vector2f crop_point_to_image(const Roi& roi, const Eigen::Vector2f& crop_px, int size) {
  const Affine2x3 m = crop_to_image(roi, size);
  return m.leftCols<2>() * crop_px + m.col(2);
}

std::vector<float> crop(const cv::Mat& bgr, const Roi& roi, int size) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw Error(ErrorCode::kInput, "landmark crop: expected a non-empty CV_8UC3 BGR image, got type " +
                                       std::to_string(bgr.type()) + " of " + std::to_string(bgr.cols) + "x" +
                                       std::to_string(bgr.rows));
  if (!(roi.side_px > 0) || size <= 0)
    throw Error(ErrorCode::kInternal, "landmark crop: ROI side " + std::to_string(roi.side_px) + " px, crop size " +
                                          std::to_string(size) + ": both must be > 0");
  cv::Mat square, rgb, f32;
  // WARP_INVERSE_MAP: the matrix maps output (crop) pixels to source pixels, so no inversion.
  // The uint8 image is warped before the float conversion, as MediaPipe's converter does.
  cv::warpAffine(bgr, square, to_cv(crop_to_image(roi, size)), cv::Size(size, size),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  cv::cvtColor(square, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(f32, CV_32FC3, 1.0 / 255.0);
  return std::vector<float>(f32.ptr<float>(), f32.ptr<float>() + f32.total() * 3);
}

}  // namespace reenact::pose
