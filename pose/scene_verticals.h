// The scene's own evidence for "up": straight edges that are vertical in the world (walls, door
// frames, pillars, lamp posts, window edges) meet, in the image, at the vertical vanishing point.
// With the camera's focal length that point is a direction in camera axes: gravity's, independent
// of how the person in the picture leans. The lifting (pose/lifting.h) uses it where the feet do not
// measure the floor — a person who stands still, or feet side by side — instead of the trunk,
// which leans (on the hand-held dumbbell clip the trunk-only up was off by the man's forward lean).
//
// Segments: OpenCV's line segment detector (LSD, sub-pixel) on a few frames spread over the video;
// segments touching the person's region (mask or landmarks' box, grown) are dropped so that legs and
// arms do not count; only long ones within 30 deg of the image's vertical are candidates.
// Direction: each segment and the camera centre span a plane (normal n = K^-1 a × K^-1 b); vertical
// lines' planes all contain the up direction d, n · d = 0. RANSAC over pairs (d = n_i × n_j) finds
// the largest consistent set (within 1 deg, or a pixel over a short segment's length), refitted as the smallest eigenvector of the inliers'
// length-weighted scatter; a bootstrap over the inliers gives its uncertainty. Used only when enough
// segments agree, spread over the picture (a single pillar fixes d poorly), and the bootstrap is
// narrow. An error in the focal length moves the direction's pitch, not its roll.
//
//   std::vector<SceneSegment> s = scene_segments(frame.bgr, person_mask);
//   SceneVerticals v = vertical_direction(s, focal_px, principal_px, width);
//   if (v.found) up_in_camera = v.up;
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace reenact::pose {

struct FramePose;  // pose/tracker.h

struct SceneSegment {
  Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();  // pixels (image y down)
};

inline constexpr double kVerticalCandidate_deg = 30;  // segments this close to the image's vertical
inline constexpr double kVerticalInlier_deg = 1.0;    // a segment's plane this close to the direction
inline constexpr int kMinVerticalSegments = 8;         // agreeing segments needed
inline constexpr double kMinVerticalSpread = 0.2;      // their midpoints' horizontal extent / width
inline constexpr double kMaxVerticalUncertainty_deg = 2.0;  // bootstrap 84th percentile of the angle

struct SceneVerticals {
  bool found = false;                    // usable as up (see above)
  Eigen::Vector3d up = -Eigen::Vector3d::UnitY();  // camera axes (x right, y down, z away), unit, y < 0
  int segments = 0;                      // candidates (near-vertical in the image)
  int inliers = 0;                       // agreeing with `up`
  double spread = 0;                     // inliers' horizontal extent / width
  double residual_deg = 0;               // RMS angle of the inliers' planes to `up`
  double uncertainty_deg = 0;            // bootstrap 84th percentile of the angle to `up`
  std::string note;                      // why not, where not found
};

// Where the person is on a frame, to leave them out of the scene's edges (CV_8U, `size`, 255): the
// mask, and the box of the landmarks grown by a fifth of its height; nothing without a pose.
cv::Mat person_exclusion(const FramePose& pose, cv::Size size);

// Long straight edges of a frame (BGR), ignoring pixels where `exclude` (CV_8U, frame size or
// empty) is non-zero. Only segments within kVerticalCandidate_deg of the image's vertical.
std::vector<SceneSegment> scene_segments(const cv::Mat& bgr, const cv::Mat& exclude);

// The vertical vanishing direction of the segments for a pinhole camera (focal, principal point).
SceneVerticals vertical_direction(const std::vector<SceneSegment>& segments, double focal_px,
                                  const Eigen::Vector2d& principal_px, int width);

}  // namespace reenact::pose
