// Clean plate: the background of a static-camera video with the person taken out, for compositing
// a rendered person over it (issue 10). Per pixel, the median of the sampled frames in which the
// (dilated) person mask leaves that pixel free; pixels never free are holes, and pixels free on
// fewer than reliable_samples frames are trusted that much less (near where the person stays, the
// few free samples often hold their shadow or blurred edge: a pale or dark silhouette). Both are
// filled by a push-pull pyramid (the trusted pixels averaged level by level, each level's gaps
// filled from the coarser one): a smooth fill from all around, without the streaks and smears of
// a diffusion inpainting (OpenCV's Telea, used before: its region stood out from the ring around
// it by 1.5–6 grey levels, docs/results/native.md). hole_contrast reports what remains.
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
  double inpaint_radius_px = 5; // (unused since the push-pull fill; kept valid for old configs)
  int reliable_samples = 3;     // free samples for a pixel to be trusted in full (fewer: less)
  void validate() const;       // Error(kConfig)
};

struct CleanPlate {
  cv::Mat bgr;           // CV_8UC3, the frames' size
  cv::Mat holes;         // CV_8U, 255 where no frame showed the background (inpainted in bgr)
  double hole_fraction = 0;
  // How much the filled never-seen region stands out: mean over B, G, R of |mean inside the holes −
  // mean of a 10-px ring around them| (grey levels; 0 without holes).
  double hole_contrast = 0;
};

// Pixels of `bgr` (CV_8UC3) weighted by `weight` (CV_32F in [0, 1]; 1 = keep as is, 0 = unknown)
// completed by a push-pull pyramid: at each level, value = the level's weighted mean where it has
// weight, blended with the coarser level's estimate by the missing weight.
cv::Mat push_pull_fill(const cv::Mat& bgr, const cv::Mat& weight);
// |mean inside `region` − mean of a ring of ring_px around it|, mean over channels; 0 if empty.
double region_contrast(const cv::Mat& bgr, const cv::Mat& region, int ring_px = 10);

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
