// TrackedVideo: what the transfer needs of a video — its one pose track (pose/video_track.h: the
// lifted 3D body, its camera, every frame's landmarks and, for a target, the person's masks) with
// the 17 joints in image pixels per frame, and for a target the clean plate of its background and
// the camera motion, measured in the same decoding pass (a hand-held target's plate is built in
// its reference frame).
//
// Cache: the track is pose::track_video's; the plate and camera motion are
// `<track key>.plate-<samples>-v5.png`, `….holes.png` and `….camera.npz` beside it, written atomically under
// `….lock`, so one process makes them and the others wait and read them.
//
//   TrackingRequest r; r.clean_plate = true;
//   TrackedVideo target = track_video("target.mp4", r, progress);
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"
#include "io/core/pose_sequence.h"
#include "pipeline/transfer/camera_motion.h"
#include "pose/lifting.h"
#include "pose/video_track.h"

namespace reenact::pipeline {

struct TrackingRequest {
  std::string config_path;          // pose settings (YAML, configs/pose/default.yaml); "" = defaults
  std::string landmark_model = "full";
  std::string models_dir;           // "" = pose::default_models_dir()
  bool clean_plate = false;         // also the person's masks and the background without the person
  int plate_samples = 32;           // frames, evenly spread, the plate's median is taken over
  bool use_cache = true;
  bool strict = false;              // a damaged video (fewer frames than its header says, corrupt
                                    // packets) is Error(kInput); else its decodable frames are used
  std::string what = "video";       // "source" / "target", for messages

  pose::TrackOptions pose_options() const;  // the pose stage's settings this asks for
};

struct TrackedVideo {
  pose::VideoTrack pose;                                      // the one track of this video
  std::string video;
  int width = 0, height = 0;
  double fps = 0;
  PoseSequence body;                                          // H36M-17, lifted, camera-fixed
  pose::LiftedCamera camera;
  std::vector<std::optional<appearance::BodyKeypoints>> joints;  // [frames] image px, visibility
  cv::Mat plate;                                              // CV_8UC3 frame size (clean_plate), in
                                                              // camera_motion's reference frame
  cv::Mat plate_holes;              // CV_8U, 255 where no sampled frame showed the background
  double plate_hole_fraction = 0;
  double plate_hole_contrast = 0;  // how much its filled never-seen region stands out (grey levels)
  double plate_hole_detail = 0;    // its detail beside the ring's (clean_plate.h: hole_texture_ratio)
  CameraMotion camera_motion;                                 // (clean_plate) hand-held or static
  bool from_cache = false;
  double seconds = 0;                                         // spent tracking (0 on a cache hit)
};

using FrameProgress = std::function<void(int64_t done, int64_t total)>;

// The person's pixels the clean plate leaves out on one frame: the segmentation mask (CV_8U, 255 =
// person; empty = none) and the feet's region — the hull of both feet's ankle, heel and toe
// landmarks and of the same a foot's length lower (at least a tenth of the body's height: a foot
// seen from the front is short), grown by half that — which the mask
// often misses (white shoes on a pale floor) and where the contact shadow and a glossy floor's
// reflection lie; a plate that keeps them shows a dark blob or a faint ghost of the feet on the
// floor in every output frame.
cv::Mat plate_person_mask(const pose::FramePose& pose, const cv::Mat& mask, cv::Size size);

// Error(kInput) naming the video (missing, not a video), Error(kNoPerson) naming `what` and the
// video when nobody is found.
TrackedVideo track_video(const std::string& video, const TrackingRequest& request, const FrameProgress& progress = {});

// The default start posture: a frame the behavior model can start from — the whole body inside
// the picture, confident joints, and standing as the training clips start (trunk upright, both
// feet on the floor): score = mean visibility (+0.2 if every joint is confident) − trunk tilt / 60°
// − 2 × (the higher foot's height above the floor − 8 cm, if positive); the earliest frame within
// 0.05 of the best score. frame −1 if no frame has its whole body inside.
struct StartChoice {
  int64_t frame = -1;
  double score = 0, mean_visibility = 0, trunk_tilt_deg = 0, foot_height_m = 0;
  int64_t candidates = 0;  // frames with the whole body inside
  std::string why;
};
StartChoice choose_start_frame(const TrackedVideo& v);

}  // namespace reenact::pipeline
