// track_video: the pose stage's one entry point. A video's PoseTrack (every frame's landmarks, the
// lifted camera and 17-joint body) and, on request, the tracked person's mask on every frame —
// computed once per video content and settings, and cached. Every command that needs the pose of
// a video (pose, transfer, sample, appearance dataset / render, the fit, --check-pose) calls this.
//
// Settings: the pose config (tracker, smoothing, lifting), the landmark model, `masks` (which turns
// segmentation on) and `max_frames`. The frame rate is the stream's, unless the timestamps say
// otherwise (variable frame rate: their mean rate, so that the motion keeps its speed).
//
// Cache: io::cache_dir("tracks"), `<key>.npz` (the file `reenact pose` writes) and, with masks,
// `<key>.masks.npz` (uint8 [T, h, w] at mask_scale, has_mask [T]); key = FNV-1a 64 of the video's
// bytes and settings_text() of the settings. Entries are written atomically; a corrupt entry is
// recomputed (warned), never trusted. One tracking per key across processes: the tracker holds
// `<key>.lock` (io/file_lock.h) until the entry is written; another process waits, then reads it.
//
// A caller that needs the frames themselves (a clean plate, the camera motion) passes `visit`: it
// sees every frame with its pose and, with masks, the mask at frame size — during the tracking
// pass, or on a cache hit in a decoding pass (no model runs) over the cached poses.
//
//   TrackOptions o; o.masks = true;
//   VideoTrack v = track_video("target.mp4", o, {progress});
//   const PoseSequence& body = v.track.body;
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "io/video/frame.h"
#include "io/video/video_reader.h"
#include "pose/pose_config.h"
#include "pose/pose_track.h"

namespace reenact::pose {

inline constexpr int kMaskMaxSide = 640;  // kept masks' longer side (BlazePose's own mask is 256 px
                                          // in its ROI, so little is lost)

struct TrackOptions {
  PoseConfig config;                  // tracker and lifting settings (segmentation follows `masks`)
  std::string landmark_model = "full";  // lite | full | heavy
  std::string models_dir;             // "" = default_models_dir()
  bool masks = false;                 // keep the person's mask of every frame
  int64_t max_frames = 0;             // 0 = every frame
  bool use_cache = true;
  bool strict = false;                // a damaged video (fewer frames than its header says, corrupt
                                      // packets) is Error(kInput); else its decodable frames are used
  std::string what = "video";         // "source" / "target", for messages
};

struct VideoTrack {
  std::string video;
  PoseTrack track;                    // frames (landmarks, sides, scores), camera, body
  int width = 0, height = 0;
  std::vector<cv::Mat> masks;         // (masks) [frames] CV_8U 255 = person, frame size × mask_scale;
                                      // empty where there is none
  double mask_scale = 1;
  io::ReadIntegrity integrity;        // what reading the video found (frames, corrupt packets)
  std::string key;                    // the cache key ("" without the cache): entries derived from
                                      // this track (a clean plate) add to it
  bool from_cache = false;
  double seconds = 0;                 // spent tracking (0 on a cache hit)

  int64_t frames() const { return static_cast<int64_t>(track.frames.size()); }
  std::string damage() const { return integrity.damaged() ? integrity.describe() : ""; }
  // The mask of frame t at frame size (empty if none).
  cv::Mat full_mask(int64_t t) const;
};

struct TrackCallbacks {
  std::function<void(int64_t done, int64_t total)> progress;  // every frame; may throw to stop
  // About every 0.2 s while another process tracks the same video; may throw to give up.
  std::function<void(const std::string& holder, double seconds)> waiting;
  // Every frame in order with its pose (mask at frame size with masks); see above.
  std::function<void(const io::Frame& frame, const FramePose& pose, const cv::Mat& mask)> visit;
};

// Error(kInput) naming the video (missing, not a video, damaged under strict), Error(kNoPerson)
// naming `what` and the video when nobody is found, Error(kModel) for a bad pose model.
VideoTrack track_video(const std::string& video, const TrackOptions& options, const TrackCallbacks& callbacks = {});

// The key track_video caches `video` under with `options` (hashes the video's bytes).
std::string track_key(const std::string& video, const TrackOptions& options);

}  // namespace reenact::pose
