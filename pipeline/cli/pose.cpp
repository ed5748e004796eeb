// `reenact pose VIDEO -o poses.npz [--model lite|full|heavy] [--overlay overlay.mp4] [--json]`:
// the main person's BlazePose landmarks on every frame, lifted to a 17-joint 3D sequence.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <opencv2/imgcodecs.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "io/video/video_writer.h"
#include "pipeline/cli/camera_json.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/render/pose_overlay.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/progress.h"
#include "pose/pose_config.h"
#include "pose/pose_track.h"
#include "pose/video_track.h"

namespace reenact::pipeline {
namespace {

struct PoseCliOptions {
  std::string video, out, overlay, model = "full", models_dir, person = "largest", config;
  bool strict = false;  // a damaged video (truncated, corrupt packets) is an input error
  bool json = false, no_smoothing = false, no_segmentation = false, no_refine = false, no_cache = false;
  double focal_px = 0, fov_deg = 0;  // 0 = from the config (default 60 deg)
  int tiles_px = 0;
  int64_t max_frames = 0;
};

// The config file's settings (or the built-in defaults), then the command line's flags on top.
pose::PoseConfig pose_config(const PoseCliOptions& o) {
  pose::PoseConfig c = o.config.empty() ? pose::PoseConfig{} : pose::read_pose_config(o.config);
  pose::TrackerOptions& t = c.tracker;
  if (o.no_smoothing) t.smoothing = false;
  if (o.no_refine) t.refine_with_heatmap = false;
  if (o.tiles_px > 0) t.tile_px = o.tiles_px;
  if (o.focal_px > 0) c.lifting.focal_px = o.focal_px;
  if (o.fov_deg > 0) c.lifting.horizontal_fov_deg = o.fov_deg, c.lifting.estimate_focal = false;
  if (o.person == "largest") {
    t.person = pose::TrackerOptions::Person::kLargest;
  } else if (o.person.rfind("index:", 0) == 0) {
    t.person = pose::TrackerOptions::Person::kIndex;
    const std::string n = o.person.substr(6);
    auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), t.person_index);
    if (ec != std::errc() || end != n.data() + n.size() || n.empty())
      throw Error(ErrorCode::kUsage, "--person '" + o.person + "': use index:N with N = 0, 1, ...");
  } else if (o.person.rfind("near:", 0) == 0) {
    t.person = pose::TrackerOptions::Person::kNearest;
    float x = 0, y = 0;
    char rest = 0;
    if (std::sscanf(o.person.c_str() + 5, "%f,%f%c", &x, &y, &rest) != 2)
      throw Error(ErrorCode::kUsage, "--person '" + o.person + "': use near:X,Y in pixels");
    t.near_px = {x, y};
  } else {
    throw Error(ErrorCode::kUsage, "--person '" + o.person + "': use largest, index:N or near:X,Y");
  }
  t.validate();
  c.lifting.validate();
  return c;
}

// Coefficient of variation of each bone's length over valid frames, averaged: how stable the 3D
// skeleton is (a rigid body would give 0).
double mean_bone_cv(const PoseSequence& body) {
  double sum = 0;
  const auto bones = body.skeleton.bones();
  for (const auto& [p, c] : bones) {
    double s = 0, sq = 0;
    int n = 0;
    for (int64_t t = 0; t < body.frames; ++t) {
      if (!body.is_valid(t)) continue;
      const double l = (body.at(t, c) - body.at(t, p)).norm();
      s += l, sq += l * l, ++n;
    }
    const double mean = s / std::max(n, 1);
    sum += std::sqrt(std::max(sq / std::max(n, 1) - mean * mean, 0.0)) / std::max(mean, 1e-9);
  }
  return sum / bones.size();
}

// An output that cannot be written is found before minutes of work, not after.
void check_output_folder(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': folder '" + parent.string() + "' does not exist");
}

int64_t n_frames(const pose::PoseTrack& track) { return static_cast<int64_t>(track.frames.size()); }

// The left/right decision and its metric (pose/sides.h): side jumps are frame pairs whose limbs are
// more continuous with one frame mirrored — in the landmark model's labels and in the output.
nlohmann::json sides_json(const pose::SideReport& r) {
  auto c = [](const pose::SideContinuity& s) {
    return nlohmann::json{{"frame_pairs", s.pairs}, {"side_jumps", s.jumps}, {"depth_flips", s.depth_flips},
                          {"limb_motion", s.mean_motion},
                          {"limb_motion_mirrored", s.mean_mirrored}};
  };
  nlohmann::json groups;
  for (int g = 0; g < pose::kSideGroupCount; ++g) groups[pose::to_string(pose::SideGroup(g))] = r.swapped[g];
  return {{"swapped_frames", r.swapped_frames}, {"swapped_by_group", groups},
          {"depth_mirrored_frames", r.depth_mirrored_frames}, {"model", c(r.model)},
          {"output", c(r.output)}};
}

}  // namespace

// Where the focal length came from, and the floor's estimate where it was tried (pose/lifting.h).
nlohmann::json focal_json(const pose::LiftedCamera& cam) {
  const double fov = 2 * std::atan(0.5 * cam.width / cam.focal_px) * 180 / M_PI;
  nlohmann::json j = {{"px", cam.focal_px}, {"horizontal_fov_deg", fov}, {"source", cam.focal_source}};
  const pose::FocalEstimate& e = cam.focal_estimate;
  if (!e.note.empty())
    j["floor_estimate"] = {{"determined", e.determined}, {"px", e.focal_px}, {"low_px", e.low_px},
                           {"high_px", e.high_px}, {"path_tilt_range_deg", e.path_tilt_range_deg}, {"note", e.note}};
  return j;
}

nlohmann::json up_json(const pose::LiftedCamera& cam) {
  const pose::SceneVerticals& v = cam.verticals;
  nlohmann::json verticals = {{"found", v.found}, {"segments", v.segments}, {"inliers", v.inliers},
                              {"spread", v.spread}, {"residual_deg", v.residual_deg},
                              {"uncertainty_deg", v.uncertainty_deg}, {"note", v.note}};
  if (cam.up_to_verticals_deg >= 0) verticals["angle_to_up_deg"] = cam.up_to_verticals_deg;
  return {{"source", cam.up_source}, {"floor_vectors", cam.floor_vectors}, {"residual_deg", cam.up_residual_deg},
          {"lean_deg", cam.lean_deg}, {"verticals", verticals}};
}

namespace {

int run_pose(const PoseCliOptions& o, const GlobalOptions& global) {
  check_output_folder(o.out);
  check_not_an_input(o.out, {o.video, o.config});
  check_not_an_input(o.overlay, {o.video});
  const io::VideoInfo info = io::probe_video(o.video);  // inputs are checked before the models load
  pose::TrackOptions options;
  options.config = pose_config(o);
  options.landmark_model = o.model;
  options.models_dir = o.models_dir;
  options.masks = !o.overlay.empty() && !o.no_segmentation;  // the overlay draws the mask
  options.max_frames = o.max_frames;
  options.use_cache = !o.no_cache;
  options.strict = o.strict;
  fit_threads_to_load();
  install_interrupt_handler();  // polled at every frame: the overlay's .part is removed, nothing is written
  const int64_t total = o.max_frames > 0 ? std::min(o.max_frames, info.frame_count) : info.frame_count;
  const auto t0 = std::chrono::steady_clock::now();
  pose::VideoTrack v;
  {
    ProgressBar bar("pose", total, progress_wanted(global.quiet));
    pose::TrackCallbacks cb;
    cb.progress = [&bar](int64_t done, int64_t) {
      throw_if_interrupted();
      bar.update(done);
    };
    cb.waiting = [](const std::string&, double) { throw_if_interrupted(); };
    v = pose::track_video(o.video, options, cb);
    bar.finish();
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const io::ReadIntegrity& integrity = v.integrity;
  pose::PoseTrack& track = v.track;
  if (!o.overlay.empty()) {
    io::WriterOptions w;
    w.fps = info.fps;
    w.preset = "veryfast";
    io::VideoWriter overlay(o.overlay, v.width, v.height, w);
    io::VideoReader again(o.video);
    ProgressBar overlay_bar("overlay", n_frames(track), progress_wanted(global.quiet));
    io::Frame f;
    for (size_t t = 0; t < track.frames.size() && again.read(f); ++t) {
      throw_if_interrupted();
      pose::FramePose& p = track.frames[t];
      p.mask = v.full_mask(static_cast<int64_t>(t));
      overlay.write(draw_pose_overlay(f.bgr, p));
      p.mask.release();
      overlay_bar.update(static_cast<int64_t>(t + 1));
    }
    overlay_bar.finish();
    overlay.close();
  }
  save_pose_track(track, o.out);
  const int64_t n = static_cast<int64_t>(track.frames.size());
  const nlohmann::json summary = {{"video", o.video}, {"output", o.out}, {"frames", n}, {"frames_with_pose", track.found()},
                                  {"pose_fraction", static_cast<double>(track.found()) / std::max<int64_t>(n, 1)},
                                  {"fps_processed", n / seconds}, {"seconds", seconds}, {"from_cache", v.from_cache},
                                  {"bone_length_cv", mean_bone_cv(track.body)}, {"focal_px", track.camera.focal_px},
                                  {"focal", focal_json(track.camera)},
                                  {"model", track.landmark_model},
                                  {"sides", sides_json(track.sides)},
                                  {"up", up_json(track.camera)},
                                  {"video_integrity", {{"frames_expected", integrity.frames_expected},
                                                       {"frames_decoded", integrity.frames_decoded},
                                                       {"truncated", integrity.truncated()},
                                                       {"corrupt_packets", integrity.corrupt_packets},
                                                       {"first_corrupt_s", integrity.first_corrupt_s},
                                                       {"read_error", integrity.read_error},
                                                       {"summary", integrity.describe()}}}};
  if (o.json) std::cout << summary.dump(2) << "\n";
  spdlog::info("'{}': pose on {} of {} frames, {:.1f} fps; wrote '{}'", o.video, track.found(), n, n / seconds, o.out);
  if (track.sides.swapped_frames > 0 || track.sides.output.jumps > 0)
    spdlog::info("left/right: the model's labels swapped back on {} frames; side jumps {} in the model's labels, {} "
                 "in the output", track.sides.swapped_frames, track.sides.model.jumps, track.sides.output.jumps);
  return 0;
}

}  // namespace

void add_pose(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<PoseCliOptions>();
  CLI::App* cmd = app.add_subcommand("pose", "3D pose of the main person on every frame of a video (BlazePose), "
                                             "lifted to a camera-fixed 17-joint sequence");
  cmd->add_option("video", o->video, "Input video")->required();
  cmd->add_option("-o,--out", o->out, "Output .npz (PoseSequence + landmarks, ROI, scores, camera)")->required();
  cmd->add_option("--model", o->model, "Landmark model: lite (fast), full, heavy (accurate)")->capture_default_str();
  cmd->add_option("--overlay", o->overlay, "Also write a video with skeleton, ROI and mask drawn on the frames");
  cmd->add_flag("--strict", o->strict, "A damaged video (fewer frames than its header says, corrupt packets) is an "
                                       "error (exit 3) instead of a warning");
  cmd->add_flag("--json", o->json, "Print a JSON summary (frames with a pose, speed, bone-length stability)");
  cmd->add_option("--person", o->person, "Who to track when several people are seen: largest, index:N, near:X,Y")
      ->capture_default_str();
  cmd->add_option("--focal", o->focal_px, "Camera focal length in pixels for the 3D lifting (default: from the "
                                         "video's metadata, else estimated from the floor, else --fov)");
  cmd->add_option("--fov", o->fov_deg, "Horizontal field of view, degrees, used as given (default: 60 where the "
                                       "focal length cannot be estimated)");
  cmd->add_option("--config", o->config, "Pose settings (YAML; configs/pose/default.yaml documents every key)");
  cmd->add_option("--tiles", o->tiles_px, "Also detect on square tiles of this many pixels when nobody is found "
                                          "on the whole frame (small people; slow)");
  cmd->add_flag("--no-smoothing", o->no_smoothing, "Switch off the One-Euro smoothing");
  cmd->add_flag("--no-segmentation", o->no_segmentation, "Do not compute the person mask (the overlay draws none)");
  cmd->add_flag("--no-cache", o->no_cache, "Neither read nor write the track cache ($XDG_CACHE_HOME/reenact/tracks)");
  cmd->add_flag("--no-refine", o->no_refine, "Do not refine landmarks with the heatmap");
  cmd->add_option("--max-frames", o->max_frames, "Stop after this many frames (0 = all)");
  cmd->add_option("--models", o->models_dir, "Folder of the pose models (default: models/human-models/models)");
  cmd->footer("Example:\n  reenact pose ../shared/data/videos/sports2d_demo4_walk_sideview.mp4 -o walk.npz --overlay walk_overlay.mp4");
  cmd->callback([o, &global, &run] { run = [o, &global] { return run_pose(*o, global); }; });
}

}  // namespace reenact::pipeline
