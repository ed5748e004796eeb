// Where the re-enacted body goes in the target's scene. The behavior model's output is a
// posture-independent dynamics code decoded from the target's start posture; its root motion is
// in metres of the source's body frame and blind to what the target's camera sees. Before the
// result is projected into the target's picture, its root is placed (`--root`):
//
//   source    the root motion as the model made it (physical metres; may leave the picture)
//   in-place  the horizontal root translation removed (turns and vertical motion kept)
//   scene     (default) the source's ground path steered into the part of the target's floor the
//             camera sees: every frame's whole body inside the picture with a margin (no less
//             than the start posture itself keeps), and never nearer to the camera than the target
//             person came in their own video (× nearest_factor). First a plan: the one turn at the
//             start (multiples of 15°, ties to the smallest) after which the path at full stride
//             stays seen longest — a walk across a narrow frame turns into its depth and keeps its
//             stride; the start posture is turned by it about the vertical from frame 0
//             (face_the_plan). Then, where the path would still leave, the body turns (at most
//             max_turn_deg_s, the joints rotated with the path, so it walks where it faces) and,
//             where turning cannot keep it inside, its stride shortens (scale < 1) down to
//             stepping in place.
//             Where the target's up axis comes from the trunk (no floor the feet measure, no
//             vertical edges in the scene: pose/lifting.h) the floor's tilt is a guess, and a walk
//             across it would float or sink against what the picture shows: the body is held within
//             0.25 m of where the target person went ("footprint") — unless the backdrop is plain
//             (edge_share below plain_edge_share: a seamless studio wall), where nothing shows the
//             floor and the picture is the region again.
//
// Then the feet: the decoded body is moved onto the target's floor (its feet's level eased in
// from frame 0), contact frames (a foot within contact_height_m of the floor and slower than
// contact_speed_m_s) are found on the placed motion, and the root is shifted horizontally (the
// whole body, bone lengths kept) so that a contact foot stays where it touched down; its level is
// the floor move's (lift_feet: also raised or lowered onto the floor frame by frame — that bob
// changed the behavior the encoder reads, d_β +13–25 % on three pairs: docs/results/placement.md).
// foot_stats() reports skate (mean horizontal speed of contact feet, mm per frame) and float (mean
// contact-foot height above the floor, mm).
//
// Upright (scene and in-place): where the body's lean — its trunk direction's median over a second
// — is further from the up axis than allowed_tilt_deg (the caller passes the source's, lean_deg),
// that frame is rotated about its lower ankle by the excess (eased in from frame 0 over
// upright_ease_s), so a body that starts leaning on a railing, or that the model makes lean into a
// walk, does not travel leaning; a bow or a sway faster than the average is the behavior's.
//
// All in the target's lifted frame (camera-fixed, gravity-aligned metres, y up; pose/lifting.h).
//
//   Placement p = place_motion(result, target, at, RootMode::kScene, {});
//   ProjectedMotion m = project_into(p.motion, target, at, fps_out, backdrop);
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/core/pose_sequence.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/tracked_video.h"

namespace reenact::pipeline {

enum class RootMode { kScene, kSource, kInPlace };
RootMode parse_root_mode(const std::string& name);  // "scene" | "source" | "in-place"; Error(kUsage)
const char* to_string(RootMode mode);

struct PlacementOptions {
  double margin = 0.03;            // share of the frame's width / height the body keeps from the edges
  double nearest_factor = 0.9;     // depth >= this × the target person's nearest depth in their video
  double max_turn_deg_s = 90;      // steering: the fastest turn of the path (and body)
  bool face_the_plan = true;       // the plan's turn is the start posture's facing (turned about the
                                   // vertical from frame 0, the behavior unchanged) rather than a
                                   // turn walked in the first window (a walk's mean d_β 3.50 instead of 7.95: results/placement.md)
  double lookahead_s = 1.0;        // steering: how far ahead the path is checked
  bool plant_feet = true;          // the contact-foot correction
  bool lift_feet = false;          // ... also lifting contact feet onto the floor frame by frame
  double contact_height_m = 0.06;  // a foot this near the floor ...
  double contact_speed_m_s = 0.35; // ... and slower than this touches it
  bool upright = true;             // straighten a lean beyond allowed_tilt_deg
  double allowed_tilt_deg = 10;    // the lean the output may keep (transfer: the source's lean_deg)
  double upright_ease_s = 1.0;     // the straightening grows to its full angle over this long
  double plain_edge_share = kPlainEdgeShare;  // a plate with edges (Sobel > 40) on fewer pixels than this is a
                                   // plain backdrop: no floor to contradict a walk (see plain_share)
  void validate() const;           // Error(kUsage)
};

struct FootStats {
  double skate_mm = 0;             // mean horizontal speed of contact feet, mm per frame
  double float_mm = 0;             // mean height of contact feet above the floor, mm
  double contact_fraction = 0;     // of foot-frames in contact
};

struct Placement {
  PoseSequence motion;             // the result with its root placed
  RootMode mode = RootMode::kScene;
  double scale = 1;                // smallest stride scale used (1 = the source's path as it is)
  double planned_turn_deg = 0;     // the turn at the start after which the path stays seen longest
  double max_turn_deg = 0;         // largest heading change made (the plan's included)
  int64_t steered_frames = 0;      // frames where the heading differs from the plan's
  std::string region;              // scene: "picture" (camera and floor) or "footprint" (fallback)
  std::string note;                // why a fallback was taken
  double floor_y = 0;              // the target's floor height (output frame, metres)
  double floor_shift_m = 0;        // scene: how far the decoded feet were moved onto that floor
  double nearest_depth_m = 0;      // the scene's depth limit
  std::vector<Eigen::Vector2d> source_path, placed_path;  // pelvis on the floor (x, z) per frame
  std::vector<Eigen::Vector2d> region_outline;            // the allowed floor region (x, z), for plots
  FootStats feet_before, feet_after;                      // of the placed motion, before and after planting
  double start_tilt_deg = 0;       // the start posture's trunk tilt
  double straightened_deg = 0;     // the largest rotation the upright correction made (0: none)
};

// `result`: the behavior's output in target.body's frame, frame 0 = the target's posture at `at`.
Placement place_motion(const PoseSequence& result, const TrackedVideo& target, int64_t at, RootMode mode,
                       const PlacementOptions& options);

// The target's floor height: the level of its feet over the frames where they are lowest.
double floor_height(const PoseSequence& body);
FootStats foot_stats(const PoseSequence& seq, double floor_y, const PlacementOptions& options = {});
// The mean angle (degrees) of the lean's slow part — the trunk direction's per-axis median over a
// second — to the up axis: what the upright correction compares (PlacementOptions::allowed_tilt_deg).
double lean_deg(const PoseSequence& seq);
// Mean angle (degrees) between the trunk (pelvis -> thorax) and the up axis over the valid frames.
double trunk_tilt_deg(const PoseSequence& seq);

}  // namespace reenact::pipeline
