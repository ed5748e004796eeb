#include "pipeline/transfer/clean_plate.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "io/core/error.h"

namespace reenact::pipeline {

void CleanPlateOptions::validate() const {
  if (mask_dilation_px < 0 || mask_dilation_px > 200)
    throw Error(ErrorCode::kConfig, "clean plate mask_dilation_px = " + std::to_string(mask_dilation_px) + ": must be in [0, 200]");
  if (min_samples < 1) throw Error(ErrorCode::kConfig, "clean plate min_samples must be >= 1");
  if (!(inpaint_radius_px > 0)) throw Error(ErrorCode::kConfig, "clean plate inpaint_radius_px must be > 0");
}

CleanPlate build_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                             const CleanPlateOptions& options, const std::vector<cv::Mat>& seen) {
  options.validate();
  if (frames.empty()) throw Error(ErrorCode::kInput, "clean plate: no frames");
  if (masks.size() != frames.size()) throw Error(ErrorCode::kInput, "clean plate: one mask per frame expected");
  if (!seen.empty() && seen.size() != frames.size())
    throw Error(ErrorCode::kInput, "clean plate: one coverage mask per frame expected");
  const cv::Size size = frames[0].size();
  // Free = not person, after dilating the person.
  std::vector<cv::Mat> free(frames.size());
  const cv::Mat disk = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * options.mask_dilation_px + 1, 2 * options.mask_dilation_px + 1));
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].size() != size || frames[i].type() != CV_8UC3)
      throw Error(ErrorCode::kInput, "clean plate: frame " + std::to_string(i) + " differs in size or type");
    if (masks[i].empty()) {
      free[i] = cv::Mat(size, CV_8U, cv::Scalar(255));
    } else {
      if (masks[i].size() != size || masks[i].type() != CV_8U)
        throw Error(ErrorCode::kInput, "clean plate: mask " + std::to_string(i) + " does not match its frame");
      cv::Mat person;
      cv::dilate(masks[i] > 127, person, disk);
      free[i] = person == 0;
    }
    if (!seen.empty()) {
      if (seen[i].size() != size || seen[i].type() != CV_8U)
        throw Error(ErrorCode::kInput, "clean plate: coverage mask " + std::to_string(i) + " does not match its frame");
      free[i] &= seen[i];
    }
  }
  CleanPlate plate;
  plate.bgr = cv::Mat(size, CV_8UC3, cv::Scalar::all(0));
  plate.holes = cv::Mat(size, CV_8U, cv::Scalar(0));
  std::vector<uint8_t> v[3];
  for (auto& c : v) c.reserve(frames.size());
  for (int y = 0; y < size.height; ++y) {
    cv::Vec3b* out = plate.bgr.ptr<cv::Vec3b>(y);
    uint8_t* hole = plate.holes.ptr<uint8_t>(y);
    for (int x = 0; x < size.width; ++x) {
      for (auto& c : v) c.clear();
      for (size_t i = 0; i < frames.size(); ++i) {
        if (!free[i].ptr<uint8_t>(y)[x]) continue;
        const cv::Vec3b& p = frames[i].ptr<cv::Vec3b>(y)[x];
        for (int c = 0; c < 3; ++c) v[c].push_back(p[c]);
      }
      if (static_cast<int>(v[0].size()) < options.min_samples) {
        hole[x] = 255;
        continue;
      }
      for (int c = 0; c < 3; ++c) {  // per-channel median: robust to the person's leftovers
        auto mid = v[c].begin() + v[c].size() / 2;
        std::nth_element(v[c].begin(), mid, v[c].end());
        out[x][c] = *mid;
      }
    }
  }
  const int holes = cv::countNonZero(plate.holes);
  plate.hole_fraction = static_cast<double>(holes) / size.area();
  if (holes > 0 && holes < size.area()) cv::inpaint(plate.bgr, plate.holes, plate.bgr, options.inpaint_radius_px, cv::INPAINT_TELEA);
  return plate;
}

CleanPlate build_aligned_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                                     const std::vector<FrameAlignment>& alignments, const CleanPlateOptions& options) {
  if (alignments.size() != frames.size() || masks.size() != frames.size())
    throw Error(ErrorCode::kInput, "aligned clean plate: one mask and one alignment per frame expected");
  std::vector<cv::Mat> warped, warped_masks, seen;
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameAlignment& a = alignments[i];
    if (!a.ok) continue;
    const cv::Size size = frames[i].size();
    cv::Mat f, m, s;
    frames[i].convertTo(f, CV_32FC3);
    cv::subtract(f, cv::Scalar(a.offset[0], a.offset[1], a.offset[2]), f);
    cv::multiply(f, cv::Scalar(1 / a.gain[0], 1 / a.gain[1], 1 / a.gain[2]), f);
    f.convertTo(f, CV_8UC3);
    // Shrunk by a pixel: the border rows of a warp are interpolated against black.
    cv::Mat inside(size, CV_8U, cv::Scalar(0));
    cv::rectangle(inside, cv::Rect(1, 1, size.width - 2, size.height - 2), cv::Scalar(255), cv::FILLED);
    cv::warpPerspective(f, f, a.to_reference, size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::warpPerspective(inside, s, a.to_reference, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
    if (!masks[i].empty()) cv::warpPerspective(masks[i], m, a.to_reference, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    warped.push_back(f), warped_masks.push_back(m), seen.push_back(s);
  }
  if (warped.empty()) throw Error(ErrorCode::kInput, "aligned clean plate: no frame could be aligned");
  return build_clean_plate(warped, warped_masks, options, seen);
}

cv::Mat plate_in_frame(const cv::Mat& plate, const FrameAlignment& alignment) {
  cv::Mat out;
  // dst(x) = plate(to_reference · x): the frame's pixel x shows the reference's point.
  cv::warpPerspective(plate, out, alignment.to_reference, plate.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  const cv::Vec3d &g = alignment.gain, &b = alignment.offset;
  if (g != cv::Vec3d(1, 1, 1) || b != cv::Vec3d(0, 0, 0)) {
    cv::Mat f;
    out.convertTo(f, CV_32FC3);
    cv::multiply(f, cv::Scalar(g[0], g[1], g[2]), f);
    cv::add(f, cv::Scalar(b[0], b[1], b[2]), f);
    f.convertTo(out, CV_8UC3);
  }
  return out;
}

}  // namespace reenact::pipeline
