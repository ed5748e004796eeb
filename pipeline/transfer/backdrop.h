// What each output frame of a transfer is composited onto, and where the re-enacted joints (in
// the pixels of target frame `at`, where the motion starts) land on it. Output frame t follows
// target frame at + t (at the target's frame rate; held at the target's last frame):
//   static     the clean plate; joints as they are (the camera did not move)
//   aligned    hand-held target (pipeline/transfer/camera_motion.h): the plate, built in the reference
//              frame, warped into that target frame and given its exposure; the joints through the
//              same transforms (frame at -> reference -> that frame), so the output keeps the
//              target's own camera shake and the person stays on the ground it stood on. A frame
//              whose alignment failed takes one interpolated between the aligned frames around it
//              (at most kBridgeFrames away; at the video's ends the nearest aligned one); a frame
//              with none within reach is made as in `inpainted`, that frame alone
//   inpainted  the frames could not be aligned: that target frame itself with its person (the
//              tracked joints' region, dilated) inpainted; joints as they are
//
//   Backdrop b(target, at, fps_out);
//   cv::Mat background = b.frame(t);  BodyKeypoints k = b.place(t, joints_at);
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"
#include "pipeline/transfer/tracked_video.h"

namespace reenact::pipeline {

class FrameCursor;

class Backdrop {
 public:
  enum class Mode { kStatic, kAligned, kInpainted };
  // target: tracked with its clean plate and camera motion (it must outlive the Backdrop).
  Backdrop(const TrackedVideo& target, int64_t at, double fps_out);
  ~Backdrop();
  Mode mode() const { return mode_; }
  static Mode mode_for(const TrackedVideo& target);  // the mode a Backdrop of `target` takes
  int64_t target_frame(int64_t t) const;
  appearance::BodyKeypoints place(int64_t t, const appearance::BodyKeypoints& at_px) const;
  // CV_8UC3, the target's size. Frames are asked for in (nearly) increasing t.
  cv::Mat frame(int64_t t);
  // The plate's never-seen region (TrackedVideo::plate_holes) where output frame t shows it (CV_8U;
  // empty when that frame has no plate or the plate no holes).
  cv::Mat holes(int64_t t) const;
  // Inpainted mode: the region of target frame f that is inpainted — the person's region on it and
  // its 3 neighbours each side (the joints jitter and lag on fast motion).
  cv::Mat inpainted_region(int64_t target_frame) const;
  // Of the pixels of the frames made so far, the share filled by spatial inpainting (0 when every
  // frame had a plate), and the frames of them made without a plate.
  double inpainted_share() const { return pixels_ > 0 ? static_cast<double>(inpainted_pixels_) / pixels_ : 0; }
  int64_t inpainted_frames() const { return inpainted_frames_; }

 private:
  const TrackedVideo& target_;
  int64_t at_;
  double step_;  // target frames per output frame
  Mode mode_;
  std::unique_ptr<FrameCursor> cursor_;    // inpainted (and aligned frames without an alignment)
  std::map<int64_t, cv::Mat> recent_;      // inpainted: the last target frames made (by index)
  int64_t pixels_ = 0, inpainted_pixels_ = 0, inpainted_frames_ = 0;
  cv::Mat inpainted_frame(int64_t f);      // target frame f with its person inpainted
};

// Failed frames are bridged across at most this many frames (about a second).
inline constexpr int64_t kBridgeFrames = 30;

// Frame f's camera: its own alignment; for a failed frame, the transform and exposure interpolated
// linearly between the nearest aligned frames before and after it when both are within
// max_gap frames, else the nearest aligned one within max_gap (the video's ends); nullopt if none.
std::optional<FrameAlignment> alignment_at(const CameraMotion& m, int64_t f, int64_t max_gap = kBridgeFrames);

std::string to_string(Backdrop::Mode mode);

// The person's region on a frame from its 17 joints: limbs and torso drawn thick (0.45 torso
// lengths), reaching beyond wrists and ankles, the head as a disk, dilated; CV_8U, 255 = person.
cv::Mat person_region(const appearance::BodyKeypoints& joints, cv::Size size);

}  // namespace reenact::pipeline
