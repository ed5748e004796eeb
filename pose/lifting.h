// Lifting BlazePose to a 3D sequence in a camera-fixed, gravity-aligned metric frame.
//
// BlazePose's world landmarks are metres around the hip centre, with camera-aligned axes (x right,
// y down, z away from the camera) but no position: every frame is hip-centred, so a walk would
// stay in place. The image landmarks say where the body is in the picture. With a pinhole camera
// (focal length f in pixels, principal point at the image centre) the translation T of the body
// in camera coordinates follows from the correspondences by linear least squares:
//   u_j - c_x = f (X_j + T_x) / (Z_j + T_z),  v_j - c_y = f (Y_j + T_y) / (Z_j + T_z)
//   => f T_x - (u_j - c_x) T_z = (u_j - c_x) Z_j - f X_j   (and likewise for y),
// each equation weighted by the landmark's visibility. The camera-frame body is then W_j + T.
// Gravity: the camera is assumed still. "Up" is the normal of the floor the feet stand on: while
// both feet are still (heel and toe keep their place in the image) the vectors heel to heel and
// toe to toe lie on the floor, and so do those between footprints (a still foot's lifted position:
// the walk's path); up is the direction most perpendicular to all of them (the smallest
// eigenvector of their scatter, weighted by length). Where they span only a line (feet side by
// side, never a step: source "feet+trunk"), the trunk (hip centre → shoulder centre, averaged)
// decides the direction along it; without still feet (fewer than kMinFloorVectors), or when the
// floor vectors do not lie in one plane (RMS angle above 8°: a moving camera), up is the trunk's
// alone (source "trunk"). Where the scene's own vertical edges meet in a vanishing point
// (pose/scene_verticals.h: walls, pillars, door frames), that direction replaces the trunk in both
// cases: source "verticals", or "feet+verticals" (feet side by side decide the tilt along their line,
// the scene the rest); it is not used against a measured floor, only reported (its angle to it). The
// trunk leans (walking, bowing), the floor does not: on a walk leaning 21°, the trunk-only up was
// off by about as much. Reported: which was used, the floor vectors' RMS angle to the floor
// (residual) and the angle between floor normal and trunk (the mean lean). The output frame is the
// camera's with y flipped to point up and z to point toward the camera (right-handed, y up, the
// camera at the origin looking along -z), tilted by the smallest rotation that makes "up" +y.
// Focal length: an error in f scales the recovered depth and path length alike. Unless given, it
// comes from the container's metadata (a 35 mm-equivalent focal length, where the camera wrote one),
// else from the floor: the still feet's footprints are lifted with each candidate f (their depths
// scale with f, their image positions do not), which tilts the path between them towards or away
// from the camera; the right f is the one where that path is level, i.e. square to the body's
// standing axis (mid-ankle to mid-shoulder, from the metric world landmarks, which f does not
// change), weighting each step by its part towards or away from the camera. Sensitive to the axis:
// at a 20° downward view, 1° of lean towards the camera moves f by about 8 %. It needs a camera that looks down (or up) at a floor
// the person walks on towards or away from it; a level camera or a walk across the picture leaves f
// open (the path's tilt then does not depend on it). The uncertainty is a bootstrap over footprints
// and frames; only an estimate whose 68 % interval is narrow (kMaxFocalSpread) and survives
// resampling is used, else the field of view is assumed (default 60 deg, a common phone / webcam lens). Checked on PETS 2009 S2L1 View_001
// (= OpenCV's vtest.avi), whose published calibration gives f = 1185 px: see bench/focal_check.
// A person lying down for most of the clip breaks the up estimate. A moving or panning camera is
// not modelled.
//
//   LiftedCamera cam = estimate_camera(frames, width, height, {});
//   for (auto& f : frames) world_points = lift_frame(f, cam);
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "pose/scene_verticals.h"

namespace reenact::pose {

// The landmarks of one frame that lifting needs (33 BlazePose body landmarks).
struct LiftInput {
  std::vector<Eigen::Vector3f> world_m;   // [33] metres, hip-centred, camera axes (x right, y down, z away)
  std::vector<Eigen::Vector2f> image_px;  // [33] pixels
  std::vector<float> visibility;          // [33] 0..1, weights of the correspondences
};

struct LiftOptions {
  double focal_px = 0.0;              // > 0: given; 0 = estimated, else from horizontal_fov_deg
  double horizontal_fov_deg = 60.0;   // assumed lens when focal_px is neither given nor estimated
  bool estimate_focal = true;         // from metadata or the floor (false: horizontal_fov_deg as given)
  bool scene_verticals = true;        // the scene's vertical edges may give up where the feet do not
  double metadata_focal_px = 0.0;     // from the video's container (io::VideoReader::metadata_focal_px), 0 = none
  void validate() const;              // Error(kConfig)
};

// The floor's focal-length estimate (see the comment at the top).
struct FocalEstimate {
  bool determined = false;     // narrow enough to be used
  double focal_px = 0.0;       // where the path is level, on all footprints; 0 = none
  double low_px = 0.0, high_px = 0.0;  // 16th and 84th percentile over the bootstrap (0: none)
  double path_tilt_range_deg = 0.0;    // how much the path's tilt changes over the focal lengths tried
  std::string note;            // why not, or the interval
};
inline constexpr double kMinFov_deg = 10.0, kMaxFov_deg = 120.0;  // candidates: horizontal fields of view
inline constexpr int kFocalSteps = 56;                            // log-spaced in between
inline constexpr int kBootstrapRounds = 40;
inline constexpr int kMaxFocalPrints = 200;      // footprints used (a long video: evenly spread)
inline constexpr int kMinPathVectors = 20;       // footprint-to-footprint vectors (>= 0.35 m) at least
inline constexpr double kMinTiltRange_deg = 3.0; // the path's tilt must change at least this much with f
inline constexpr double kMaxLostRounds = 0.2;    // share of resamplings allowed to have no crossing
inline constexpr double kMaxFocalSpread = 1.5;   // 84th / 16th percentile, at most

FocalEstimate estimate_focal_from_floor(const std::vector<LiftInput>& frames, int width, int height);

// Pinhole camera of the video plus the rotation from camera axes to the gravity-aligned output
// frame (y up). Output point X = up_from_camera * P_cam, P_cam = up_from_camera^T * X.
struct LiftedCamera {
  double focal_px = 0.0;
  std::string focal_source = "assumed";  // "given", "given fov", "metadata", "floor" or "assumed"
  FocalEstimate focal_estimate;          // the floor's, where it was tried
  Eigen::Vector2d principal_px = Eigen::Vector2d::Zero();
  int width = 0, height = 0;
  Eigen::Matrix3d up_from_camera = Eigen::Matrix3d::Identity();
  // How "up" was found (see above).
  std::string up_source = "trunk";  // "feet" (the floor), "feet+verticals", "feet+trunk", "verticals" or "trunk"
  int floor_vectors = 0;            // still-foot vectors used
  double up_residual_deg = 0.0;     // RMS angle of the floor vectors to the floor found (0 without any)
  double lean_deg = 0.0;            // angle between the up found (not the trunk's) and the mean trunk direction
  SceneVerticals verticals;         // the scene's vertical vanishing direction (found or why not)
  double up_to_verticals_deg = -1;  // angle between the up used and the verticals' (-1: none found)

  // Pixel of an output-frame point (for projecting a 3D sequence back into the video).
  Eigen::Vector2d project(const Eigen::Vector3d& output_point) const;
};

// Translation of the hip-centred body in camera coordinates (metres). Needs >= 2 landmarks with
// visibility > 0; Error(kInput) otherwise.
Eigen::Vector3d solve_translation(const LiftInput& frame, double focal_px, const Eigen::Vector2d& principal_px);

inline constexpr int kMinFloorVectors = 50;

// Camera intrinsics from the options, and the up direction from the frames: every frame of the
// video in order (a frame without a pose has an empty world_m), for the feet's stillness, and the
// scene's near-vertical edges (scene_segments of a few of its frames; empty: none looked for).
LiftedCamera estimate_camera(const std::vector<LiftInput>& frames, int width, int height, const LiftOptions& options,
                             const std::vector<SceneSegment>& scene = {});

// The 33 landmarks of a frame in the output frame: metres, y up, camera at the origin.
std::vector<Eigen::Vector3f> lift_frame(const LiftInput& frame, const LiftedCamera& camera);

}  // namespace reenact::pose
