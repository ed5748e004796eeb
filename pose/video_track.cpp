#include "pose/video_track.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include <opencv2/imgproc.hpp>

#include <ATen/Parallel.h>

#include "io/cache.h"
#include "io/core/error.h"
#include "io/file_lock.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"

namespace reenact::pose {
namespace {

namespace fs = std::filesystem;
// 5: one track for every command (settings by value, masks, variable frame rates, max_frames).
// 6: up from the scene's vertical edges where the feet do not measure the floor.
constexpr const char* kCacheFormat = "reenact-track-cache-6";
constexpr int kSceneFrames = 5;  // frames whose edges are looked at for the scene's verticals

// The settings the video is tracked with: what the options ask for, segmentation as masks need.
PoseConfig effective_config(const TrackOptions& o) {
  PoseConfig c = o.config;
  c.tracker.segmentation = o.masks;
  return c;
}

io::NpzArchive masks_to_npz(const VideoTrack& v) {
  const int64_t T = v.frames();
  const int h = static_cast<int>(std::lround(v.height * v.mask_scale)), w = static_cast<int>(std::lround(v.width * v.mask_scale));
  io::NpyArray m;
  m.dtype = io::DType::kUInt8;
  m.shape = {T, h, w};
  m.data.assign(static_cast<size_t>(T) * h * w, 0);
  std::vector<uint8_t> has(static_cast<size_t>(T), 0);
  for (int64_t t = 0; t < T; ++t) {
    const cv::Mat& k = v.masks[t];
    if (k.empty()) continue;
    if (k.rows != h || k.cols != w || k.type() != CV_8U || !k.isContinuous())
      throw Error(ErrorCode::kOutput, "mask of frame " + std::to_string(t) + " is not " + std::to_string(w) + "x" +
                                          std::to_string(h));
    std::copy(k.data, k.data + static_cast<size_t>(h) * w, m.data.begin() + static_cast<size_t>(t) * h * w);
    has[t] = 1;
  }
  io::NpzArchive a;
  a.set("masks", std::move(m));
  a.set("has_mask", io::NpyArray::bools(has, {T}));
  a.set("mask_scale", io::NpyArray::scalar(v.mask_scale));
  return a;
}

void masks_from_npz(const io::NpzArchive& a, VideoTrack& v) {
  const io::NpyArray& m = a.get("masks");
  const std::vector<int64_t> has = a.get("has_mask").to_ints();
  const int64_t T = v.frames();
  if (m.dtype != io::DType::kUInt8 || m.shape.size() != 3 || m.shape[0] != T || static_cast<int64_t>(has.size()) != T)
    throw Error(ErrorCode::kInput, "masks '" + a.path() + "' do not match the track's " + std::to_string(T) + " frames");
  const int h = static_cast<int>(m.shape[1]), w = static_cast<int>(m.shape[2]);
  v.mask_scale = a.get("mask_scale").to_scalar();
  v.masks.assign(static_cast<size_t>(T), cv::Mat());
  for (int64_t t = 0; t < T; ++t)
    if (has[t])
      v.masks[t] = cv::Mat(h, w, CV_8U, const_cast<uint8_t*>(m.data.data() + static_cast<size_t>(t) * h * w)).clone();
}

io::NpyArray integrity_to_npz(const io::ReadIntegrity& r) {
  return io::NpyArray::doubles({double(r.frames_expected), double(r.frames_decoded), double(r.corrupt_packets),
                                r.first_corrupt_s, double(r.read_error), double(r.reached_end)}, {6});
}

io::ReadIntegrity integrity_from_npz(const io::NpzArchive& a) {
  const std::vector<double> v = a.get("video_integrity").to_doubles();
  if (v.size() != 6) throw Error(ErrorCode::kInput, "'" + a.path() + "': malformed video_integrity");
  io::ReadIntegrity r;
  r.frames_expected = int64_t(v[0]), r.frames_decoded = int64_t(v[1]), r.corrupt_packets = int(v[2]);
  r.first_corrupt_s = v[3], r.read_error = v[4] != 0, r.reached_end = v[5] != 0;
  return r;
}

[[noreturn]] void throw_damaged(const TrackOptions& o, const std::string& video, const std::string& damage) {
  throw Error(ErrorCode::kInput, "the " + o.what + " video '" + video + "': " + damage +
                                     "; --strict refuses it (without --strict the frames that decode are used)");
}

// A cached track's poses shown to `visit` with the video's frames (a decoding pass, no model).
void replay(const VideoTrack& v, const TrackCallbacks& cb) {
  io::VideoReader reader(v.video);
  int64_t t = 0;
  for (io::Frame f; t < v.frames() && reader.read(f); ++t) {
    cb.visit(f, v.track.frames[t], v.full_mask(t));
    if (cb.progress) cb.progress(t + 1, v.frames());
  }
}

// For a scope: the calling thread's torch intra-op threads and OpenCV's (process-wide) set to n,
// then as they were. Two videos tracked at once: the caller puts back its own (transfer's track_both).
class IntraOpThreads {
 public:
  explicit IntraOpThreads(int n) : before_(at::get_num_threads()), cv_before_(cv::getNumThreads()) {
    at::set_num_threads(n);
    cv::setNumThreads(n);
  }
  ~IntraOpThreads() {
    at::set_num_threads(before_);
    cv::setNumThreads(cv_before_);
  }
  IntraOpThreads(const IntraOpThreads&) = delete;
  IntraOpThreads& operator=(const IntraOpThreads&) = delete;

 private:
  int before_, cv_before_;
};

VideoTrack track_now(const std::string& video, io::VideoReader& reader, const TrackOptions& o, const TrackCallbacks& cb) {
  // BlazePose runs on one crop a frame: a second intra-op thread only waits (10 s of 720p video on
  // 2 cores: 7.1 s on one thread, 11.1 s on two waiting passively, the same CPU time; two spinning
  // threads 7.8 s at 180 % CPU). One thread, and the cores go to videos tracked side by side.
  const IntraOpThreads one(1);
  PoseConfig config = effective_config(o);
  config.lifting.metadata_focal_px = reader.info().metadata_focal_px();
  const auto models = PoseModels::load(o.models_dir.empty() ? default_models_dir() : o.models_dir,
                                       parse_landmark_model(o.landmark_model));
  PoseTracker tracker(config.tracker, models);
  VideoTrack v;
  v.video = video;
  v.width = reader.frame_width(), v.height = reader.frame_height();
  v.mask_scale = std::min(1.0, double(kMaskMaxSide) / std::max(v.width, v.height));
  const io::VideoInfo& info = reader.info();
  const int64_t total = o.max_frames > 0 ? std::min(o.max_frames, info.frame_count) : info.frame_count;
  std::vector<FramePose> frames;
  std::vector<SceneSegment> scene;
  const int64_t scene_step = std::max<int64_t>(1, total / kSceneFrames);
  const auto t0 = std::chrono::steady_clock::now();
  for (io::Frame f; (o.max_frames == 0 || reader.frames_read() < o.max_frames) && reader.read(f);) {
    FramePose p = tracker.process(f);
    const int64_t n = static_cast<int64_t>(frames.size());
    if (config.lifting.scene_verticals && n % scene_step == scene_step / 2 && n / scene_step < kSceneFrames) {
      const std::vector<SceneSegment> s = scene_segments(f.bgr, person_exclusion(p, f.bgr.size()));
      scene.insert(scene.end(), s.begin(), s.end());
    }
    if (cb.visit) cb.visit(f, p, p.found ? p.mask : cv::Mat());
    if (o.masks) {
      cv::Mat small;
      if (p.found && !p.mask.empty()) cv::resize(p.mask, small, cv::Size(), v.mask_scale, v.mask_scale, cv::INTER_AREA);
      v.masks.push_back(small);
    }
    p.mask.release();
    frames.push_back(std::move(p));
    if (cb.progress) cb.progress(static_cast<int64_t>(frames.size()), total);
  }
  v.integrity = reader.integrity();
  if (o.strict && v.integrity.damaged()) throw_damaged(o, video, v.integrity.describe());
  double fps = info.fps.value();
  if (frames.size() > 1) {
    const double span_s = frames.back().pts_s - frames.front().pts_s;
    const double mean_fps = (frames.size() - 1) / span_s;
    if (span_s > 0 && std::abs(mean_fps - fps) > 0.01 * fps) {
      spdlog::warn("'{}': variable frame rate ({:.2f} fps on average, {:.2f} stated); the pose sequence uses "
                   "the average, the pts_s array keeps every frame's time", video, mean_fps, fps);
      fps = mean_fps;
    }
  }
  try {
    v.track = assemble_track(std::move(frames), v.width, v.height, fps, video, config, scene);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kNoPerson && o.what != "video") throw Error(e.code(), "the " + o.what + " video: " + e.what());
    throw;
  }
  v.track.landmark_model = "blazepose-" + o.landmark_model;
  v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return v;
}

}  // namespace

cv::Mat VideoTrack::full_mask(int64_t t) const {
  if (t < 0 || t >= static_cast<int64_t>(masks.size()) || masks[t].empty()) return {};
  if (masks[t].cols == width && masks[t].rows == height) return masks[t];
  cv::Mat full;
  cv::resize(masks[t], full, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  return full;
}

std::string track_key(const std::string& video, const TrackOptions& o) {
  return io::text_hash(io::file_hash(video) + "|" + kCacheFormat + "|" + o.landmark_model + "|" +
                       settings_text(effective_config(o)) + "|masks=" + (o.masks ? "yes" : "no") +
                       "|max_frames=" + std::to_string(o.max_frames));
}

VideoTrack track_video(const std::string& video, const TrackOptions& o, const TrackCallbacks& cb) {
  io::VideoReader reader(video);  // a missing or corrupt video fails here, before any model loads
  effective_config(o).tracker.validate();
  fs::path npz_path, masks_path;
  std::string key;
  // The entry, if complete and readable (a corrupt one is tracked again, warned).
  auto from_cache = [&]() -> std::optional<VideoTrack> {
    if (!fs::exists(npz_path) || (o.masks && !fs::exists(masks_path))) return std::nullopt;
    VideoTrack v;
    try {
      const io::NpzArchive cached = io::NpzArchive::read(npz_path.string());
      v.integrity = integrity_from_npz(cached);
      v.video = video;
      v.track = track_from_npz(cached);
      v.width = v.track.camera.width, v.height = v.track.camera.height;
      if (o.masks) masks_from_npz(io::NpzArchive::read(masks_path.string()), v);
      v.key = key;
      v.from_cache = true;
    } catch (const Error& e) {
      spdlog::warn("cache entry for '{}' is unusable ({}); tracking again", video, e.what());
      return std::nullopt;
    }
    if (o.strict && v.integrity.damaged()) throw_damaged(o, video, v.integrity.describe());  // seen when it was tracked
    if (v.integrity.damaged()) spdlog::warn("'{}': {}", video, v.integrity.describe());  // as a fresh read warns
    spdlog::info("{} '{}': pose track from the cache ({})", o.what, video, npz_path.string());
    return v;
  };
  auto hit = [&](VideoTrack v) {
    if (cb.visit) replay(v, cb);
    return v;
  };
  std::unique_ptr<io::FileLock> lock;  // held from a miss until the entry is written
  if (o.use_cache) {
    key = track_key(video, o);
    const fs::path dir = io::cache_dir("tracks");
    npz_path = dir / (key + ".npz"), masks_path = dir / (key + ".masks.npz");
    // A hit needs no lock (entries appear by rename, whole), so a read-only shared cache still serves.
    if (auto v = from_cache()) return hit(std::move(*v));
    bool said = false;
    lock = std::make_unique<io::FileLock>((dir / (key + ".lock")).string(), "tracking of '" + video + "'",
                                          [&](const std::string& holder, double seconds) {
                                            if (cb.waiting) cb.waiting(holder, seconds);
                                            if (!said)
                                              spdlog::info("{} '{}': waiting for its tracking by another process ({})",
                                                           o.what, video, holder);
                                            said = true;
                                          });
    if (auto v = from_cache()) return hit(std::move(*v));  // tracked by the process we waited for
    for (const fs::path& p : {npz_path, masks_path}) io::remove_stale_parts(p.string(), 0);
  }
  VideoTrack v = track_now(video, reader, o, cb);
  v.key = key;
  if (o.use_cache) {
    try {  // the cache saves time, it is not the result: a full disk there must not fail the command
      if (o.masks) masks_to_npz(v).write(masks_path.string());  // first: the track's presence says the entry is whole
      io::NpzArchive npz = track_to_npz(v.track);
      npz.set("video_integrity", integrity_to_npz(v.integrity));  // for a --strict run from the cache
      npz.write(npz_path.string());
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kOutput) throw;
      spdlog::warn("the pose track of '{}' is not cached: {}", video, e.what());
      v.key.clear();  // nothing derived from it is cached either
    }
  }
  return v;
}

}  // namespace reenact::pose
