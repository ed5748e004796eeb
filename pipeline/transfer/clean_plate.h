// Clean plate: the background of a static-camera video with the person taken out, for compositing
// a rendered person over it (issue 10). Per pixel, the median of the sampled frames in which the
// (dilated) person mask leaves that pixel free; pixels never free are holes, filled by inpainting
// (OpenCV's Telea) and reported.
//
// In: frames (CV_8UC3, one size) and their person masks (CV_8U, 255 = person; empty = no person
// on that frame); optionally per frame the pixels it saw at all (CV_8U, 255 = seen; not dilated:
// the part of the reference a warped hand-held frame covers). Out: the plate and its hole mask.
//
// A hand-held video (pipeline/transfer/camera_motion.h): build_aligned_clean_plate warps each frame (its
// exposure divided out) and its mask into the reference frame first; the plate is then the
// reference frame's background.
//
//   CleanPlate plate = build_clean_plate(frames, masks, {});
//   CleanPlate aligned = build_aligned_clean_plate(frames, masks, alignments, {});
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/transfer/camera_motion.h"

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
                             const CleanPlateOptions& options, const std::vector<cv::Mat>& seen = {});

// alignments[i]: frames[i]'s transform to the reference and exposure. Frames whose alignment
// failed are left out (Error(kInput) if none is left).
CleanPlate build_aligned_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                                     const std::vector<FrameAlignment>& alignments, const CleanPlateOptions& options);

// A frame of the video as the camera of `alignment` saw the reference's `plate` (its exposure
// applied): the background behind that frame's person.
cv::Mat plate_in_frame(const cv::Mat& plate, const FrameAlignment& alignment);

}  // namespace reenact::pipeline
