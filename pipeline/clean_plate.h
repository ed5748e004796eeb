// Clean plate: the background of a static-camera video with the person taken out, for compositing
// a rendered person over it (issue 10). Per pixel, the median of the sampled frames in which the
// (dilated) person mask leaves that pixel free; pixels never free are holes, filled by inpainting
// (OpenCV's Telea) and reported.
//
// In: frames (CV_8UC3, one size) and their person masks (CV_8U, 255 = person; empty = no person
// on that frame). Out: the plate and its hole mask. No state.
//
//   CleanPlate plate = build_clean_plate(frames, masks, {});
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

namespace reenact::pipeline {

struct CleanPlateOptions {
  int mask_dilation_px = 12;   // the mask's outline is uncertain (hair, motion blur): keep this much clear
  int min_samples = 1;         // free samples a pixel needs to be taken from the frames, else a hole
  double inpaint_radius_px = 5;
  void validate() const;       // Error(kConfig)
};

struct CleanPlate {
  cv::Mat bgr;           // CV_8UC3, the frames' size
  cv::Mat holes;         // CV_8U, 255 where no frame showed the background (inpainted in bgr)
  double hole_fraction = 0;
};

// Error(kInput) for no frames, frames of different sizes or masks that do not match them.
CleanPlate build_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                             const CleanPlateOptions& options);

}  // namespace reenact::pipeline
