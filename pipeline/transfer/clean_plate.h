// Clean plate: the background of a static-camera video with the person taken out, for compositing
// a rendered person over it (issue 10). Per pixel, the median of the sampled frames in which the
// (dilated) person mask leaves that pixel free; pixels never free are holes, and pixels free on
// fewer than reliable_samples frames are trusted that much less (near where the person stays, the
// few free samples often hold their shadow or blurred edge: a pale or dark silhouette). Both are
// filled by a push-pull pyramid (the trusted pixels averaged level by level, each level's gaps
// filled from the coarser one: smooth, without a diffusion's streaks), and by default then, where
// edges run up to a region, rebuilt from patches of the plate around it (patch_fill.h), which
// carries the edges and the texture around the region through it (a smooth fill fades them, so a
// standing person's outline shows as a pale figure; a frequency-selective one as a pale, blocky
// column: docs/results/native.md). hole_contrast and hole_texture_ratio report what remains.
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

// A plate with edges (edge_share) on fewer pixels than this is a plain backdrop, a seamless studio
// wall: the clean plate lifts the person's shadow from it, the placement lets a walk travel on it.
constexpr double kPlainEdgeShare = 0.01;

// How the pixels no frame shows (and those too few frames show) are filled.
enum class PlateFill {
  kPushPull,            // a smooth push-pull pyramid from all around: no streaks, but every edge
                        // that runs into the region fades, so a standing person's outline shows
  kFrequencySelective,  // xphoto's frequency-selective reconstruction (Genser et al. 2018, fast
                        // mode): each block a sparse sum of the Fourier patterns of the pixels
                        // around it, so edges and stripes run on through the region
  kPatch,               // patches of the plate around the region (patch_fill.h: PatchMatch, coarse
                        // to fine): edges run on and the region takes the texture around it
};

struct CleanPlateOptions {
  int mask_dilation_px = 12;   // the mask's outline is uncertain (hair, motion blur): keep this much clear
  int min_samples = 1;         // free samples a pixel needs to be taken from the frames, else a hole
  double inpaint_radius_px = 5; // (unused since the push-pull fill; kept valid for old configs)
  int reliable_samples = 3;     // free samples for a pixel to be trusted in full (fewer: less)
  PlateFill fill = PlateFill::kPatch;
  // (patch, frequency-selective) a region whose 10-px ring has a mean Sobel gradient below this (grey
  // levels) keeps the smooth fill: measured, plain studio walls 3.5–4.2, the dumbbell room's pillar
  // and floor 10.3, the test's brick wall 15 (docs/results/native.md).
  double fsr_min_ring_gradient = 6;
  // A plain backdrop (edge_share below plain_edge_share, a seamless studio wall) keeps the person's
  // shadow where they stayed: the few free samples near the body are darker than the wall, and
  // the plate shows a dark figure where the re-enacted body has moved away (~10 grey levels in
  // `make demo`). There, within the region the person ever covered, the plate's brightness is
  // lifted to its closing (a dark feature narrower than shadow_close_fraction × the person's
  // height goes; edges and gradients stay), the ratio smoothed, the colours kept. 0 = off.
  double shadow_close_fraction = 0.35;
  double plain_edge_share = kPlainEdgeShare;
  void validate() const;       // Error(kConfig)
};

struct CleanPlate {
  cv::Mat bgr;           // CV_8UC3, the frames' size
  cv::Mat holes;         // CV_8U, 255 where no frame showed the background (inpainted in bgr)
  double hole_fraction = 0;
  // How much the filled never-seen region stands out: mean over B, G, R of |mean inside the holes −
  // mean of a 10-px ring around them| (grey levels; 0 without holes).
  double hole_contrast = 0;
  // How much detail it has beside the scene around it: variance of the Laplacian inside ÷ in a
  // 30-px ring (0 = a smooth blur; 1 = as detailed as around it; 0 without holes).
  double hole_texture_ratio = 0;
  // The plain backdrop's shadow lift (shadow_close_fraction): mean grey levels added inside the
  // region the person covered (0 when not applied).
  double shadow_lift = 0;
};

// Share of a plate's pixels on an edge (3x3 Sobel magnitude > 40): a seamless studio backdrop is
// ~0.0001, a room 0.1-0.25. 1 for an empty plate (unknown: not plain).
double edge_share(const cv::Mat& plate);

// Pixels of `bgr` (CV_8UC3) weighted by `weight` (CV_32F in [0, 1]; 1 = keep as is, 0 = unknown)
// completed by a push-pull pyramid: at each level, value = the level's weighted mean where it has
// weight, blended with the coarser level's estimate by the missing weight.
cv::Mat push_pull_fill(const cv::Mat& bgr, const cv::Mat& weight);
// |mean inside `region` − mean of a ring of ring_px around it|, mean over channels; 0 if empty.
// `allowed` (CV_8U, optional): the ring only where it is non-zero (e.g. not on a pasted body).
double region_contrast(const cv::Mat& bgr, const cv::Mat& region, int ring_px = 10, const cv::Mat& allowed = {});
// Mean over B, G, R of |a − b| inside `region` (grey levels): a fill against a known background.
double region_error(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region);
// Variance of the grey Laplacian inside `region` ÷ in a ring of ring_px around it; 0 if empty.
double region_texture_ratio(const cv::Mat& bgr, const cv::Mat& region, int ring_px = 30);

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
