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
// alone (source "trunk"). The
// trunk leans (walking, bowing), the floor does not: on a walk leaning 21°, the trunk-only up was
// off by about as much. Reported: which was used, the floor vectors' RMS angle to the floor
// (residual) and the angle between floor normal and trunk (the mean lean). The output frame is the
// camera's with y flipped to point up and z to point toward the camera (right-handed, y up, the
// camera at the origin looking along -z), tilted by the smallest rotation that makes "up" +y.
// Limits: the focal length is assumed (default: 60 deg horizontal field of view, a common phone /
// webcam lens) unless given; an error in f scales the recovered depth and path length alike.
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

namespace reenact::pose {

// The landmarks of one frame that lifting needs (33 BlazePose body landmarks).
struct LiftInput {
  std::vector<Eigen::Vector3f> world_m;   // [33] metres, hip-centred, camera axes (x right, y down, z away)
  std::vector<Eigen::Vector2f> image_px;  // [33] pixels
  std::vector<float> visibility;          // [33] 0..1, weights of the correspondences
};

struct LiftOptions {
  double focal_px = 0.0;              // 0 = from horizontal_fov_deg and the image width
  double horizontal_fov_deg = 60.0;   // assumed lens when focal_px is not given
  void validate() const;              // Error(kConfig)
};

// Pinhole camera of the video plus the rotation from camera axes to the gravity-aligned output
// frame (y up). Output point X = up_from_camera * P_cam, P_cam = up_from_camera^T * X.
struct LiftedCamera {
  double focal_px = 0.0;
  Eigen::Vector2d principal_px = Eigen::Vector2d::Zero();
  int width = 0, height = 0;
  Eigen::Matrix3d up_from_camera = Eigen::Matrix3d::Identity();
  // How "up" was found (see above).
  std::string up_source = "trunk";  // "feet" (the floor), "feet+trunk" or "trunk"
  int floor_vectors = 0;            // still-foot vectors used
  double up_residual_deg = 0.0;     // RMS angle of the floor vectors to the floor found (0 without any)
  double lean_deg = 0.0;            // angle between the floor normal and the mean trunk direction

  // Pixel of an output-frame point (for projecting a 3D sequence back into the video).
  Eigen::Vector2d project(const Eigen::Vector3d& output_point) const;
};

// Translation of the hip-centred body in camera coordinates (metres). Needs >= 2 landmarks with
// visibility > 0; Error(kInput) otherwise.
Eigen::Vector3d solve_translation(const LiftInput& frame, double focal_px, const Eigen::Vector2d& principal_px);

inline constexpr int kMinFloorVectors = 50;

// Camera intrinsics from the options, and the up direction from the frames: every frame of the
// video in order (a frame without a pose has an empty world_m), for the feet's stillness.
LiftedCamera estimate_camera(const std::vector<LiftInput>& frames, int width, int height, const LiftOptions& options);

// The 33 landmarks of a frame in the output frame: metres, y up, camera at the origin.
std::vector<Eigen::Vector3f> lift_frame(const LiftInput& frame, const LiftedCamera& camera);

}  // namespace reenact::pose
