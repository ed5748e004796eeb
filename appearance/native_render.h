// From the network's crop to the pixels pasted into the frame, at the person's own size.
//
// The renderer works at its training size (128²); a person in a 720p–1080p video is 300–1000 px
// tall, so a crop scaled up 3–8x is soft: no texture, smeared face and hands. Here the crop is
// brought to the side of its box in the frame (N = the box's side in image px) and the detail the
// network cannot carry comes from the reference frame at its own resolution:
//   1. the reference frame is warped part by part onto the pose at N px (appearance/part_warp.h:
//      the network's second shape input, drawn again at the output's size, sampling the frame
//      once), its coverage limited to where the reference's mask has the person and to pixels no
//      arm crossing the torso contests (there the reference may hold the dress beside the arm); with `align`, the warp's maps are moved along the optical flow (DIS) from the render
//      to the warp first (measured: sharper, but further from the truth; off);
//   2. the bands are swapped: out = R + g · (HP(W) − HP(R)) + colour · g · (LP(W) − LP(R)), with R
//      the network's crop scaled up to N, W the warp, LP(x) = up(down(x)) what a crop of `cut_px`
//      holds (default: half the network's size — its renders are softer than their pixels; down:
//      area average, the warp's normalised by its coverage so its edges carry nothing; up:
//      bilinear) and HP(x) = x − LP(x). With colour 1 (default) that is R + g · (W − R): the
//      camera's own pixels where they can be trusted, the network's everywhere else;
//   3. g, per pixel (computed at cut_px, scaled up): 1 where the warp agrees with the render at
//      low frequencies (the warp put the right part there), falling to 0 at `agreement_grey`
//      grey levels of difference (occlusions, a sleeve the reference did not show, a wrong
//      left/right), 0 where the warp does not wholly cover a low-resolution pixel and where the
//      render's alpha is 0, and fading to 0 on a seam (two parts' warps meeting with a jump of
//      over 1 % of N, over 1.5 % of N: a face that would end in a line at the neck); times
//      `strength`. The network still decides the pose, the outline, and whatever the reference
//      does not show.
//   4. all of it fades with the reference's pose distance to the rendered pose (pose_near..pose_far):
//      the gate sees colours, not whether a stripe or a face is turned the right way.
// Without a reference (or strength 0) the crop is only scaled up: today's 128² render, the baseline.
//
// The alpha is scaled up with the crop, after clean_alpha (below) removed its stray islands.
//
// The reference is best near the pose (same occlusions, face turned the same way): the transfer
// keeps several target frames and takes the nearest (nearest_reference).
//
//   NativeReference ref{frame, joints_px, box};
//   RenderedCrop big = native_crop(render, box, pose_px, &ref, {});  // N x N, paste with paste_crop
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/person_crop.h"
#include "appearance/renderer.h"
#include "appearance/stickman.h"

namespace reenact::appearance {

// The person whose look is rendered, at the resolution the camera saw them.
struct NativeReference {
  cv::Mat frame;          // CV_8UC3, the whole video frame
  BodyKeypoints joints;   // image px
  CropBox box;            // around joints (crop_box_for)
  cv::Mat mask = {};      // CV_8U as frame, 255 = the person; empty = unknown (everywhere). The warp
                          // takes only the person's pixels: a limb's radius reaching past an arm
                          // would otherwise carry the background onto the body
  double mask_px = 1;     // the mask's own pixel in frame px (a mask scaled up from 128² is coarse):
                          // it is widened by this much, so its uncertain edge keeps the body's pixels
};

struct DetailOptions {
  double strength = 1.0;        // g's ceiling: 0 = the scaled-up render only, 1 = the warp's band in full
  double agreement_grey = 60;   // low-frequency difference (grey levels, mean |difference| of B, G, R) at which g is 0
  int cut_px = 0;               // resolution below which the network's band is kept; 0 = half the render's
                                // size (the renders are softer than their pixels: docs/results/native.md)
  int max_side_px = 2048;       // native crops larger than this are made at this size (memory, time)
  double pose_near = 0.20;      // mean joint distance (torso lengths, poses aligned at the pelvis) of the
  double pose_far = 0.33;       // reference's pose to the rendered one: full detail up to pose_near, none
                                // from pose_far (a frontal reference on a side view draws stripes askew)
  double colour = 1;            // also this share of the warp's coarse band (its colours) where g trusts it:
                                // 1 = where g is 1, the warp itself (truer colours than a short fit's render)
  bool align = false;           // move the warp along the optical flow from the render to it (DIS): sharper
                                // but further from the truth (docs/results/native.md), so off
  void validate() const;        // Error(kConfig) naming the field
};

// `--detail auto`: the strength that brings the rendered person's sharpness against the target's
// own video (sharpness_against) from `at_one`, measured at strength 1, to `goal`. The band's energy
// grows with the square of its strength (dance -> UBC B: 0.191 at 1, 0.398 at 1.5), so
// sqrt(goal / at_one), kept within [1, most]; 1 where at_one is not a positive number.
double detail_strength_for(double at_one, double goal, double most);

// The side in px of the crop for `box` at the person's size: round(box.side_px), 16 .. max_side_px.
int native_side(const CropBox& box, const DetailOptions& options);

// low: the network's crop (S x S) for `box`; pose: the joints it was rendered from, image px;
// reference: null for the scaled-up render. -> N x N (native_side) crop and alpha for `box`.
RenderedCrop native_crop(const RenderedCrop& low, const CropBox& box, const BodyKeypoints& pose,
                         const NativeReference* reference, const DetailOptions& options);
// Mean joint distance of two poses aligned at the pelvis, in torso lengths (evaluation.h aligned_pose).
double pose_distance(const BodyKeypoints& a, const BodyKeypoints& b);
// The reference of `references` whose pose is nearest to `pose` (evaluation.h nearest_pose), or
// null if there is none.
const NativeReference* nearest_reference(const std::vector<NativeReference>& references, const BodyKeypoints& pose);

// The alpha's stray islands removed, in place: of the connected parts of alpha >= min_alpha, only
// those touching the body (the pose's limbs and torso, drawn `body_px` wide) are kept; every other
// pixel of those islands is set to 0. alpha: CV_8U; pose: in its px.
void clean_alpha(cv::Mat& alpha, const BodyKeypoints& pose, int min_alpha = 16, int body_px = 3);

}  // namespace reenact::appearance
