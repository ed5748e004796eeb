// Skeleton render: draws a 3D PoseSequence as a stick figure seen by a fixed perspective camera
// and writes it as a video, the first thing a user looks at after pose estimation or transfer.
//
// In: PoseSequence (T x J joints in metres, right-handed, y up, any skeleton: H36M-17 or a raw
// mocap rig of 20-100 joints). Out: BGR frames (render_frame) or an mp4 at the sequence's exact
// frame rate (render_video). Left-side bones are blue, right-side red, centre grey (sides come from
// joint names, see body_side); invalid frames show "no pose" and no figure. The camera frames the
// whole clip once and stays fixed, so a walk visibly moves across the picture.
// Errors: Error(kConfig) naming the RenderOptions field, Error(kInput) for an unusable sequence,
// Error(kOutput) naming the file when the video cannot be written.
//
//   pipeline::render_video(load_pose_sequence("walk.npz"), "walk.mp4", pipeline::RenderOptions{});
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "io/core/pose_sequence.h"
#include "io/video/video_info.h"
#include "pipeline/render/body_side.h"  // BodySide, body_side, body_sides

namespace reenact::pipeline {

struct RenderOptions {
  int width = 960;              // output size in pixels; 4:3 suits a standing person plus some ground
  int height = 720;
  double elevation_deg = 15;    // camera above the horizon, degrees, (-89, 89): a little from above
                                // shows the ground grid and separates the feet without foreshortening
  double azimuth_deg = NAN;     // camera direction around the vertical axis, degrees: 0 = camera on +z
                                // looking towards -z, 90 = on +x. NAN = automatic: in front of the
                                // person's mean facing direction (facing_azimuth_deg)
  double fov_deg = 40;          // vertical field of view, degrees, (1, 170): a normal lens, mild perspective
  double margin = 0.1;          // fraction of the image kept free on each side around the motion, [0, 0.45)
  double bone_width_m = 0.04;   // bone thickness in metres (drawn in perspective, thinner for short
                                // bones such as fingers); 4 cm reads as a limb at any distance
  bool ground_grid = true;      // 0.5 m grid on the lowest joint height of the clip (the floor)
  bool trail = true;            // root trajectory on the floor: whole path faint, the part so far dark
  bool overlay = true;          // top line: frame, time, action, source file; left/right colour key
  void validate() const;        // Error(kConfig): "render.fov_deg = 0: must be in (1, 170)"
};

// A pinhole camera with square pixels: world metres -> image pixels (x right, y down).
struct Camera {
  Eigen::Vector3f eye = Eigen::Vector3f::Zero();            // camera centre, world metres
  Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();   // world -> camera; rows: right, up, forward
  float focal_px = 1;                                       // pixels per unit tangent
  Eigen::Vector2f centre_px = Eigen::Vector2f::Zero();      // principal point (image centre)
  int width = 0, height = 0;                                // image size in pixels
  double azimuth_deg = 0, elevation_deg = 0;                // how frame_motion placed it (logs, tests)
  // Bounding box of the clip's valid joints that frame_motion framed, world metres; the floor (grid,
  // trail, shadow) lies at motion_min.y. Kept here so render_frame need not rescan the whole clip
  // for every frame (that would make a video O(T^2)).
  Eigen::Vector3f motion_min = Eigen::Vector3f::Zero(), motion_max = Eigen::Vector3f::Zero();

  // Camera at `eye` looking at `target`, world y up, vertical field of view fov_deg.
  static Camera look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, double fov_deg, int width,
                        int height);
  // x right, y up, z forward, metres.
  Eigen::Vector3f to_camera(const Eigen::Vector3f& world) const { return rotation * (world - eye); }
  // Distance in front of the camera along its axis, metres (<= 0: behind it, not drawable).
  float depth(const Eigen::Vector3f& world) const { return rotation.row(2).dot(world - eye); }
  // Pixel position; meaningful only where depth() > 0.
  Eigen::Vector2f project(const Eigen::Vector3f& world) const;
};

// Azimuth (RenderOptions convention) of the person's mean facing direction over the valid frames:
// (left - right) x up from mirrored hip/shoulder pairs, else from all mirrored pairs; without any,
// the minor horizontal axis of the joint cloud (a body is wider than deep; its sign is then a guess).
// 0 when there is no valid frame.
double facing_azimuth_deg(const PoseSequence& seq);

// A fixed camera that sees every valid joint of the clip inside the image with options.margin, from the
// options' direction: at the distance where the joints just fit (the joints, not their bounding box,
// so a diagonal walk is not shown small), slid sideways so the projected motion is centred. A clip
// without valid frames is framed as a 1.8 m person at the origin.
Camera frame_motion(const PoseSequence& seq, const RenderOptions& options);

// Frame t as BGR (CV_8UC3, options.width x options.height). t in [0, seq.frames).
cv::Mat render_frame(const PoseSequence& seq, int64_t t, const Camera& camera, const RenderOptions& options);

// The exact video rate for a sequence rate: integers give n/1, NTSC-like rates (29.97, 59.94, 23.976)
// give n*1000/1001, anything else the nearest millihertz (e.g. 12.5 -> 25/2).
io::Rational video_frame_rate(double fps);

// Renders every frame to an mp4 (H.264, atomic: nothing is left at out_path on failure).
// progress(done, total) is called after each frame.
void render_video(const PoseSequence& seq, const std::string& out_path, const RenderOptions& options,
                  const std::function<void(int64_t done, int64_t total)>& progress = {});

}  // namespace reenact::pipeline
