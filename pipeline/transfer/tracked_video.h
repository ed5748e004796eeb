// TrackedVideo: what the transfer needs of a video's pose track — the lifted 3D body, its camera,
// the 17 joints in image pixels per frame, and (for a target) the clean plate of its background —
// computed once per video content and settings, and cached.
//
// A target's camera motion (pipeline/camera_motion.h) is measured in the same pass, and a
// hand-held target's plate built in its reference frame.
//
// Cache: $XDG_CACHE_HOME/reenact/tracks/ (else ~/.cache/reenact/tracks/), one `<key>.npz` (the
// pose track file of `reenact pose`), `<key>.plate.png` and `<key>.camera.npz` per video; key = FNV-1a 64 of the
// video's bytes and of the settings (landmark model, pose config, plate settings, format version).
// Entries are written atomically; a corrupt entry is recomputed (warned), never trusted. One
// tracking per key across processes: the tracker holds `<key>.lock` (io/file_lock.h) until the
// entry is written; another process wanting it waits, then reads it.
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
#include "io/pose_sequence.h"
#include "pipeline/camera_motion.h"
#include "pose/lifting.h"

namespace reenact::pipeline {

struct TrackingRequest {
  std::string config_path;          // pose settings (YAML, configs/pose/default.yaml); "" = defaults
  std::string landmark_model = "full";
  std::string models_dir;           // "" = pose::default_models_dir()
  bool clean_plate = false;         // also the background without the person (segmentation on)
  int plate_samples = 32;           // frames, evenly spread, the plate's median is taken over
  bool use_cache = true;
  bool strict = false;              // a damaged video (fewer frames than its header says, corrupt
                                    // packets) is Error(kInput); else its decodable frames are used
  std::string what = "video";       // "source" / "target", for messages
};

struct TrackedVideo {
  std::string video;
  int width = 0, height = 0;
  double fps = 0;
  PoseSequence body;                                          // H36M-17, lifted, camera-fixed
  pose::LiftedCamera camera;
  std::vector<std::optional<appearance::BodyKeypoints>> joints;  // [frames] image px, visibility
  cv::Mat plate;                                              // CV_8UC3 frame size (clean_plate), in
                                                              // camera_motion's reference frame
  double plate_hole_fraction = 0;
  CameraMotion camera_motion;                                 // (clean_plate) hand-held or static
  bool from_cache = false;
  double seconds = 0;                                         // spent tracking (0 on a cache hit)
};

using FrameProgress = std::function<void(int64_t done, int64_t total)>;

// Error(kInput) naming the video (missing, not a video), Error(kNoPerson) naming `what` and the
// video when nobody is found.
TrackedVideo track_video(const std::string& video, const TrackingRequest& request, const FrameProgress& progress = {});

// The cache folder (created on demand).
std::filesystem::path cache_dir(const std::string& sub);
// FNV-1a 64 of a file's bytes (Error(kInput) if unreadable), and of a string, as 16 hex digits.
std::string file_hash(const std::string& path);
std::string text_hash(const std::string& text);

// First frame whose 17 joints are all visible with visibility > min_visibility; -1 if none.
int64_t first_confident_frame(const TrackedVideo& v, float min_visibility = 0.5f);
// The default start posture: the first confident frame; else (a side view hides half the body
// from the landmark model's visibility) the frame with the highest mean visibility among those
// whose 17 joints all lie inside the picture; -1 if no frame has its whole body inside.
int64_t default_start_frame(const TrackedVideo& v);

}  // namespace reenact::pipeline
