// What each output frame of a transfer is composited onto, and where the re-enacted joints (in
// the pixels of target frame `at`, where the motion starts) land on it. Output frame t follows
// target frame at + t (at the target's frame rate; held at the target's last frame):
//   static     the clean plate; joints as they are (the camera did not move)
//   aligned    hand-held target (pipeline/transfer/camera_motion.h): the plate, built in the reference
//              frame, warped into that target frame and given its exposure; the joints through the
//              same transforms (frame at -> reference -> that frame), so the output keeps the
//              target's own camera shake and the person stays on the ground it stood on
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
  // Inpainted mode: the region of target frame f that is inpainted — the person's region on it and
  // its 3 neighbours each side (the joints jitter and lag on fast motion).
  cv::Mat inpainted_region(int64_t target_frame) const;

 private:
  const TrackedVideo& target_;
  int64_t at_;
  double step_;  // target frames per output frame
  Mode mode_;
  std::unique_ptr<FrameCursor> cursor_;    // inpainted
  std::map<int64_t, cv::Mat> recent_;      // inpainted: the last target frames made (by index)
};

std::string to_string(Backdrop::Mode mode);

// The person's region on a frame from its 17 joints: limbs and torso drawn thick (0.45 torso
// lengths), reaching beyond wrists and ankles, the head as a disk, dilated; CV_8U, 255 = person.
cv::Mat person_region(const appearance::BodyKeypoints& joints, cv::Size size);

}  // namespace reenact::pipeline
