#include "pipeline/transfer/tracked_video.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/cache.h"
#include "io/core/error.h"
#include "io/file_lock.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/transfer/backdrop.h"
#include "pipeline/transfer/placement.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/pose_config.h"
#include "pose/pose_models.h"
#include "pose/pose_track.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

// The transfer's view of the pose stage's track: the 17 joints in image pixels with visibility.
TrackedVideo from_track(pose::VideoTrack track) {
  TrackedVideo v;
  v.video = track.video;
  v.body = track.track.body;
  v.fps = v.body.fps;
  v.camera = track.track.camera;
  v.width = track.width, v.height = track.height;
  const int64_t T = track.frames();
  v.joints.resize(T);
  for (int64_t t = 0; t < T; ++t) {
    const pose::FramePose& f = track.track.frames[t];
    if (!v.body.is_valid(t)) continue;
    std::array<Eigen::Vector2f, 33> px;
    std::array<float, 33> vis;
    for (int j = 0; j < 33; ++j) px[j] = f.landmarks.body[j].image_px.head<2>(), vis[j] = f.landmarks.body[j].visibility;
    v.joints[t] = appearance::BodyKeypoints{pose::h36m_from_blazepose(px), pose::h36m_visibility_from_blazepose(vis)};
  }
  v.from_cache = track.from_cache;
  v.seconds = track.seconds;
  v.pose = std::move(track);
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
// The plate's never-seen share, and how it stands out, from its holes (a cached plate as a made one).
void describe_holes(TrackedVideo& v) {
  v.plate_hole_fraction = static_cast<double>(cv::countNonZero(v.plate_holes)) / v.plate_holes.total();
  v.plate_hole_contrast = region_contrast(v.plate, v.plate_holes);
  v.plate_hole_detail = region_texture_ratio(v.plate, v.plate_holes);
}

CameraMotion static_motion(const CameraMotion& check, int64_t frames) {
  CameraMotion m = check;
  m.frames.assign(static_cast<size_t>(frames), FrameAlignment{});
  return m;
}

// Every frame aligned to the reference (a second decoding pass; the person masked by its tracked
// joints' region), in blocks of `block` frames that each start at a frame the check aligned:
// a block's search starts from the check's transform there (the last one that held) and then from
// its own previous frame, so blocks are independent and go over the cores (10 s of 720p hand-held
// video on 2 cores: 9.1-10.4 s one block at a time, 6.6-6.9 s two). Frames are kept at the
// analysis width, a block per core at a time.
CameraMotion camera_motion_pass(const std::string& video, const TrackedVideo& v, const cv::Mat& reference_bgr,
                                const cv::Mat& reference_mask, const CameraMotion& check, int64_t block,
                                const FrameProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  io::VideoReader reader(video);
  CameraAligner aligner(reference_bgr, reference_mask, CameraMotionOptions{}, 0);
  const int64_t T = v.body.frames;
  const int64_t per_read = block * std::max(1, cv::getNumThreads());
  auto guess_at = [&](int64_t t) {  // the check's transform at or before frame t that held
    for (int64_t k = std::min<int64_t>(t / block, static_cast<int64_t>(check.frames.size()) - 1); k >= 0; --k)
      if (check.frames[k].ok) return check.frames[k].to_reference;
    return cv::Matx33d::eye();
  };
  std::vector<FrameAlignment> out;
  int64_t t = 0;
  bool more = true;
  while (more && t < T) {
    const int64_t base = t;
    std::vector<cv::Mat> frames, masks;
    io::Frame f;
    while (static_cast<int64_t>(frames.size()) < per_read && t < T && (more = reader.read(f))) {
      throw_if_interrupted();
      frames.push_back(aligner.analysis_frame(f.bgr));
      cv::Mat mask;
      if (v.joints[t]) cv::resize(person_region(*v.joints[t], f.bgr.size()), mask, frames.back().size(), 0, 0, cv::INTER_NEAREST);
      masks.push_back(mask);
      ++t;
    }
    const int64_t n = static_cast<int64_t>(frames.size());
    out.resize(base + n);
    cv::parallel_for_(cv::Range(0, static_cast<int>((n + block - 1) / block)), [&](const cv::Range& r) {
      for (int b = r.start; b < r.end; ++b) {
        cv::Matx33d guess = guess_at(base + b * block);
        for (int64_t i = b * block; i < std::min(n, (b + 1) * block); ++i) {
          const FrameAlignment a = aligner.measure(frames[i], masks[i], guess);
          if (a.ok) guess = a.to_reference;
          out[base + i] = a;
        }
      }
    });
    if (progress) progress(t, T);
  }
  for (const FrameAlignment& a : out) aligner.record(a, 0);
  CameraMotion m = aligner.finish();
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // A video that decodes fewer frames now than the track has: the rest hold the last frame's camera.
  while (static_cast<int64_t>(m.frames.size()) < T) m.frames.push_back(m.frames.empty() ? FrameAlignment{} : m.frames.back());
  return m;
}

}  // namespace

cv::Mat plate_person_mask(const pose::FramePose& pose, const cv::Mat& mask, cv::Size size) {
  cv::Mat out = mask.empty() ? cv::Mat(size, CV_8U, cv::Scalar(0)) : mask.clone();
  if (!pose.found) return out;
  // BlazePose's 33: ankles 27/28, heels 29/30, toes (foot index) 31/32.
  std::vector<cv::Point> feet;
  double foot = 0;
  for (int side = 0; side < 2; ++side) {
    const auto& b = pose.landmarks.body;
    const Eigen::Vector3f &heel = b[29 + side].image_px, &toe = b[31 + side].image_px;
    foot = std::max<double>(foot, (toe.head<2>() - heel.head<2>()).norm());
    for (int i : {27 + side, 29 + side, 31 + side})
      if (b[i].presence > 0.5f) feet.emplace_back(cvRound(b[i].image_px.x()), cvRound(b[i].image_px.y()));
  }
  if (feet.size() < 3 || foot < 2) return out;
  // A foot's length below them too, and at least a tenth of the body's height (a foot seen from the
  // front is a few px heel to toe): the shadow and, on a glossy floor, the reflection of the feet
  // and shins (UBC-Fashion A's white floor mirrors her shoes and legs; the plate kept them as a
  // faint pink ghost at the frame's foot).
  float top = std::numeric_limits<float>::max(), bottom = 0;
  for (const auto& l : pose.landmarks.body)
    if (l.presence > 0.5f) top = std::min(top, l.image_px.y()), bottom = std::max(bottom, l.image_px.y());
  foot = std::max(foot, bottom > top ? 0.1 * (bottom - top) : 0.0);
  for (size_t i = 0, n = feet.size(); i < n; ++i) feet.emplace_back(feet[i].x, feet[i].y + cvRound(foot));
  std::vector<cv::Point> hull;
  cv::convexHull(feet, hull);
  cv::Mat region(size, CV_8U, cv::Scalar(0));
  cv::fillConvexPoly(region, hull, cv::Scalar(255));
  const int grow = std::max(2, static_cast<int>(std::lround(0.5 * foot)));
  cv::dilate(region, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow + 1, 2 * grow + 1)));
  return out | region;
}

StartChoice choose_start_frame(const TrackedVideo& v) {
  StartChoice best;
  const double floor_y = floor_height(v.body);
  std::vector<StartChoice> scored;
  for (size_t t = 0; t < v.joints.size(); ++t) {
    if (!v.joints[t] || !v.body.is_valid(static_cast<int64_t>(t))) continue;
    const auto& k = *v.joints[t];
    const bool inside = std::all_of(k.px.begin(), k.px.end(), [&](const Eigen::Vector2f& p) {
      return p.x() >= 0 && p.y() >= 0 && p.x() < v.width && p.y() < v.height;
    });
    if (!inside) continue;
    StartChoice c;
    c.frame = static_cast<int64_t>(t);
    for (float x : k.visibility) c.mean_visibility += x / 17;
    const bool confident = *std::min_element(k.visibility.begin(), k.visibility.end()) > 0.5f;
    const Eigen::Vector3f trunk = v.body.at(c.frame, h36m::kThorax) - v.body.at(c.frame, h36m::kPelvis);
    c.trunk_tilt_deg = trunk.norm() > 0 ? std::acos(std::clamp(double(trunk.normalized().y()), -1.0, 1.0)) * 180 / M_PI : 90;
    c.foot_height_m = std::max(v.body.at(c.frame, h36m::kLAnkle).y(), v.body.at(c.frame, h36m::kRAnkle).y()) - floor_y;
    c.score = c.mean_visibility + (confident ? 0.2 : 0) - c.trunk_tilt_deg / 60 - 2 * std::max(c.foot_height_m - 0.08, 0.0);
    scored.push_back(c);
  }
  if (scored.empty()) return best;
  double top = -1e9;
  for (const StartChoice& c : scored) top = std::max(top, c.score);
  for (const StartChoice& c : scored)
    if (c.score >= top - 0.05) {
      best = c;
      break;
    }
  best.candidates = static_cast<int64_t>(scored.size());
  char why[256];
  std::snprintf(why, sizeof why, "the earliest frame within 0.05 of the best score of %lld frames with the whole body "
                "in the picture: mean visibility %.2f, trunk tilt %.0f deg, higher foot %.2f m above the floor",
                static_cast<long long>(best.candidates), best.mean_visibility, best.trunk_tilt_deg, best.foot_height_m);
  best.why = why;
  return best;
}

pose::TrackOptions TrackingRequest::pose_options() const {
  pose::TrackOptions o;
  o.config = config_path.empty() ? pose::PoseConfig{} : pose::read_pose_config(config_path);
  o.landmark_model = landmark_model;
  o.models_dir = models_dir;
  o.masks = clean_plate;  // the plate leaves the person out by their masks (and the fit crops with them)
  o.use_cache = use_cache;
  o.strict = strict;
  o.what = what;
  return o;
}

TrackedVideo track_video(const std::string& video, const TrackingRequest& r, const FrameProgress& progress) {
  const pose::TrackOptions options = r.pose_options();
  pose::TrackCallbacks cb;
  cb.progress = [&progress](int64_t done, int64_t total) {
    throw_if_interrupted();
    if (progress) progress(done, total);
  };
  cb.waiting = [](const std::string&, double) { throw_if_interrupted(); };
  if (!r.clean_plate) return from_track(pose::track_video(video, options, cb));

  fs::path plate_path, holes_path, camera_path;
  std::unique_ptr<io::FileLock> lock;  // one process makes a plate; the others wait, then read it
  if (r.use_cache) {
    // Named after the track they derive from: "<track key>.plate-<samples>-<version>.png" (v2: the
    // push-pull fill of the never-seen region; v4: its frequency-selective fill where edges run up
    // to it, its holes, the feet left out; v5: and what lies a foot below them; v6: a plain
    // backdrop's shadow lifted; v7: the patch fill where edges run up to it, and a tenth of the body's height below the feet).
    const std::string key = pose::track_key(video, options) + ".plate-" + std::to_string(r.plate_samples) + "-v7";
    const fs::path dir = io::cache_dir("tracks");
    plate_path = dir / (key + ".png"), holes_path = dir / (key + ".holes.png"), camera_path = dir / (key + ".camera.npz");
    auto cached = [&]() -> std::optional<TrackedVideo> {
      if (!fs::exists(plate_path) || !fs::exists(holes_path) || !fs::exists(camera_path)) return std::nullopt;
      TrackedVideo v = from_track(pose::track_video(video, options, cb));
      try {
        v.plate = cv::imread(plate_path.string(), cv::IMREAD_COLOR);
        v.plate_holes = cv::imread(holes_path.string(), cv::IMREAD_GRAYSCALE);
        if (v.plate.cols != v.width || v.plate.rows != v.height || v.plate_holes.size() != v.plate.size())
          throw Error(ErrorCode::kInput, "clean plate '" + plate_path.string() + "' is unreadable");
        describe_holes(v);
        v.camera_motion = camera_from_npz(io::NpzArchive::read(camera_path.string()), v.body.frames);
        return v;
      } catch (const Error& e) {
        spdlog::warn("cached clean plate of '{}' is unusable ({}); making it again", video, e.what());
        return std::nullopt;
      }
    };
    if (auto v = cached()) return std::move(*v);
    lock = std::make_unique<io::FileLock>((dir / (key + ".lock")).string(), "clean plate of '" + video + "'",
                                          [](const std::string&, double) { throw_if_interrupted(); });
    if (auto v = cached()) return std::move(*v);  // made by the process we waited for
    for (const fs::path& p : {plate_path, holes_path, camera_path}) io::remove_stale_parts(p.string(), 0);
  }

  // In the tracking pass (or, for a cached track, a decoding pass): frames for the plate's median
  // and the camera motion, first a check on every kCheckEvery-th frame (about 1 ms per frame of
  // video at 720p); only a camera that moves is aligned frame by frame, in a second pass
  // (camera_motion_pass). The first frame is the reference.
  constexpr int64_t kCheckEvery = 16;
  const int64_t total = io::probe_video(video).frame_count;
  const int64_t every = std::max<int64_t>(1, total / std::max(r.plate_samples, 1));
  std::vector<cv::Mat> plate_frames, plate_masks;
  std::vector<int64_t> plate_indices;
  std::optional<CameraAligner> aligner;
  cv::Mat reference_bgr, reference_mask;
  int64_t n = 0;
  cb.visit = [&](const io::Frame& f, const pose::FramePose& pose, const cv::Mat& mask) {
    if (n % kCheckEvery == 0) {
      if (!aligner) {
        aligner.emplace(f.bgr, mask, CameraMotionOptions{}, n);
        reference_bgr = f.bgr.clone(), reference_mask = mask.clone();
      }
      aligner->align(f.bgr, mask);
    }
    if (f.index % every == 0 && static_cast<int>(plate_frames.size()) < r.plate_samples) {
      plate_frames.push_back(f.bgr.clone());
      plate_masks.push_back(plate_person_mask(pose, mask, f.bgr.size()));
      plate_indices.push_back(n);
    }
    ++n;
  };
  TrackedVideo v = from_track(pose::track_video(video, options, cb));
  const CameraMotion check = aligner->finish();
  v.camera_motion = check.is_static ? static_motion(check, v.body.frames)
                                    : camera_motion_pass(video, v, reference_bgr, reference_mask, check, kCheckEvery, progress);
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
  v.plate_holes = plate.holes;
  describe_holes(v);
  if (plate.hole_fraction > 0.01)
    spdlog::warn("{} '{}': {:.1f} % of the background is never visible (the person covers it on every sampled "
                 "frame); it is filled from around it (it stands out by {:.1f} grey levels)", r.what, video,
                 100 * plate.hole_fraction, plate.hole_contrast);
  if (r.use_cache) {
    write_png(v.plate, plate_path), write_png(v.plate_holes, holes_path);
    camera_to_npz(v.camera_motion).write(camera_path.string());
  }
  return v;
}

}  // namespace reenact::pipeline
