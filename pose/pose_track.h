// PoseTrack: the pose stage's result for a whole video — every FramePose, the lifted camera and
// the 17-joint 3D body sequence (camera-fixed, gravity-aligned metres, y up; frames without a
// person marked invalid, not invented) — and its .npz file.
//
// File (.npz, numpy.load-able): the PoseSequence arrays (positions [T,17,3], fps, joint_names,
// parents, valid, source, ...) plus
//   landmarks_image  float32 [T, 33, 5]  x, y px, z px (hip-relative), visibility, presence
//   landmarks_world  float32 [T, 33, 3]  BlazePose world landmarks: metres, hip-centred, camera axes
//   landmarks_lifted float32 [T, 33, 3]  the same in the output frame (camera-fixed, y up)
//   h36m_image       float32 [T, 17, 2]  the 17 joints in image pixels
//   roi              float32 [T, 4]      centre x, centre y, side px, rotation rad
//   scores           float32 [T, 2]      detector score (0 while tracking), pose flag
//   pts_s            float64 [T]         frame timestamps
//   sides_swapped    int32   [T]         what reenact undid of the landmark model's output (pose/sides.h):
//                                        1 trunk, 2 arms, 4 legs labels swapped; 8 depth mirrored
//   camera_focal_px, camera_principal_px [2], camera_up_from_camera [3, 3], image_size [2],
//   camera_focal_source ("given" | "given fov" | "metadata" | "floor" | "assumed"), camera_up_source ("feet" | "feet+verticals" | "feet+trunk" | "verticals" | "trunk"),
//   camera_up_residual_deg, camera_lean_deg, camera_verticals [10] (found, up x y z in camera axes,
//   segments, inliers, spread, residual deg, uncertainty deg, angle to the up used), camera_verticals_note
//   (pose/lifting.h, pose/scene_verticals.h)
// so that the 3D sequence projects back into the video: pixel = K · (R^T · X) (LiftedCamera).
//
//   PoseTrack track = assemble_track(std::move(frames), width, height, fps, "walk.mp4", config);
//   save_pose_track(track, "walk.npz");
#pragma once

#include <string>
#include <vector>

#include "io/npz.h"
#include "io/core/pose_sequence.h"
#include "pose/pose_config.h"
#include "pose/sides.h"

namespace reenact::pose {

struct PoseTrack {
  std::vector<FramePose> frames;  // masks dropped
  LiftedCamera camera;
  PoseSequence body;              // H36M-17, lifted
  std::string landmark_model;
  SideReport sides;               // the left/right decision over the track (pose/sides.h)
  int64_t found() const;
};

// finish_track (sides, smoothing) with config.tracker, then lifting with config.lifting (`scene`:
// near-vertical edges of a few frames, the person left out, for the up direction).
// Error(kNoPerson) naming the source when no frame has a person.
PoseTrack assemble_track(std::vector<FramePose> frames, int width, int height, double fps, const std::string& source,
                         const PoseConfig& config, const std::vector<SceneSegment>& scene = {});
io::NpzArchive track_to_npz(const PoseTrack& track);
// The track track_to_npz wrote (landmarks, scores, camera, body; not the tracker's raw landmarks
// or masks). Error(kInput) naming the file when arrays are missing or do not match.
PoseTrack track_from_npz(const io::NpzArchive& npz);
void save_pose_track(const PoseTrack& track, const std::string& path);

}  // namespace reenact::pose
