#include "pipeline/clean_plate.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "io/error.h"

namespace reenact::pipeline {

void CleanPlateOptions::validate() const {
  if (mask_dilation_px < 0 || mask_dilation_px > 200)
    throw Error(ErrorCode::kConfig, "clean plate mask_dilation_px = " + std::to_string(mask_dilation_px) + ": must be in [0, 200]");
  if (min_samples < 1) throw Error(ErrorCode::kConfig, "clean plate min_samples must be >= 1");
  if (!(inpaint_radius_px > 0)) throw Error(ErrorCode::kConfig, "clean plate inpaint_radius_px must be > 0");
}

CleanPlate build_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                             const CleanPlateOptions& options) {
  options.validate();
  if (frames.empty()) throw Error(ErrorCode::kInput, "clean plate: no frames");
  if (masks.size() != frames.size()) throw Error(ErrorCode::kInput, "clean plate: one mask per frame expected");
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
      continue;
    }
    if (masks[i].size() != size || masks[i].type() != CV_8U)
      throw Error(ErrorCode::kInput, "clean plate: mask " + std::to_string(i) + " does not match its frame");
    cv::Mat person;
    cv::dilate(masks[i] > 127, person, disk);
    free[i] = person == 0;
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

}  // namespace reenact::pipeline
