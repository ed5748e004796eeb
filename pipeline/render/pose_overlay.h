// Pose overlay: draws a FramePose on its video frame — the 33-landmark skeleton (left blue, right
// red), the rotated ROI, the person mask as a tint, and a status line — for frame-by-frame
// debugging of the pose stage (`reenact pose --overlay`).
//
//   cv::Mat shown = draw_pose_overlay(frame.bgr, pose);
#pragma once

#include <opencv2/core/mat.hpp>

#include "pose/tracker.h"

namespace reenact::pipeline {

// BGR copy of `bgr` with the pose drawn; a frame without a pose says "no person".
cv::Mat draw_pose_overlay(const cv::Mat& bgr, const pose::FramePose& pose);

}  // namespace reenact::pipeline
