// The video half of a re-enactment: a 3D pose sequence (the behavior model's output, in the
// target's camera-fixed frame) put into the target's picture and rendered there.
//
//   project_into  3D poses -> the target's frame rate and image pixels, with the target camera;
//                 a 2D similarity fitted on the start posture absorbs the lifting's depth error,
//                 so frame 0 stands exactly where the target person stands
//   Compositor    per output frame: the joints placed on its backdrop (transfer/backdrop.h: the
//                 clean plate, or a hand-held target's frame), crop box (smoothed), stickman,
//                 rendered crop + alpha, composited over the backdrop (pixels the alpha leaves free)
//   FrameCursor   frames of a video by index, read forward (the side-by-side and debug panels)
//   pose_consistency  BlazePose re-detected on the output against the poses it was rendered from
//
//   ProjectedMotion m = project_into(result, target, at, target.fps);
//   Compositor c(renderer, std::make_shared<Backdrop>(target, at, fps), m.joints, fps);
//   for (int64_t t = 0; t < c.frames(); t += 8) for (auto& f : c.compose(t, 8)) writer.write(f.frame);
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/native_render.h"
#include "appearance/person_crop.h"
#include "appearance/renderer.h"
#include "appearance/stickman.h"
#include "io/video/frame.h"
#include "io/core/pose_sequence.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/backdrop.h"
#include "pipeline/transfer/tracked_video.h"

namespace reenact::pipeline {

struct ProjectedMotion {
  PoseSequence poses;                             // 3D, at the output frame rate
  std::vector<appearance::BodyKeypoints> joints;  // [frames] target image px (visibility 1)
  double scale = 1;                               // of the 2D alignment (1 = the lifting was exact)
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  int64_t frames_leaving = 0;                     // frames with a joint outside the picture
};

// The 2D similarity taking the target's lifted start posture, projected, onto its tracked joints
// (visibility-weighted; it absorbs the lifting's depth error): pixel = scale · project(X) + offset.
struct ImageAlignment {
  double scale = 1;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};
ImageAlignment start_alignment(const TrackedVideo& target, int64_t at);

// The picture's proportions. The lifted body is BlazePose's metric world landmarks, whose
// projection is not the picture's: on UBC-Fashion A (a model in heels filling a portrait frame) her
// projected ankles were 55 px above her own and the head joint 60 px above it, so every rendered
// frame had shorter legs than the woman the renderer was fitted on, and frame 0 was not her. The
// behavior and the placement keep the lifted body (the proportions the behavior model was trained
// on: given the start posture slid onto the pixels instead, d_β over 9 pairs grew by 11 %);
// the projected joints are corrected in 2D: per bone, the ratio of its tracked length at the
// start posture to its projected one, the similarity's scale taken out (both joints seen, clamped
// to 0.7-1.4; else 1), applied to that bone's 2D vector in every frame, from the pelvis outwards,
// before the similarity (corrected_start_alignment). [17], the bone to each joint's parent.
std::array<float, 17> image_bone_ratios(const TrackedVideo& target, int64_t at);
// start_alignment fitted on the start posture projected with those ratios applied (project_into's).
ImageAlignment corrected_start_alignment(const TrackedVideo& target, int64_t at, const std::array<float, 17>& ratio);
// Where the target's picture shows a body's 17 joints (target.body's frame), as project_into draws
// them: projected, the bones scaled by `ratio`, then `align` (corrected_start_alignment).
std::array<Eigen::Vector2d, 17> image_joints(const TrackedVideo& target, const std::array<Eigen::Vector3f, 17>& joints,
                                             const std::array<float, 17>& ratio, const ImageAlignment& align);
// The visibility-weighted mean distance (px) of the tracked joints at `at` from the lifted posture
// projected and aligned (start_alignment), with the bone ratios applied or not.
double start_image_residual_px(const TrackedVideo& target, int64_t at, bool corrected);

// `motion`: 3D poses in target.body's frame (frame 0 = the target's posture at `at`); with a
// backdrop the joints are placed on its frames (a hand-held target's camera moves them).
// Error(kInput) if target frame `at` has no pose.
ProjectedMotion project_into(const PoseSequence& motion, const TrackedVideo& target, int64_t at, double fps_out,
                             const Backdrop* backdrop = nullptr);

struct ComposedFrame {
  cv::Mat frame;                     // CV_8UC3, the target's size
  cv::Mat background;                // the backdrop it was composited over
  appearance::RenderedCrop crop;     // S x S, over grey and its alpha
  cv::Mat stickman;                  // CV_8UC3 S x S, the shape input in colour
  appearance::CropBox box;
  // How the plate's never-seen region stands out where this frame shows it (the body moved away):
  // region_contrast (grey levels) of the region less the pasted body against its ring less the
  // body; -1 where the frame shows less than Compositor::kShownHolePx of it, or is not measured
  // (Compositor::kMeasureEvery).
  double shown_hole_contrast = -1;
  // The rendered person's sharpness against the target video's own (appearance::sharpness_against,
  // with the detail's nearest reference); -1 without references or on a frame not measured.
  double sharpness = -1;
};

class Compositor {
 public:
  // joints: per output frame, placed on the backdrop's frames (project_into with the backdrop).
  // references: target frames for the detail of native_crop (appearance/native_render.h), each
  // pose taking the nearest; null or empty, or detail.strength 0: the render scaled up.
  Compositor(std::shared_ptr<appearance::Renderer> renderer, std::shared_ptr<Backdrop> backdrop,
             std::vector<appearance::BodyKeypoints> joints, double fps,
             std::shared_ptr<const std::vector<appearance::NativeReference>> references = nullptr,
             appearance::DetailOptions detail = {});
  int64_t frames() const { return static_cast<int64_t>(joints_.size()); }
  // Frames [first, first + count) (clipped to frames()), rendered as one batch.
  std::vector<ComposedFrame> compose(int64_t first, int64_t count);
  const std::vector<appearance::CropBox>& boxes() const { return boxes_; }
  double network_seconds() const { return network_s_; }   // in the renderer
  double composite_seconds() const { return composite_s_; }  // pasting, stickman pictures
  // Over the frames composed so far that show the plate's never-seen region: their mean
  // shown_hole_contrast and how many they are.
  double shown_hole_contrast() const { return shown_frames_ > 0 ? shown_contrast_sum_ / shown_frames_ : 0; }
  int64_t shown_hole_frames() const { return shown_frames_; }
  static constexpr int kShownHolePx = 400;
  // shown_hole_contrast and sharpness are measured on output frames 0, k, 2k, ... (-1 on the others).
  static constexpr int kMeasureEvery = 3;
  // Over the frames composed so far with a reference: their mean sharpness and how many they are.
  double sharpness() const { return sharp_frames_ > 0 ? sharp_sum_ / sharp_frames_ : -1; }
  int64_t sharpness_frames() const { return sharp_frames_; }
  // The detail's strength for a sharpness of `goal` (appearance::detail_strength_for), from
  // `samples` frames spread over the video rendered and measured at strength 1 before any is
  // composed; sets it and returns that measure (NaN where nothing could be measured: strength 1).
  double calibrate_detail(double goal, double most, int samples);
  double detail_strength() const { return detail_.strength; }
  void set_detail_strength(double strength) { detail_.strength = strength; }

 private:
  double network_s_ = 0, composite_s_ = 0, shown_contrast_sum_ = 0, sharp_sum_ = 0;
  int64_t shown_frames_ = 0, sharp_frames_ = 0;
  std::shared_ptr<appearance::Renderer> renderer_;
  std::shared_ptr<Backdrop> backdrop_;
  std::shared_ptr<const std::vector<appearance::NativeReference>> references_;
  appearance::DetailOptions detail_;
  std::vector<appearance::BodyKeypoints> joints_;
  std::vector<appearance::CropBox> boxes_;
  std::map<int64_t, appearance::RenderedCrop> calibration_renders_;  // by frame, until compose() uses them
};

// The crop of `frame` of `video` around its tracked joints, and those joints in crop px: the
// appearance the renderer is given. Error(kInput) if the frame cannot be read or has no pose.
struct AppearanceReference {
  cv::Mat crop;                        // size x size, for the renderer's code and part warp
  appearance::BodyKeypoints joints;    // crop px
};
AppearanceReference reference_crop(const TrackedVideo& video, int64_t frame, int size);

// The frames of the target the detail at the person's size comes from (appearance/native_render.h:
// each output pose takes the nearest of them): `at` and up to count - 1 more, evenly spaced over
// the frames with a pose; each kept as the person's box only (at most max_side px).
std::vector<appearance::NativeReference> native_references(const TrackedVideo& video, int64_t at, int count,
                                                           int max_side);

// Frames by increasing index; an index past the end gives the last frame.
class FrameCursor {
 public:
  explicit FrameCursor(const std::string& video, int64_t first = 0);
  const cv::Mat& at(int64_t index);

 private:
  io::VideoReader reader_;
  io::Frame current_;
  bool started_ = false, ended_ = false;
};

// Three panels scaled to `height`, labelled, side by side.
cv::Mat side_by_side(const std::vector<std::pair<std::string, cv::Mat>>& panels, int height);

// Joints drawn as a skeleton on a copy of `image` (H36M-17 bones).
cv::Mat draw_skeleton(const cv::Mat& image, const appearance::BodyKeypoints& joints, const cv::Scalar& colour,
                      int thickness = 2);

// BlazePose (full) re-detected on each frame of `video` against `expected` (the poses rendered):
// the mean joint distance in torso lengths (pelvis-thorax of the expected pose) over the frames
// where a person was found, and that fraction of frames. `frozen` is the same distance between
// the start posture and each expected pose: what a renderer ignoring the poses would score.
// `error_either_side`: the same with each frame's detection taken with its left and right labels
// as found or exchanged, whichever is nearer — a body walking away from the camera is often read
// facing it (its sides swapped), which `error` counts as a wrong pose.
struct PoseConsistency {
  double error = 0, error_either_side = 0, frozen = 0, found_fraction = 0;
  int64_t frames = 0;
};
PoseConsistency pose_consistency(const std::string& video, const std::vector<appearance::BodyKeypoints>& expected,
                                 const std::string& models_dir, const FrameProgress& progress = {});

}  // namespace reenact::pipeline
