#include "pipeline/transfer/tracked_video.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <optional>

#include <opencv2/imgcodecs.hpp>

#include "io/error.h"
#include "io/file_lock.h"
#include "io/npz.h"
#include "io/video_reader.h"
#include "pipeline/clean_plate.h"
#include "pipeline/file_output.h"
#include "pipeline/interrupt.h"
#include "pipeline/transfer/backdrop.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/pose_config.h"
#include "pose/pose_models.h"
#include "pose/pose_track.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
constexpr const char* kCacheFormat = "reenact-track-cache-4";  // 2: camera motion; 3: whole-track sides, up from the feet; 4: focal length estimated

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

io::NpzArchive camera_to_npz(const CameraMotion& m) {
  io::NpzArchive a;
  const int64_t T = static_cast<int64_t>(m.frames.size());
  std::vector<double> h, rms, inl, corner, gain, offset;
  std::vector<int32_t> points;
  std::vector<uint8_t> ok;
  for (const FrameAlignment& f : m.frames) {
    for (int i = 0; i < 9; ++i) h.push_back(f.to_reference(i / 3, i % 3));
    rms.push_back(f.rms_px), inl.push_back(f.inlier_fraction), corner.push_back(f.corner_shift_px);
    for (int c = 0; c < 3; ++c) gain.push_back(f.gain[c]), offset.push_back(f.offset[c]);
    points.push_back(f.points), ok.push_back(f.ok);
  }
  a.set("to_reference", io::NpyArray::doubles(h, {T, 3, 3}));
  a.set("rms_px", io::NpyArray::doubles(rms, {T}));
  a.set("inlier_fraction", io::NpyArray::doubles(inl, {T}));
  a.set("corner_shift_px", io::NpyArray::doubles(corner, {T}));
  a.set("gain_bgr", io::NpyArray::doubles(gain, {T, 3}));
  a.set("offset_bgr", io::NpyArray::doubles(offset, {T, 3}));
  a.set("points", io::NpyArray::int32s(points, {T}));
  a.set("ok", io::NpyArray::bools(ok, {T}));
  a.set("summary", io::NpyArray::doubles({double(m.reference), double(m.is_static), double(m.aligned),
                                          double(m.measurable), double(m.failed), m.max_corner_shift_px,
                                          m.median_rms_px, m.min_inlier_fraction, m.seconds}, {9}));
  return a;
}

CameraMotion camera_from_npz(const io::NpzArchive& a, int64_t frames) {
  CameraMotion m;
  const std::vector<double> h = a.get("to_reference").to_doubles(), rms = a.get("rms_px").to_doubles(),
                            inl = a.get("inlier_fraction").to_doubles(), corner = a.get("corner_shift_px").to_doubles(),
                            gain = a.get("gain_bgr").to_doubles(), offset = a.get("offset_bgr").to_doubles(),
                            s = a.get("summary").to_doubles();
  const std::vector<int64_t> points = a.get("points").to_ints(), ok = a.get("ok").to_ints();
  const size_t T = rms.size();
  if (static_cast<int64_t>(T) != frames || h.size() != 9 * T || inl.size() != T || corner.size() != T ||
      gain.size() != 3 * T || offset.size() != 3 * T || points.size() != T || ok.size() != T || s.size() != 9)
    throw Error(ErrorCode::kInput, "camera motion arrays do not match the track");
  for (size_t t = 0; t < T; ++t) {
    FrameAlignment f;
    for (int i = 0; i < 9; ++i) f.to_reference(i / 3, i % 3) = h[9 * t + i];
    f.rms_px = rms[t], f.inlier_fraction = inl[t], f.corner_shift_px = corner[t];
    f.gain = {gain[3 * t], gain[3 * t + 1], gain[3 * t + 2]};
    f.offset = {offset[3 * t], offset[3 * t + 1], offset[3 * t + 2]};
    f.points = static_cast<int>(points[t]), f.ok = ok[t] != 0;
    m.frames.push_back(f);
  }
  m.reference = static_cast<int64_t>(s[0]), m.is_static = s[1] != 0, m.aligned = s[2] != 0, m.measurable = s[3] != 0;
  m.failed = static_cast<int64_t>(s[4]), m.max_corner_shift_px = s[5], m.median_rms_px = s[6];
  m.min_inlier_fraction = s[7], m.seconds = s[8];
  return m;
}

// A static camera's motion for every frame, from the check on some of them.
CameraMotion static_motion(const CameraMotion& check, int64_t frames) {
  CameraMotion m = check;
  m.frames.assign(static_cast<size_t>(frames), FrameAlignment{});
  return m;
}

// Every frame aligned to the reference (a second decoding pass; the person masked by its tracked
// joints' region).
CameraMotion camera_motion_pass(const std::string& video, const TrackedVideo& v, const cv::Mat& reference_bgr,
                                const cv::Mat& reference_mask, const FrameProgress& progress) {
  io::VideoReader reader(video);
  CameraAligner aligner(reference_bgr, reference_mask, CameraMotionOptions{}, 0);
  const int64_t T = v.body.frames;
  int64_t t = 0;
  for (io::Frame f; t < T && reader.read(f); ++t) {
    throw_if_interrupted();
    const cv::Mat mask = v.joints[t] ? person_region(*v.joints[t], f.bgr.size()) : cv::Mat();
    aligner.align(f.bgr, mask);
    if (progress) progress(t + 1, T);
  }
  CameraMotion m = aligner.finish();
  // A video that decodes fewer frames now than the track has: the rest hold the last frame's camera.
  while (static_cast<int64_t>(m.frames.size()) < T) m.frames.push_back(m.frames.empty() ? FrameAlignment{} : m.frames.back());
  return m;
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
  // Part files of writers killed long ago (an entry's own are removed under its lock when it is next
  // used): a day is far beyond any write, so no live writer's part is touched.
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t n = name.size();  // "….part", or libzip's temporary "….part.XXXXXX"
    if ((n > 5 && name.compare(n - 5, 5, ".part") == 0) || (n > 12 && name[n - 7] == '.' && name.compare(n - 12, 5, ".part") == 0)) {
      std::error_code e2;
      const auto age = fs::file_time_type::clock::now() - fs::last_write_time(it->path(), e2);
      if (!e2 && age > std::chrono::hours(24)) fs::remove(it->path(), e2);
    }
  }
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

namespace {

[[noreturn]] void throw_damaged(const TrackingRequest& r, const std::string& video, const std::string& damage) {
  throw Error(ErrorCode::kInput, "the " + r.what + " video '" + video + "': " + damage +
                                     "; --strict refuses it (without --strict the frames that decode are used)");
}

}  // namespace

TrackedVideo track_video(const std::string& video, const TrackingRequest& r, const FrameProgress& progress) {
  io::VideoReader reader(video);  // a missing or corrupt video fails here, before any model loads
  const std::string config_text = r.config_path.empty() ? "" : read_text(r.config_path);
  const std::string key = text_hash(file_hash(video) + "|" + kCacheFormat + "|" + r.landmark_model + "|" + config_text +
                                    "|plate=" + (r.clean_plate ? std::to_string(r.plate_samples) : "no"));
  fs::path npz_path, plate_path, camera_path;
  // The entry, if complete and readable (a corrupt one is tracked again, warned).
  auto from_cache = [&]() -> std::optional<TrackedVideo> {
    if (!fs::exists(npz_path) || (r.clean_plate && (!fs::exists(plate_path) || !fs::exists(camera_path))))
      return std::nullopt;
    try {
      const io::NpzArchive cached = io::NpzArchive::read(npz_path.string());
      if (r.strict && cached.has("video_damage"))  // the damage seen when it was tracked
        throw_damaged(r, video, cached.get("video_damage").to_strings().at(0));
      TrackedVideo v = from_track_npz(cached, video);
      if (r.clean_plate) {
        v.plate = cv::imread(plate_path.string(), cv::IMREAD_COLOR);
        if (v.plate.cols != v.width || v.plate.rows != v.height)
          throw Error(ErrorCode::kInput, "clean plate '" + plate_path.string() + "' is unreadable");
        v.camera_motion = camera_from_npz(io::NpzArchive::read(camera_path.string()), v.body.frames);
      }
      v.from_cache = true;
      spdlog::info("{} '{}': pose track from the cache ({})", r.what, video, npz_path.string());
      return v;
    } catch (const Error& e) {
      spdlog::warn("cache entry for '{}' is unusable ({}); tracking again", video, e.what());
      return std::nullopt;
    }
  };
  std::unique_ptr<io::FileLock> lock;  // held from a miss until the entry is written
  if (r.use_cache) {
    const fs::path dir = cache_dir("tracks");
    npz_path = dir / (key + ".npz"), plate_path = dir / (key + ".plate.png"), camera_path = dir / (key + ".camera.npz");
    // A hit needs no lock (entries appear by rename, whole), so a read-only shared cache still serves.
    if (auto hit = from_cache()) return std::move(*hit);
    bool said = false;
    lock = std::make_unique<io::FileLock>((dir / (key + ".lock")).string(), "tracking of '" + video + "'",
                                          [&](const std::string& holder, double) {
                                            throw_if_interrupted();
                                            if (!said)
                                              spdlog::info("{} '{}': waiting for its tracking by another process ({})",
                                                           r.what, video, holder);
                                            said = true;
                                          });
    if (auto hit = from_cache()) return std::move(*hit);  // tracked by the process we waited for
    for (const fs::path& p : {npz_path, plate_path, camera_path}) io::remove_stale_parts(p.string(), 0);
  }

  pose::PoseConfig config = r.config_path.empty() ? pose::PoseConfig{} : pose::read_pose_config(r.config_path);
  config.tracker.segmentation = r.clean_plate;
  config.lifting.metadata_focal_px = reader.info().metadata_focal_px();
  const auto models = pose::PoseModels::load(r.models_dir.empty() ? pose::default_models_dir() : r.models_dir,
                                             pose::parse_landmark_model(r.landmark_model));
  pose::PoseTracker tracker(config.tracker, models);
  const int64_t total = reader.info().frame_count;
  const int64_t every = std::max<int64_t>(1, total / std::max(r.plate_samples, 1));
  std::vector<pose::FramePose> frames;
  std::vector<cv::Mat> plate_frames, plate_masks;
  std::vector<int64_t> plate_indices;
  // Camera motion, first a check on every kCheckEvery-th frame (about 1 ms per frame of video at 720p);
  // only a camera that moves is aligned frame by frame, in a second pass (camera_motion_pass).
  // The first frame is the reference.
  constexpr int64_t kCheckEvery = 16;
  std::optional<CameraAligner> aligner;
  cv::Mat reference_bgr, reference_mask;
  const auto t0 = std::chrono::steady_clock::now();
  for (io::Frame f; reader.read(f);) {
    throw_if_interrupted();
    pose::FramePose p = tracker.process(f);
    if (r.clean_plate && frames.size() % kCheckEvery == 0) {
      const cv::Mat mask = p.found ? p.mask : cv::Mat();
      if (!aligner) {
        aligner.emplace(f.bgr, mask, CameraMotionOptions{}, static_cast<int64_t>(frames.size()));
        reference_bgr = f.bgr.clone(), reference_mask = mask.clone();
      }
      aligner->align(f.bgr, mask);
    }
    if (r.clean_plate && f.index % every == 0 && static_cast<int>(plate_frames.size()) < r.plate_samples) {
      plate_frames.push_back(f.bgr.clone());
      plate_masks.push_back(p.found ? p.mask.clone() : cv::Mat());
      plate_indices.push_back(static_cast<int64_t>(frames.size()));
    }
    p.mask.release();
    frames.push_back(std::move(p));
    if (progress) progress(static_cast<int64_t>(frames.size()), total);
  }
  pose::PoseTrack track;
  try {
    track = pose::assemble_track(std::move(frames), reader.frame_width(), reader.frame_height(),
                                 reader.info().fps.value(), video, config);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kNoPerson) throw Error(e.code(), "the " + r.what + " video: " + e.what());
    throw;
  }
  track.landmark_model = "blazepose-" + r.landmark_model;
  io::NpzArchive npz = pose::track_to_npz(track);
  if (const io::ReadIntegrity integrity = reader.integrity(); integrity.damaged()) {
    if (r.strict) throw_damaged(r, video, integrity.describe());
    npz.set("video_damage", io::NpyArray::string(integrity.describe()));  // for a --strict run from the cache
  }
  TrackedVideo v = from_track_npz(npz, video);
  v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.clean_plate) {
    const CameraMotion check = aligner->finish();
    v.camera_motion = check.is_static ? static_motion(check, v.body.frames)
                                      : camera_motion_pass(video, v, reference_bgr, reference_mask, progress);
    v.camera_motion.seconds += check.seconds;
    const CameraMotion& m = v.camera_motion;
    spdlog::info("{} '{}': {} ({:.1f} s)", r.what, video, m.summary(), m.seconds);
    if (!m.aligned)
      spdlog::warn("{} '{}': the frames cannot be aligned to one background (a moving camera with parallax, or a pan "
                   "beyond the first frame); the person will be composited over the target's own frames, the "
                   "target person inpainted", r.what, video);
    CleanPlate plate;
    if (m.is_static || !m.aligned) {
      plate = build_clean_plate(plate_frames, plate_masks, {});
    } else {
      std::vector<FrameAlignment> sample_alignment;
      for (int64_t i : plate_indices) sample_alignment.push_back(m.frames.at(static_cast<size_t>(i)));
      plate = build_aligned_clean_plate(plate_frames, plate_masks, sample_alignment, {});
    }
    v.plate = plate.bgr;
    v.plate_hole_fraction = plate.hole_fraction;
    if (plate.hole_fraction > 0.01)
      spdlog::warn("{} '{}': {:.1f} % of the background is never visible (the person covers it on every sampled "
                   "frame); it is inpainted", r.what, video, 100 * plate.hole_fraction);
  }
  if (r.use_cache) {
    npz.write(npz_path.string());
    if (r.clean_plate) write_png(v.plate, plate_path), camera_to_npz(v.camera_motion).write(camera_path.string());
  }
  return v;
}

}  // namespace reenact::pipeline
