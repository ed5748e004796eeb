#include "pipeline/transfer/tracked_video.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "io/error.h"
#include "io/npz.h"
#include "io/video_reader.h"
#include "pipeline/clean_plate.h"
#include "pipeline/file_output.h"
#include "pipeline/interrupt.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/pose_config.h"
#include "pose/pose_models.h"
#include "pose/pose_track.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
constexpr const char* kCacheFormat = "reenact-track-cache-1";

uint64_t fnv1a(const char* data, size_t n, uint64_t h = 1469598103934665603ull) {
  for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 1099511628211ull;
  return h;
}

std::string hex(uint64_t h) {
  char s[17];
  std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(h));
  return s;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, "cannot read '" + path + "'");
  return {std::istreambuf_iterator<char>(in), {}};
}

// The pose track file's arrays the transfer uses.
TrackedVideo from_track_npz(const io::NpzArchive& npz, const std::string& video) {
  TrackedVideo v;
  v.video = video;
  v.body = from_npz(npz);
  v.fps = v.body.fps;
  const std::vector<int64_t> size = npz.get("image_size").to_ints();
  v.width = static_cast<int>(size.at(0)), v.height = static_cast<int>(size.at(1));
  v.camera.width = v.width, v.camera.height = v.height;
  v.camera.focal_px = npz.get("camera_focal_px").to_scalar();
  const std::vector<double> c = npz.get("camera_principal_px").to_doubles();
  v.camera.principal_px = {c.at(0), c.at(1)};
  const std::vector<double> r = npz.get("camera_up_from_camera").to_doubles();
  for (int i = 0; i < 9; ++i) v.camera.up_from_camera(i / 3, i % 3) = r.at(i);
  const std::vector<float> xy = npz.get("h36m_image").to_floats();
  const std::vector<float> lm = npz.get("landmarks_image").to_floats();
  const int64_t T = v.body.frames;
  if (static_cast<int64_t>(xy.size()) != T * 34 || static_cast<int64_t>(lm.size()) != T * 165)
    throw Error(ErrorCode::kInput, "pose track of '" + video + "': h36m_image / landmarks_image do not match positions");
  v.joints.resize(T);
  for (int64_t t = 0; t < T; ++t) {
    if (!v.body.is_valid(t)) continue;
    std::array<float, 33> vis;
    for (int j = 0; j < 33; ++j) vis[j] = lm[(t * 33 + j) * 5 + 3];
    appearance::BodyKeypoints kp;
    kp.visibility = pose::h36m_visibility_from_blazepose(vis);
    for (int j = 0; j < 17; ++j) kp.px[j] = {xy[t * 34 + 2 * j], xy[t * 34 + 2 * j + 1]};
    v.joints[t] = kp;
  }
  return v;
}

}  // namespace

fs::path cache_dir(const std::string& sub) {
  fs::path base;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    base = x;
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    base = fs::path(home) / ".cache";
  } else {
    base = fs::temp_directory_path();
  }
  const fs::path dir = base / "reenact" / sub;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot create the cache folder '" + dir.string() + "': " + ec.message() +
                                              " (set XDG_CACHE_HOME, or use --no-cache)");
  return dir;
}

std::string file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, "cannot read '" + path + "'");
  std::vector<char> buf(1 << 20);
  uint64_t h = 1469598103934665603ull;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = fnv1a(buf.data(), static_cast<size_t>(in.gcount()), h);
  }
  return hex(h);
}

std::string text_hash(const std::string& text) { return hex(fnv1a(text.data(), text.size())); }

int64_t first_confident_frame(const TrackedVideo& v, float min_visibility) {
  for (size_t t = 0; t < v.joints.size(); ++t) {
    if (!v.joints[t]) continue;
    const auto& vis = v.joints[t]->visibility;
    if (*std::min_element(vis.begin(), vis.end()) > min_visibility) return static_cast<int64_t>(t);
  }
  return -1;
}

int64_t default_start_frame(const TrackedVideo& v) {
  const int64_t first = first_confident_frame(v);
  if (first >= 0) return first;
  int64_t best = -1;
  double best_score = 0;
  for (size_t t = 0; t < v.joints.size(); ++t) {
    if (!v.joints[t]) continue;
    const auto& k = *v.joints[t];
    const bool inside = std::all_of(k.px.begin(), k.px.end(), [&](const Eigen::Vector2f& p) {
      return p.x() >= 0 && p.y() >= 0 && p.x() < v.width && p.y() < v.height;
    });
    double mean = 0;
    for (float x : k.visibility) mean += x / 17;
    if (inside && mean > best_score) best = static_cast<int64_t>(t), best_score = mean;
  }
  if (best >= 0)
    spdlog::info("'{}': no frame shows all 17 joints confidently; starting from frame {} (mean visibility {:.2f})",
                 v.video, best, best_score);
  return best;
}

TrackedVideo track_video(const std::string& video, const TrackingRequest& r, const FrameProgress& progress) {
  io::VideoReader reader(video);  // a missing or corrupt video fails here, before any model loads
  const std::string config_text = r.config_path.empty() ? "" : read_text(r.config_path);
  const std::string key = text_hash(file_hash(video) + "|" + kCacheFormat + "|" + r.landmark_model + "|" + config_text +
                                    "|plate=" + (r.clean_plate ? std::to_string(r.plate_samples) : "no"));
  fs::path npz_path, plate_path;
  if (r.use_cache) {
    const fs::path dir = cache_dir("tracks");
    npz_path = dir / (key + ".npz"), plate_path = dir / (key + ".plate.png");
    if (fs::exists(npz_path) && (!r.clean_plate || fs::exists(plate_path))) {
      try {
        TrackedVideo v = from_track_npz(io::NpzArchive::read(npz_path.string()), video);
        if (r.clean_plate) {
          v.plate = cv::imread(plate_path.string(), cv::IMREAD_COLOR);
          if (v.plate.cols != v.width || v.plate.rows != v.height)
            throw Error(ErrorCode::kInput, "clean plate '" + plate_path.string() + "' is unreadable");
        }
        v.from_cache = true;
        spdlog::info("{} '{}': pose track from the cache ({})", r.what, video, npz_path.string());
        return v;
      } catch (const Error& e) {
        spdlog::warn("cache entry for '{}' is unusable ({}); tracking again", video, e.what());
      }
    }
  }

  pose::PoseConfig config = r.config_path.empty() ? pose::PoseConfig{} : pose::read_pose_config(r.config_path);
  config.tracker.segmentation = r.clean_plate;
  const auto models = pose::PoseModels::load(r.models_dir.empty() ? pose::default_models_dir() : r.models_dir,
                                             pose::parse_landmark_model(r.landmark_model));
  pose::PoseTracker tracker(config.tracker, models);
  const int64_t total = reader.info().frame_count;
  const int64_t every = std::max<int64_t>(1, total / std::max(r.plate_samples, 1));
  std::vector<pose::FramePose> frames;
  std::vector<cv::Mat> plate_frames, plate_masks;
  const auto t0 = std::chrono::steady_clock::now();
  for (io::Frame f; reader.read(f);) {
    throw_if_interrupted();
    pose::FramePose p = tracker.process(f);
    if (r.clean_plate && f.index % every == 0 && static_cast<int>(plate_frames.size()) < r.plate_samples) {
      plate_frames.push_back(f.bgr.clone());
      plate_masks.push_back(p.found ? p.mask.clone() : cv::Mat());
    }
    p.mask.release();
    frames.push_back(std::move(p));
    if (progress) progress(static_cast<int64_t>(frames.size()), total);
  }
  pose::PoseTrack track;
  try {
    track = pose::assemble_track(std::move(frames), reader.frame_width(), reader.frame_height(),
                                 reader.info().fps.value(), video, config.lifting);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kNoPerson) throw Error(e.code(), "the " + r.what + " video: " + e.what());
    throw;
  }
  track.landmark_model = "blazepose-" + r.landmark_model;
  const io::NpzArchive npz = pose::track_to_npz(track);
  TrackedVideo v = from_track_npz(npz, video);
  v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.clean_plate) {
    const CleanPlate plate = build_clean_plate(plate_frames, plate_masks, {});
    v.plate = plate.bgr;
    v.plate_hole_fraction = plate.hole_fraction;
    if (plate.hole_fraction > 0.01)
      spdlog::warn("{} '{}': {:.1f} % of the background is never visible (the person covers it on every sampled "
                   "frame); it is inpainted", r.what, video, 100 * plate.hole_fraction);
  }
  if (r.use_cache) {
    npz.write(npz_path.string());
    if (r.clean_plate) write_png(v.plate, plate_path);
  }
  return v;
}

}  // namespace reenact::pipeline
