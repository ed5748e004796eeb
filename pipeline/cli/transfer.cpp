// `reenact transfer SOURCE TARGET -o OUT.mp4` and `reenact sample TARGET -o OUT.mp4 -n K`: the
// user's main job end to end. Stages, each with its progress bar and timing:
//   1. pose tracks of both videos (cached by content + settings; the target's with its clean plate)
//   2. behavior: the source's behavior from the target's posture at --at (transfer), or new
//      behaviors from the flow or prior (sample)
//   3. the 3D result projected with the target's camera, at the target's (or --fps) frame rate
//   4. the target's appearance model: --appearance-model, or the shipped model fine-tuned on the
//      target for --fit-appearance minutes (cached)
//   5. rendered and composited over the clean plate; 6. encoded (H.264, audio copied)
// --debug DIR writes every frame's panels and a viewer (pipeline/transfer/debug_viewer.h).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <future>
#include <iostream>
#include <memory>
#include <optional>

#include <opencv2/imgproc.hpp>

#include <ATen/Parallel.h>

#include "appearance/appearance_model.h"
#include "behavior/reenactment.h"
#include "io/core/error.h"
#include "io/mocap/motion_file.h"
#include "io/video/video_info.h"
#include "io/video/video_writer.h"
#include "pipeline/cli/camera_json.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/progress.h"
#include "pipeline/render/skeleton_render.h"
#include "pipeline/transfer/appearance_fit.h"
#include "pipeline/transfer/debug_viewer.h"
#include "pipeline/transfer/placement.h"
#include "pipeline/transfer/reenactment_video.h"
#include "pipeline/transfer/tracked_video.h"
#include "training/allocation_limit.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct ReenactCliOptions {
  std::string source, target, out, at, debug, audio = "auto", from = "flow";
  io::MotionReadOptions motion;  // a motion-file source: the readers' options
  std::string take, source_range;
  std::string behavior_model = behavior::default_model_path();
  std::string appearance_model, base_appearance_model, pose_model = "full", pose_config, models_dir;
  std::string precision = "auto";  // the renderer's decoder arithmetic
  std::string root = "scene";      // where the body goes (pipeline/transfer/placement.h)
  std::string fit = "auto";         // --fit-appearance: auto (until the held-out L1 stops improving) or minutes
  std::string fit_config;          // how the fit trains ("" = configs/appearance/fit.yaml)
  double fps = 0;
  std::string detail = "auto";     // the reference frame's detail at the person's size (appearance/native_render.h)
  int crf = 16, count = 1, windows = 1, batch = 8;
  uint64_t seed = 0;
  bool no_cache = false, side_by_side = false, json = false, check_pose = false, strict = false;
};

// Seconds per stage, in order.
class Timings {
 public:
  void add(const std::string& stage, Clock::time_point since) {
    const double s = std::chrono::duration<double>(Clock::now() - since).count();
    stages_.emplace_back(stage, s);
  }
  // Another thread's stages, before this one's (the source's tracking, done beside the target's).
  void prepend(const Timings& other) { stages_.insert(stages_.begin(), other.stages_.begin(), other.stages_.end()); }
  // A part of a stage, reported beside it (not added to the total).
  void detail(const std::string& stage, double seconds) { details_.emplace_back(stage, seconds); }
  json to_json() const {
    json j = json::object();
    for (const auto& [k, v] : stages_) j[k] = std::round(v * 100) / 100;
    for (const auto& [k, v] : details_) j["detail"][k] = std::round(v * 100) / 100;
    return j;
  }
  double total() const {
    double t = 0;
    for (const auto& s : stages_) t += s.second;
    return t;
  }

 private:
  std::vector<std::pair<std::string, double>> stages_, details_;
};

// Bad output paths fail before minutes of work.
void check_output(const std::string& out) {
  const fs::path p = fs::absolute(out);
  const std::string ext = p.extension().string();
  if (ext != ".mp4" && ext != ".mov" && ext != ".mkv")
    throw Error(ErrorCode::kUsage, "-o '" + out + "': give a video file name ending in .mp4, .mov or .mkv");
  if (!fs::is_directory(p.parent_path()))
    throw Error(ErrorCode::kOutput, "cannot write '" + out + "': folder '" + p.parent_path().string() + "' does not exist");
  if (::access(p.parent_path().c_str(), W_OK) != 0)
    throw Error(ErrorCode::kOutput, "cannot write '" + out + "': folder '" + p.parent_path().string() + "' is not writable");
}

// `report`: frames done, to a bar drawn elsewhere (videos tracked side by side); none: a bar of its own.
TrackedVideo track(const ReenactCliOptions& o, const GlobalOptions& g, const std::string& video, const std::string& what,
                   bool plate, Timings& timings, const FrameProgress& report = {}) {
  TrackingRequest r;
  r.config_path = o.pose_config;
  r.landmark_model = o.pose_model;
  r.models_dir = o.models_dir;
  r.clean_plate = plate;
  r.use_cache = !o.no_cache;
  r.strict = o.strict;
  r.what = what;
  const auto t0 = Clock::now();
  ProgressBar bar(what + " pose", io::probe_video(video).frame_count, progress_wanted(g.quiet) && !report);
  TrackedVideo v = track_video(video, r, [&](int64_t done, int64_t total) {
    if (report) report(done, total);
    else bar.update(done);
  });
  bar.finish();
  timings.add(what + "_pose", t0);
  if (!v.from_cache)
    spdlog::info("{} '{}': a pose on {} of {} frames", what, video,
                 std::count_if(v.joints.begin(), v.joints.end(), [](const auto& j) { return j.has_value(); }),
                 v.joints.size());
  return v;
}

// --at: "120" is a frame, "4.5" or "4.5s" seconds; default: choose_start_frame(). `why` for --json.
int64_t start_frame(const std::string& at, const TrackedVideo& target, json& why) {
  if (target.joints.empty() || std::none_of(target.joints.begin(), target.joints.end(), [](const auto& j) { return j.has_value(); }))
    throw Error(ErrorCode::kNoPerson, "the target video '" + target.video + "' has no frame with a pose");
  int64_t frame = -1;
  if (at.empty()) {
    const StartChoice c = choose_start_frame(target);
    if (c.frame < 0)
      throw Error(ErrorCode::kNoPerson, "no frame of the target '" + target.video + "' shows the whole person "
                                        "inside the picture; choose the start posture with --at FRAME");
    why = {{"chosen_by", "default"}, {"why", c.why}, {"score", c.score}, {"mean_visibility", c.mean_visibility},
           {"trunk_tilt_deg", c.trunk_tilt_deg}, {"foot_height_m", c.foot_height_m}, {"candidates", c.candidates}};
    spdlog::info("start posture: frame {}, {}", c.frame, c.why);
    return c.frame;
  }
  why = {{"chosen_by", "--at"}, {"why", "given: --at " + at}};
  const bool seconds = at.find_first_of(".s") != std::string::npos;
  try {
    size_t used = 0;
    const double v = std::stod(at, &used);
    if (used != at.size() - (at.back() == 's' ? 1 : 0) || v < 0) throw std::invalid_argument(at);
    frame = seconds ? static_cast<int64_t>(std::lround(v * target.fps)) : static_cast<int64_t>(v);
  } catch (const std::exception&) {
    throw Error(ErrorCode::kUsage, "--at '" + at + "': give a frame number (120) or seconds (4.5s)");
  }
  if (frame >= static_cast<int64_t>(target.joints.size()))
    throw Error(ErrorCode::kInput, "--at " + at + ": the target '" + target.video + "' has " +
                                       std::to_string(target.joints.size()) + " frames");
  if (!target.joints[frame])
    throw Error(ErrorCode::kNoPerson, "--at " + at + ": no person found on frame " + std::to_string(frame) +
                                          " of the target '" + target.video + "'");
  return frame;
}

// Target frames the detail at the person's size comes from (native_references): enough that a pose
// finds one near it, few enough to keep (each is the person's box at native size: ~3 MB at 1000 px).
constexpr int kDetailReferences = 24;

// Mean |render - frame| ([0, 1], over the rendered person) of the start posture's render against
// the target's own crop there: 0.03-0.05 for a model of the target, fitted or not (measured in
// docs/results/native.md), far more for one of another person.
constexpr double kForeignModelL1 = 0.12;
// --detail auto: the strength (1 .. kDetailMostStrength) that brings the rendered person's sharpness
// against the target's own video to the goal, measured on kDetailSamples frames spread over the
// output before the render (docs/results/native.md: UBC B's soft video 0.19 -> 0.28 in a transfer;
// the aerobics woman, sharper already, keeps 1). Past 1.25 the held-out frames lost fidelity (the
// dumbbell man at 1.48: PSNR -0.27 dB, masked L1 +0.0011; at 1.25: -0.11 dB, +0.0004).
constexpr double kDetailSharpnessGoal = 0.3, kDetailMostStrength = 1.25;
constexpr int kDetailSamples = 8;
double start_render_l1(appearance::Renderer& renderer, const AppearanceReference& ref) {
  const appearance::RenderedCrop r = renderer.render({ref.joints}, 1).front();
  cv::Mat diff;
  cv::absdiff(r.bgr, ref.crop, diff);
  const cv::Mat person = r.alpha > 127;
  if (cv::countNonZero(person) == 0) return 1;
  const cv::Scalar m = cv::mean(diff, person);
  return (m[0] + m[1] + m[2]) / (3 * 255.0);
}

// The renderer of the target person: `given` (--appearance-model, loaded before the minutes of
// work), else the shipped model fitted to the target along its track. `auto` fits end early enough
// for the command, begun at `started`, to end within the fit config's transfer_minutes once the
// `frames` to render are rendered.
std::shared_ptr<appearance::Renderer> appearance_for(const ReenactCliOptions& o, const GlobalOptions& g,
                                                     std::shared_ptr<appearance::AppearanceModel> given,
                                                     const TrackedVideo& target, int64_t at, Clock::time_point started,
                                                     int64_t frames, Timings& timings, json& info,
                                                     std::future<std::vector<appearance::NativeReference>>& pending_references,
                                                     std::shared_ptr<const std::vector<appearance::NativeReference>>& references,
                                                     double& detail) {
  const auto t0 = Clock::now();
  std::shared_ptr<appearance::AppearanceModel> model = std::move(given);
  if (model) {
    info = {{"model", o.appearance_model}, {"fitted", false}};
  } else {
    AppearanceFitRequest r;
    r.track = &target.pose;
    r.base_model = o.base_appearance_model.empty() ? appearance::default_appearance_model_path() : o.base_appearance_model;
    r.models_dir = o.models_dir;
    const FitBudget budget = parse_fit_budget(o.fit);
    r.minutes = budget.minutes;
    r.until_plateau = budget.until_plateau;
    r.config = o.fit_config;
    r.use_cache = !o.no_cache;
    const FitOptions fit = load_fit_options(o.fit_config.empty() ? default_fit_config_path() : o.fit_config);
    if (r.until_plateau && fit.transfer_minutes > 0)
      r.end_by = started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                               fit.transfer_minutes * 60 - static_cast<double>(frames) * fit.render_seconds_per_frame));
    std::unique_ptr<ProgressBar> bar;
    FitCallbacks cb;
    cb.dataset = [&](int64_t done, int64_t total) {
      if (!bar) bar = std::make_unique<ProgressBar>("appearance data", total, progress_wanted(g.quiet));
      bar->update(done);
    };
    int64_t last = 0;
    cb.train = [&](int64_t step, int64_t total) {
      if (step < last || !bar || last == 0) {
        if (bar) bar->finish();
        bar = std::make_unique<ProgressBar>("fit appearance", total, progress_wanted(g.quiet));
      }
      last = step;
      bar->set_total(total);  // auto: the steps the ceiling allows at the pace so far
      bar->update(step);
    };
    cb.held_out = [&](int64_t, double l1) {
      if (bar) bar->set_note(fmt::format("held-out L1 {:.4f}", l1));
    };
    double said_at = 0;
    cb.waiting = [&](const std::string& holder, double seconds) {  // another process fits this person
      if (seconds - said_at < 30) return;
      said_at = seconds;
      spdlog::info("still waiting for the appearance fit of '{}' ({:.0f} s): {}", target.video, seconds, holder);
    };
    FittedAppearance f = fit_appearance(r, cb);
    if (bar) bar->finish();
    info = {{"model", f.path.empty() ? r.base_model + " (fine-tuned, not cached)" : f.path}, {"fitted", true},
            {"base_model", r.base_model}, {"from_cache", f.from_cache}, {"fit", f.how}, {"steps", f.steps},
            {"fit_appearance", o.fit}, {"fit_minutes", r.minutes}, {"fit_s", std::round(f.seconds * 10) / 10},
            {"stopped_early", f.stopped_early}};
    if (f.how == "fitted")  // what bounded it: the config's ceiling, the whole transfer's goal, or the floor
      info["budget_s"] = std::round(f.budget_minutes * 600) / 10, info["budget_by"] = f.budget_by;
    if (f.anneal_from >= 0) info["anneal_from_step"] = f.anneal_from;
    if (f.how == "waited") info["waited_s"] = f.waited_seconds, info["fitted_by"] = f.waited_for;
    if (f.held_out_l1 >= 0) info["held_out_l1"] = f.held_out_l1;
    model = std::make_shared<appearance::AppearanceModel>(std::move(f.model));
  }
  model->eval();
  const auto t_model = Clock::now();
  auto renderer = std::make_shared<appearance::Renderer>(model, appearance::parse_render_precision(o.precision));
  const auto t_renderer = Clock::now();
  info["precision"] = appearance::render_precision_name(renderer->precision());
  const AppearanceReference ref = reference_crop(target, at, renderer->resolution());
  const auto t_crop = Clock::now();
  renderer->set_appearance({ref.crop}, {ref.joints});
  // At the start posture the render must give back the target's own frame. A model of someone else
  // (`--appearance-model` fitted to another person) draws its own person instead, and the detail
  // of the target's frames pasted onto that would give it the target's face over a stranger's
  // clothes: then the detail is off.
  const double start_l1 = start_render_l1(*renderer, ref);
  const auto t_start = Clock::now();
  info["start_render_l1"] = std::round(start_l1 * 1e4) / 1e4;
  detail = o.detail == "auto" ? 1 : std::stod(o.detail);
  if (detail > 0 && start_l1 > kForeignModelL1) {
    detail = 0;
    info["detail_off"] = fmt::format("the model's render of the start posture differs from the target's frame by "
                                     "{:.3f} (above {}): a model of another person", start_l1, kForeignModelL1);
    if (!o.appearance_model.empty())
      spdlog::warn("'{}' does not draw the target person (its render of the start posture is {:.3f} off the target's "
                   "frame): the target's detail is left out; leave out --appearance-model to fit one to the target",
                   o.appearance_model, start_l1);
    else
      spdlog::warn("the fitted appearance model renders the start posture {:.3f} off the target's frame: the "
                   "target's detail is left out (a longer --fit-appearance may fit the person better)", start_l1);
  }
  references = std::make_shared<const std::vector<appearance::NativeReference>>(pending_references.get());
  const auto s = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  spdlog::debug("appearance stage: model {:.2f} s, renderer {:.2f} s, start crop {:.2f} s, appearance and start "
                "render {:.2f} s, waiting for the detail's frames {:.2f} s", s(t0, t_model), s(t_model, t_renderer),
                s(t_renderer, t_crop), s(t_crop, t_start), s(t_start, Clock::now()));
  info["detail_references"] = references->size();
  info["detail"] = detail;
  timings.add("appearance", t0);
  return renderer;
}

io::Rational output_rate(const ReenactCliOptions& o, const std::string& target) {
  if (o.fps > 0) return {static_cast<int64_t>(std::lround(o.fps * 1000)), 1000};
  return io::probe_video(target).fps;
}

// A motion file the readers take (by extension and content), or else a video.
bool is_motion_file(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext != ".bvh" && ext != ".amc" && ext != ".txt" && ext != ".npz") return false;
  io::detect_motion_format(path);  // Error(kInput) naming the file when its content is not motion
  return true;
}

// The behavior's source: a tracked video or a motion file, as the H36M-17 body, with what the
// side-by-side and debug panels show of it at a given time.
struct Source {
  PoseSequence body;
  std::optional<TrackedVideo> video;
  std::string format = "video";
  int width = 0, height = 0;
  json info;
  std::unique_ptr<FrameCursor> cursor;  // video: its frames, read forward
  Camera camera;                        // motion: the skeleton render's fixed camera
  RenderOptions render;
  int64_t first_frame = 0;              // of --source-range, in the source's frames

  // The picture at `time_s` after the start, and the tracked joints on it (video only).
  cv::Mat frame(double time_s, std::optional<appearance::BodyKeypoints>& joints) {
    const int64_t local = std::lround(time_s * body.fps);
    const int64_t index = std::min(first_frame + local, std::max<int64_t>(first_frame + body.frames - 1, 0));
    if (!video) return render_frame(body, std::min(local, body.frames - 1), camera, render);
    if (!cursor) cursor = std::make_unique<FrameCursor>(video->video, first_frame);
    if (index < static_cast<int64_t>(video->joints.size())) joints = video->joints[index];
    return cursor->at(index);
  }
};

// "START:END" seconds (either may be empty) -> frames [first, end) of the sequence.
std::pair<int64_t, int64_t> source_range(const std::string& range, const PoseSequence& seq) {
  if (range.empty()) return {0, seq.frames};
  const size_t colon = range.find(':');
  double a = 0, b = seq.duration_s();
  try {
    if (colon == std::string::npos) throw std::invalid_argument(range);
    if (colon > 0) a = std::stod(range.substr(0, colon));
    if (colon + 1 < range.size()) b = std::stod(range.substr(colon + 1));
  } catch (const std::exception&) {
    throw Error(ErrorCode::kUsage, "--source-range '" + range + "': give START:END in seconds, e.g. 2.5:10");
  }
  const int64_t first = std::lround(a * seq.fps), end = std::min<int64_t>(std::lround(b * seq.fps), seq.frames);
  if (a < 0 || first >= end)
    throw Error(ErrorCode::kUsage, "--source-range '" + range + "': empty for a source of " +
                                       std::to_string(seq.duration_s()) + " s");
  return {first, end};
}

Source load_source(const ReenactCliOptions& o, const GlobalOptions& g, Timings& timings, const FrameProgress& report);

std::string audio_file(const ReenactCliOptions& o) {
  if (o.audio == "none") return "";
  const std::string file = o.audio == "target" ? o.target : o.audio == "source" ? o.source : "";
  if (o.audio == "auto") return !o.source.empty() && !is_motion_file(o.source) && io::probe_video(o.source).has_audio
                                    ? o.source : "";
  if (o.audio == "source" && is_motion_file(o.source))
    throw Error(ErrorCode::kUsage, "--audio source: the source '" + o.source + "' is a motion file; use target or none");
  if (file.empty()) throw Error(ErrorCode::kUsage, "--audio source: 'reenact sample' has no source; use target or none");
  if (!io::probe_video(file).has_audio)
    throw Error(ErrorCode::kInput, "--audio " + o.audio + ": '" + file + "' has no audio stream; use --audio none");
  return file;
}

// K renders in one picture: ceil(sqrt K) columns, each cell the frame scaled by 1 / columns.
cv::Mat grid(const std::vector<cv::Mat>& cells) {
  if (cells.size() == 1) return cells.front();
  const int cols = static_cast<int>(std::ceil(std::sqrt(double(cells.size()))));
  const int rows = static_cast<int>((cells.size() + cols - 1) / cols);
  const int w = cells[0].cols / cols / 2 * 2, h = cells[0].rows / cols / 2 * 2;
  cv::Mat out(rows * h, cols * w, CV_8UC3, cv::Scalar::all(0));
  for (size_t k = 0; k < cells.size(); ++k)
    cv::resize(cells[k], out(cv::Rect(static_cast<int>(k % cols) * w, static_cast<int>(k / cols) * h, w, h)), {w, h}, 0,
               0, cv::INTER_AREA);
  return out;
}

// Behavior codes of both sequences per window and their distance d_β (paper §4: how well the
// result carries the source's behavior), and the output frames each window covers.
json behavior_windows(behavior::BehaviorModel& model, const PoseSequence* source, const PoseSequence& result,
                      double fps_out, const PoseSequence* generated = nullptr) {
  json windows = json::array();
  const std::vector<behavior::BehaviorCode> out = behavior::encode(model, result);
  std::vector<behavior::BehaviorCode> gen;
  if (generated) gen = behavior::encode(model, *generated);
  std::vector<behavior::BehaviorCode> src;
  if (source) src = behavior::encode(model, behavior::prepare_sequence(model, *source, "source"));
  for (size_t k = 0; k < out.size(); ++k) {
    const double first = out[k].start_frame / model.fps, end = first + model.seq_len() / model.fps;
    json w = {{"index", k}, {"first_output_frame", std::lround(first * fps_out)},
              {"end_output_frame", std::lround(end * fps_out)}, {"result_mu", out[k].mu}, {"d_beta", nullptr}};
    if (k < src.size()) {
      double d = 0;
      for (size_t i = 0; i < out[k].mu.size(); ++i) d += std::pow(out[k].mu[i] - src[k].mu[i], 2);
      w["d_beta"] = std::sqrt(d);
      w["source_mu"] = src[k].mu;
      if (k < gen.size()) {  // the model's motion before it was placed in the scene
        double e = 0;
        for (size_t i = 0; i < gen[k].mu.size(); ++i) e += std::pow(gen[k].mu[i] - src[k].mu[i], 2);
        w["d_beta_generated"] = std::sqrt(e);
      }
    }
    windows.push_back(w);
  }
  return windows;
}

// How the body was placed in the target's scene, its feet and its trunk, for --json and run.json.
json placement_json(const Placement& p, const PoseSequence* source) {
  auto feet = [](const FootStats& f) {
    return json{{"skate_mm_per_frame", std::round(f.skate_mm * 100) / 100}, {"float_mm", std::round(f.float_mm * 10) / 10},
                {"contact_fraction", std::round(f.contact_fraction * 1000) / 1000}};
  };
  json j = {{"root", to_string(p.mode)}, {"scale", p.scale}, {"planned_turn_deg", p.planned_turn_deg},
            {"max_turn_deg", p.max_turn_deg},
            {"steered_frames", p.steered_frames}, {"floor_y_m", p.floor_y},
            {"feet", {{"placed", feet(p.feet_before)}, {"output", feet(p.feet_after)}}},
            {"trunk_tilt_deg", {{"output", trunk_tilt_deg(p.motion)}, {"start", p.start_tilt_deg},
                                {"straightened", p.straightened_deg}}},
            {"lean_deg", {{"output", lean_deg(p.motion)}}}};
  if (p.mode == RootMode::kScene) {
    j["region"] = p.region;
    j["floor_shift_m"] = p.floor_shift_m;
    j["nearest_depth_m"] = p.nearest_depth_m;
    if (!p.note.empty()) j["note"] = p.note;
  }
  if (source) {
    j["feet"]["source"] = feet(foot_stats(*source, floor_height(*source)));
    j["trunk_tilt_deg"]["source"] = trunk_tilt_deg(*source);
    j["lean_deg"]["source"] = lean_deg(*source);
  }
  return j;
}

// The top-down plot of the debug viewer: the floor region the camera sees, the source's path and
// the placed one (x, z metres).
json placement_plot(const Placement& p) {
  auto points = [](const std::vector<Eigen::Vector2d>& v) {
    json a = json::array();
    for (const Eigen::Vector2d& q : v) a.push_back({std::round(q.x() * 1000) / 1000, std::round(q.y() * 1000) / 1000});
    return a;
  };
  return {{"root", to_string(p.mode)}, {"region", points(p.region_outline)}, {"region_cell_m", 0.25},
          {"source_path", points(p.source_path)}, {"placed_path", points(p.placed_path)},
          {"region_kind", p.region}, {"scale", p.scale}, {"note", p.note}};
}

struct RenderJob {
  const ReenactCliOptions& o;
  const GlobalOptions& g;
  Source* source = nullptr;  // transfer only
  const TrackedVideo& target;
  int64_t at = 0;
  std::vector<ProjectedMotion> motions;  // one per sample (transfer: one), placed on the backdrop
  std::shared_ptr<appearance::Renderer> renderer;
  std::shared_ptr<Backdrop> backdrop;
  std::shared_ptr<const std::vector<appearance::NativeReference>> references;  // the detail's frames
  double detail = 1;  // --detail, or 0 where the model is of another person (appearance_for)
  bool detail_auto = false;  // --detail auto: render_and_encode sets `detail` from the sharpness it measures
  double detail_at_one = -1;  // ... that sharpness, at strength 1 (NaN: nothing measured)
  // --check-pose with --side-by-side: the result panel alone is also written here, for the check
  std::string check_video = {};
  // Filled in by render_and_encode: the frames that show the plate's never-seen region, and its
  // mean contrast there (Compositor::shown_hole_contrast).
  int64_t shown_hole_frames = 0;
  double shown_hole_contrast = 0;
  // ... and the rendered person's mean sharpness against the target video's (Compositor::sharpness;
  // -1 without detail references) over how many frames.
  int64_t sharpness_frames = 0;
  double sharpness = -1;
};

// The target's camera motion for --json and run.json: how the output was composited and why.
json camera_json(const CameraMotion& m, Backdrop::Mode mode) {
  int64_t bridged = 0;  // failed frames that take an alignment interpolated from their neighbours
  for (int64_t f = 0; f < static_cast<int64_t>(m.frames.size()); ++f)
    if (!m.frames[f].ok && alignment_at(m, f)) ++bridged;
  return {{"compositing", to_string(mode)}, {"bridged_frames", bridged}, {"static", m.is_static}, {"aligned", m.aligned},
          {"measurable", m.measurable}, {"reference_frame", m.reference}, {"failed_frames", m.failed},
          {"max_corner_shift_px", m.max_corner_shift_px}, {"median_rms_px", m.median_rms_px},
          {"min_inlier_fraction", m.min_inlier_fraction}, {"seconds", m.seconds}, {"summary", m.summary()}};
}

// Renders, composites and encodes; writes the debug panels. Returns the output's size.
cv::Size render_and_encode(RenderJob& job, Timings& timings, std::optional<DebugWriter>& debug) {
  const auto t0 = Clock::now();
  const ReenactCliOptions& o = job.o;
  const io::Rational rate = output_rate(o, job.target.video);
  const double fps_out = rate.value();
  std::vector<Compositor> comps;
  appearance::DetailOptions detail;
  detail.strength = job.detail;
  for (const ProjectedMotion& m : job.motions)
    comps.emplace_back(job.renderer, job.backdrop, m.joints, fps_out, job.references, detail);
  if (job.detail_auto) {  // one strength for every sample, from the first's frames
    job.detail_at_one = comps.front().calibrate_detail(kDetailSharpnessGoal, kDetailMostStrength, kDetailSamples);
    job.detail = comps.front().detail_strength();
    for (Compositor& c : comps) c.set_detail_strength(job.detail);
    spdlog::info("detail strength {:.2f}: the rendered person's sharpness against the target's video {:.3f} at 1, "
                 "goal {}", job.detail, job.detail_at_one, kDetailSharpnessGoal);
  }
  const int64_t T = comps.front().frames();
  if (debug) {
    json camera = camera_json(job.target.camera_motion, job.backdrop->mode());
    camera["frames"] = json::array();
    const auto& fit = job.target.camera_motion.frames;
    for (int64_t t = 0; t < T; ++t) {
      const int64_t f = job.backdrop->target_frame(t);
      const FrameAlignment a = f < static_cast<int64_t>(fit.size()) ? fit[f] : FrameAlignment{};
      camera["frames"].push_back({{"target_frame", f}, {"corner_shift_px", a.corner_shift_px}, {"rms_px", a.rms_px},
                                  {"inlier_fraction", a.inlier_fraction}, {"ok", a.ok}});
    }
    debug->set_camera(job.target.plate, camera);
  }
  std::optional<FrameCursor> target_frames;
  if (o.side_by_side) target_frames.emplace(job.target.video, job.at);
  io::WriterOptions w;
  w.fps = rate;
  w.crf = o.crf;
  // veryfast at CRF 16: the files of medium at CRF 18 (834 vs 837 KB for 10 s of 720p) in a third of
  // x264's time (1.1-1.5 s vs 3.5 s; docs/benchmarks.md), the rest of a warm transfer unchanged.
  w.preset = "veryfast";
  w.audio_from = audio_file(o);
  std::optional<io::VideoWriter> writer, check_writer;
  cv::Size size;
  double encode_s = 0;
  ProgressBar bar("render", T, progress_wanted(job.g.quiet));
  for (int64_t first = 0; first < T; first += o.batch) {
    std::vector<std::vector<ComposedFrame>> batch;
    for (Compositor& c : comps) batch.push_back(c.compose(first, o.batch));
    for (size_t i = 0; i < batch.front().size(); ++i) {
      throw_if_interrupted();
      const int64_t t = first + static_cast<int64_t>(i);
      std::vector<cv::Mat> cells;
      for (const auto& b : batch) cells.push_back(b[i].frame);
      cv::Mat result = grid(cells);
      const double time_s = t / fps_out;
      cv::Mat src;
      std::optional<appearance::BodyKeypoints> sj;
      if (job.source && (o.side_by_side || debug)) src = job.source->frame(time_s, sj);
      cv::Mat frame = result;
      if (o.side_by_side) {
        std::vector<std::pair<std::string, cv::Mat>> panels;
        if (!src.empty()) panels.emplace_back("source", src);
        panels.emplace_back("target", target_frames->at(job.at + std::lround(time_s * job.target.fps)));
        panels.emplace_back(job.source ? "result" : "samples", result);
        frame = side_by_side(panels, std::min(result.rows, 480) / 2 * 2);
      }
      if (!writer) {
        size = frame.size();
        writer.emplace(o.out, frame.cols, frame.rows, w);
      }
      const auto te = Clock::now();
      writer->write(frame);
      if (!job.check_video.empty()) {
        io::WriterOptions plain;
        plain.fps = rate;
        if (!check_writer) check_writer.emplace(job.check_video, result.cols, result.rows, plain);
        check_writer->write(result);
      }
      encode_s += std::chrono::duration<double>(Clock::now() - te).count();
      if (debug) {
        const ComposedFrame& c = batch.front()[i];
        DebugFrame d;
        d.source_joints = sj;
        if (!src.empty()) d.source = sj ? draw_skeleton(src, *sj, {0, 200, 255}, std::max(2, src.rows / 240)) : src;
        cv::Mat dim = c.background * 0.5;
        d.skeleton = draw_skeleton(dim, job.motions.front().joints[t], {80, 255, 80}, std::max(2, dim.rows / 240));
        d.stickman = c.stickman;
        d.crop = c.crop.bgr;
        d.alpha = c.crop.alpha;
        d.composite = c.frame;
        d.result_joints = job.motions.front().joints[t];
        debug->add(d);
      }
      bar.update(t + 1);
    }
  }
  bar.finish();
  // The writer opens on the first frame (its size comes from it); no frame means nothing to close.
  if (!writer) throw Error(ErrorCode::kInput, "nothing to render into '" + o.out + "': the re-enactment has no frames");
  const auto tc = Clock::now();
  writer->close();
  if (check_writer) check_writer->close();
  encode_s += std::chrono::duration<double>(Clock::now() - tc).count();
  timings.add("render_encode", t0);
  double network = 0, composite = 0;
  double shown = 0, sharp = 0;
  for (const Compositor& c : comps) {
    network += c.network_seconds(), composite += c.composite_seconds();
    shown += c.shown_hole_contrast() * c.shown_hole_frames(), job.shown_hole_frames += c.shown_hole_frames();
    if (c.sharpness_frames() > 0) sharp += c.sharpness() * c.sharpness_frames(), job.sharpness_frames += c.sharpness_frames();
  }
  job.sharpness = job.sharpness_frames > 0 ? sharp / job.sharpness_frames : -1;
  job.shown_hole_contrast = job.shown_hole_frames > 0 ? shown / job.shown_hole_frames : 0;
  timings.detail("render_network", network);
  timings.detail("composite", composite);
  timings.detail("encode", encode_s);
  return size;
}

json common_summary(const ReenactCliOptions& o, const TrackedVideo& target, int64_t at, const cv::Size& size,
                    int64_t frames, double fps_out) {
  return {{"output", o.out},
          {"frames", frames},
          {"fps", fps_out},
          {"width", size.width},
          {"height", size.height},
          {"duration_s", frames / fps_out},
          {"start_frame", at},
          {"target", {{"video", target.video}, {"frames", target.joints.size()}, {"fps", target.fps},
                      {"cached", target.from_cache}, {"plate_hole_fraction", target.plate_hole_fraction},
                      {"plate_hole_contrast", target.plate_hole_contrast}, {"plate_hole_detail", target.plate_hole_detail},
                      {"camera", camera_json(target.camera_motion, Backdrop::mode_for(target))},
                      {"up", up_json(target.camera)}}},
          {"behavior_model", o.behavior_model}};
}

void finish_run(const ReenactCliOptions& o, const GlobalOptions& g, json summary, const Timings& timings,
                const std::vector<ProjectedMotion>& motions, std::optional<DebugWriter>& debug, Clock::time_point t0,
                const std::string& check_video = "") {
  if (o.check_pose) {
    ProgressBar bar("check pose", motions.front().poses.frames, progress_wanted(g.quiet));
    // With --side-by-side, the result panel alone (written beside the output, removed after).
    const std::string checked = check_video.empty() ? o.out : check_video;
    PoseConsistency c;
    try {
      c = pose_consistency(checked, motions.front().joints, o.models_dir, [&bar](int64_t d, int64_t) { bar.update(d); });
    } catch (...) {
      if (!check_video.empty()) fs::remove(check_video);
      throw;
    }
    if (!check_video.empty()) fs::remove(check_video);
    bar.finish();
    summary["pose_consistency"] = {{"error_torso", c.error}, {"error_torso_either_side", c.error_either_side},
                                   {"frozen_baseline_torso", c.frozen},
                                   {"found_fraction", c.found_fraction}, {"frames", c.frames}};
    spdlog::info("pose consistency: re-detected joints {:.3f} torso lengths from the rendered poses ({:.3f} with either "
                 "side's labels; a still person: {:.3f}), a person found on {:.0f} % of frames", c.error,
                 c.error_either_side, c.frozen, 100 * c.found_fraction);
  }
  summary["seconds"] = timings.to_json();
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  summary["seconds"]["total"] = std::round(total * 100) / 100;
  summary["realtime_factor"] = total / std::max(summary["duration_s"].get<double>(), 1e-9);
  summary["frames_leaving_picture"] = motions.front().frames_leaving;
  summary["alignment_scale"] = motions.front().scale;
  if (debug) {
    json run = summary;
    run["settings"] = {{"pose_model", o.pose_model}, {"pose_config", o.pose_config}, {"crf", o.crf},
                       {"fit_appearance", o.fit}, {"no_cache", o.no_cache}, {"side_by_side", o.side_by_side}};
    run["versions"] = {{"reenact", "0.1.0"}, {"blas", loaded_blas()}};
    debug->finish(run);
    spdlog::info("debug frames and viewer: '{}'", (fs::path(o.debug) / "index.html").string());
  }
  json out = summary;
  for (json& w : out["windows"]) w.erase("result_mu"), w.erase("source_mu");  // the codes are in run.json
  if (o.json) std::cout << out.dump(2) << "\n";
  // `reenact batch` reads each job's summary from here (which job fitted a person, which reused it).
  if (const char* report = std::getenv("REENACT_RUN_REPORT"); report && *report) {
    try {  // the video is already in place: a report that cannot be written must not fail the run
      write_text_file(out.dump(2) + "\n", report);
    } catch (const Error& e) {
      spdlog::warn("REENACT_RUN_REPORT: {}", e.what());
    }
  }
  spdlog::info("wrote '{}': {} frames at {:.2f} fps, {}x{} ({:.1f} s of work, {:.1f}x the video's duration)", o.out,
               summary["frames"].get<int64_t>(), summary["fps"].get<double>(), summary["width"].get<int>(),
               summary["height"].get<int>(), total, summary["realtime_factor"].get<double>());
}

Source load_source(const ReenactCliOptions& o, const GlobalOptions& g, Timings& timings, const FrameProgress& report) {
  Source s;
  if (is_motion_file(o.source)) {
    const auto t0 = Clock::now();
    std::vector<PoseSequence> seqs;
    for (PoseSequence& rig : io::read_motion_file(o.source, o.motion))
      if (o.take.empty() || rig.source.find(":" + o.take) != std::string::npos) seqs.push_back(std::move(rig));
    if (seqs.empty()) throw Error(ErrorCode::kInput, "the source '" + o.source + "' has no sequence '" + o.take + "'");
    if (seqs.size() > 1)
      throw Error(ErrorCode::kUsage, "the source '" + o.source + "' holds " + std::to_string(seqs.size()) +
                                         " sequences; choose one with --take (see reenact motion info)");
    s.format = to_string(io::detect_motion_format(o.source));
    s.body = io::to_h36m(seqs.front(), o.motion.rig_mapping);
    s.render.width = 480, s.render.height = 360;
    timings.add("source_motion", t0);
  } else {
    s.video = track(o, g, o.source, "source", false, timings, report);
    s.body = s.video->body;
    s.width = s.video->width, s.height = s.video->height;
  }
  const auto [first, end] = source_range(o.source_range, s.body);
  if (first > 0 || end < s.body.frames) {
    PoseSequence cut = s.body;
    cut.frames = end - first;
    cut.xyz.assign(s.body.xyz.begin() + first * 51, s.body.xyz.begin() + end * 51);
    if (!s.body.valid.empty()) cut.valid.assign(s.body.valid.begin() + first, s.body.valid.begin() + end);
    s.body = std::move(cut);
    s.first_frame = first;
  }
  if (!s.video) {
    s.camera = frame_motion(s.body, s.render);
    s.width = s.render.width, s.height = s.render.height;
  }
  s.info = {{"file", o.source}, {"format", s.format}, {"frames", s.body.frames}, {"fps", s.body.fps},
            {"duration_s", s.body.duration_s()}, {"first_frame", first}};
  if (s.video) s.info["cached"] = s.video->from_cache;
  return s;
}

// The target tracked, and (transfer) the source beside it on another thread: the pose networks
// take one core each (pose/video_track.cpp), so on two cores the two take about as long as the
// longer one. One bar for both, drawn by this thread.
// The behavior model, loaded beside the tracking (0.3 s of a warm run's serial start). A bad file
// still fails before minutes of work: check() at the tracking's frames rethrows its error once ready.
class PendingBehaviorModel {
 public:
  PendingBehaviorModel(const std::string& path, bool needs_flow) {
    if (!fs::is_regular_file(path)) behavior::load_behavior_model(path);  // its own message, at once
    training::AllocationLimit::install();  // before the tracking's threads allocate
    loading_ = std::async(std::launch::async, [path, needs_flow] {
      behavior::BehaviorModel m = behavior::load_behavior_model(path);
      if (needs_flow && !m.has_flow())
        throw Error(ErrorCode::kModel, "'" + path + "' has no normalizing flow; use --from prior, or a model "
                                       "trained with 'reenact train flow'");
      return m;
    });
  }
  void check() {
    if (!model_ && loading_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) model_ = loading_.get();
  }
  behavior::BehaviorModel get() {
    if (!model_) model_ = loading_.get();
    return std::move(*model_);
  }

 private:
  std::future<behavior::BehaviorModel> loading_;  // its destructor waits: no load outlives the run
  std::optional<behavior::BehaviorModel> model_;
};

// `poll` runs on this thread at each of the target's tracked frames and while it waits for the source's.
TrackedVideo track_both(const ReenactCliOptions& o, const GlobalOptions& g, bool sampling, std::optional<Source>& source,
                        Timings& timings, const std::function<void()>& poll) {
  // Each tracking thread sets its own torch threads and OpenCV's (global) for its run and puts back
  // what it found: whichever ends last would leave the other's setting. Put back this thread's here.
  struct Threads {
    int torch = at::get_num_threads(), cv = cv::getNumThreads();
    ~Threads() { at::set_num_threads(torch), cv::setNumThreads(cv); }
  } const threads;
  const bool source_video = !sampling && !is_motion_file(o.source);
  const int64_t source_frames = source_video ? io::probe_video(o.source).frame_count : 0;
  const int64_t bar_total = source_frames + io::probe_video(o.target).frame_count;
  ProgressBar bar(source_video ? "source + target pose" : "target pose", bar_total, progress_wanted(g.quiet));
  std::atomic<int64_t> source_done{0}, target_done{0};
  // One failed: the other's tracking stops at its next frame, and the first error is reported.
  std::atomic<bool> abandon{false}, source_failed{false};
  Timings source_timings;
  std::future<Source> pending;
  if (!sampling)
    pending = std::async(std::launch::async, [&] {
      try {
        return load_source(o, g, source_timings, [&](int64_t done, int64_t) {
          if (abandon) throw Error(ErrorCode::kInterrupted, "the source's tracking was abandoned");
          source_done = done;
        });
      } catch (...) {
        if (!abandon) source_failed = true;  // its own error, not the target's stop
        throw;
      }
    });
  std::optional<TrackedVideo> target;
  try {
    target.emplace(track(o, g, o.target, "target", true, timings, [&](int64_t done, int64_t) {
      if (source_failed) throw Error(ErrorCode::kInterrupted, "the target's tracking was abandoned");
      poll();
      target_done = done;
      bar.update(source_done + target_done);
    }));
    if (pending.valid()) {
      while (pending.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
        throw_if_interrupted();
        poll();
        bar.update(source_done + target_done);
      }
      source.emplace(pending.get());
    }
  } catch (...) {
    abandon = true;
    if (pending.valid()) {
      pending.wait();
      if (source_failed) pending.get();  // the source's own error, the one that stopped the target
    }
    throw;  // the target's (the source's, if any, was only its consequence or the same Ctrl-C)
  }
  bar.update(bar_total);  // a video from the cache reports no frames
  bar.finish();
  timings.prepend(source_timings);
  return std::move(*target);
}

// `transfer` and `sample`: one path. They differ only in where the behavior comes from — the
// source's, re-enacted from the target's posture (transfer), or drawn from the flow or prior (sample).
int run_reenact(const ReenactCliOptions& o, const GlobalOptions& g, bool sampling) {
  install_interrupt_handler();  // this command polls for Ctrl-C at every frame
  const auto t0 = Clock::now();
  check_output(o.out);
  check_not_an_input(o.out, {o.source, o.target, o.appearance_model, o.behavior_model});
  if (sampling && o.check_pose && (o.side_by_side || o.count > 1))
    throw Error(ErrorCode::kUsage, "--check-pose measures one plain sample; use -n 1 without --side-by-side");
  if (!sampling && !fs::is_regular_file(o.source))
    throw Error(ErrorCode::kInput, "the source '" + o.source + "' does not exist");
  if (!fs::is_regular_file(o.target)) throw Error(ErrorCode::kInput, "the target video '" + o.target + "' does not exist");
  const RootMode root_mode = parse_root_mode(o.root);
  PendingBehaviorModel pending_model(o.behavior_model, sampling && o.from == "flow");
  std::shared_ptr<appearance::AppearanceModel> appearance_model;  // a bad file fails before minutes of work
  if (!o.appearance_model.empty())
    appearance_model = std::make_shared<appearance::AppearanceModel>(appearance::load_appearance_model(o.appearance_model));
  else
    load_fit_options(o.fit_config.empty() ? default_fit_config_path() : o.fit_config);  // a bad one fails now too
  std::optional<DebugWriter> debug;
  if (!o.debug.empty()) debug.emplace(o.debug);
  audio_file(o);
  fit_threads_to_load();
  Timings timings;
  std::optional<Source> source;
  const TrackedVideo target = track_both(o, g, sampling, source, timings, [&] { pending_model.check(); });
  behavior::BehaviorModel model = pending_model.get();
  json start_info;
  const int64_t at = start_frame(o.at, target, start_info);
  spdlog::info("start posture: frame {} of the target ({:.2f} s)", at, at / target.fps);
  // The detail's frames decode (most of the target video, one thread) beside the behavior, the
  // model's load or fit: on a warm run 0.5 s that the render no longer waits for. Also with
  // --detail 0: the rendered person's sharpness is judged against them.
  std::future<std::vector<appearance::NativeReference>> pending_references = std::async(std::launch::async, [&] {
    return native_references(target, at, kDetailReferences, appearance::DetailOptions{}.max_side_px);
  });
  start_info["image_residual_px"] = start_image_residual_px(target, at, false);
  start_info["image_residual_corrected_px"] = start_image_residual_px(target, at, true);

  const auto t1 = Clock::now();
  std::vector<PoseSequence> results;
  if (sampling)
    results = behavior::sample(model, target.body, at, o.count,
                               o.from == "prior" ? behavior::SampleFrom::kPrior : behavior::SampleFrom::kFlow, o.seed,
                               o.windows);
  else
    results.push_back(behavior::transfer(model, source->body, target.body, at));
  const double fps_out = output_rate(o, o.target).value();
  std::vector<Placement> placements;
  PlacementOptions placing;
  // Upright: the output's lean (its slow part) no more than the source's (sampling: the default).
  if (source) placing.allowed_tilt_deg = std::clamp(lean_deg(source->body), 0.0, 90.0);
  for (const PoseSequence& r : results) placements.push_back(place_motion(r, target, at, root_mode, placing));
  const json windows =
      behavior_windows(model, source ? &source->body : nullptr, placements.front().motion, fps_out, &results.front());
  const auto backdrop = std::make_shared<Backdrop>(target, at, fps_out);
  std::vector<ProjectedMotion> motions;
  for (const Placement& p : placements) motions.push_back(project_into(p.motion, target, at, fps_out, backdrop.get()));
  timings.add("behavior", t1);
  json placement = placement_json(placements.front(), source ? &source->body : nullptr);

  json appearance_info;
  std::shared_ptr<const std::vector<appearance::NativeReference>> references;
  double detail = 1;
  int64_t frames_out = 0;
  for (const ProjectedMotion& m : motions) frames_out += m.poses.frames;
  auto renderer = appearance_for(o, g, std::move(appearance_model), target, at, t0, frames_out, timings,
                                 appearance_info, pending_references, references, detail);
  RenderJob job{o, g, source ? &*source : nullptr, target, at, motions, renderer, backdrop, references, detail};
  job.detail_auto = o.detail == "auto" && detail > 0;
  if (o.check_pose && o.side_by_side)  // the check scores the result panel alone
    job.check_video =
        (fs::temp_directory_path() / ("reenact-check-pose-" + std::to_string(::getpid()) + ".mp4")).string();
  if (debug)
    debug->set_sizes(source ? source->width : target.width, source ? source->height : target.height, target.width,
                     target.height);
  const cv::Size size = render_and_encode(job, timings, debug);
  json summary = common_summary(o, target, at, size, motions.front().poses.frames, fps_out);
  // What of the output's background was made up rather than seen (spatial inpainting).
  summary["target"]["camera"]["inpainted_share"] = backdrop->inpainted_share();
  summary["target"]["camera"]["inpainted_frames"] = backdrop->inpainted_frames();
  if (job.shown_hole_frames > 0) {  // where the body moved off the plate's never-seen region
    summary["target"]["plate_hole_shown_frames"] = job.shown_hole_frames;
    summary["target"]["plate_hole_contrast_shown"] = job.shown_hole_contrast;
  }
  if (backdrop->inpainted_share() > 0)
    spdlog::info("{:.1f} % of the output's pixels are inpainted background ({} frames without an aligned plate)",
                 100 * backdrop->inpainted_share(), backdrop->inpainted_frames());
  if (source) {
    summary["source"] = source->info;
  } else {
    summary["samples"] = o.count;
    summary["from"] = o.from;
    summary["seed"] = o.seed;
  }
  summary["windows"] = windows;
  if (job.detail_auto) {  // the strength render_and_encode chose, and from what
    appearance_info["detail"] = std::round(job.detail * 1000) / 1000;
    appearance_info["detail_auto"] = {{"sharpness_at_1", std::isfinite(job.detail_at_one) ? json(job.detail_at_one) : json()},
                                      {"goal", kDetailSharpnessGoal}, {"most", kDetailMostStrength},
                                      {"samples", kDetailSamples}};
  }
  summary["appearance"] = appearance_info;
  if (job.sharpness_frames > 0)  // 1 = the rendered person as sharp as the target's own video shows them
    summary["appearance"]["sharpness_vs_target"] = {{"mean", job.sharpness}, {"frames", job.sharpness_frames}};
  summary["placement"] = placement;
  summary["start"] = start_info;
  if (debug) debug->set_placement(placement_plot(placements.front()));
  finish_run(o, g, summary, timings, motions, debug, t0, job.check_video);
  return 0;
}

// Options transfer and sample share.
void add_common(CLI::App* c, ReenactCliOptions& o) {
  c->add_option("-o,--out", o.out, "Output video (.mp4, .mov, .mkv), written atomically")->required();
  c->add_option("--root", o.root, "Where the body goes: scene (the source's path steered to stay in the target's "
                                  "picture, never nearer than the target came), source (the source's metres as they "
                                  "are), in-place (no horizontal root motion)")
      ->capture_default_str()
      ->check(CLI::IsMember({"scene", "source", "in-place"}));
  c->add_option("--at", o.at, "Start posture: a target frame (120) or time (4.5s); default: the earliest frame that "
                              "shows the whole body confidently, standing (upright, feet on the floor); --json says why");
  c->add_option("--behavior-model", o.behavior_model, "Behavior model (default: the shipped models/behavior/cmu.pt, or $REENACT_BEHAVIOR_MODEL)");
  c->add_option("--appearance-model", o.appearance_model, "Appearance model of the target person (.pt); default: the "
                                                          "shipped model fine-tuned on the target (--fit-appearance)");
  c->add_option("--fit-appearance", o.fit, "Fine-tuning of the shipped appearance model on the target when no "
                                           "--appearance-model is given (cached per target): auto (until its held-out "
                                           "L1 stops improving, at most configs/appearance/fit.yaml's ceiling) or "
                                           "minutes")
      ->capture_default_str()
      ->check([](const std::string& v) {
        try {
          parse_fit_budget(v);
          return std::string();
        } catch (const Error& e) {
          return std::string(e.what());
        }
      });
  c->add_option("--fit-config", o.fit_config, "How the fit trains: frozen parts, lr, the auto ceiling and plateau "
                                             "(YAML; default configs/appearance/fit.yaml)")
      ->check(CLI::ExistingFile);
  c->add_option("--base-appearance-model", o.base_appearance_model, "Model the fine-tuning starts from (default: the "
                                                                    "shipped one)");
  c->add_flag("--no-cache", o.no_cache, "Neither read nor write the cache ($XDG_CACHE_HOME/reenact)");
  c->add_flag("--strict", o.strict, "A damaged source or target video (fewer frames than its header says, corrupt "
                                    "packets) is an error (exit 3) instead of a warning");
  c->add_option("--fps", o.fps, "Output frame rate (default: the target's)")->check(CLI::PositiveNumber);
  c->add_option("--crf", o.crf, "x264 quality, 0 (lossless) .. 51")->capture_default_str()->check(CLI::Range(0, 51));
  c->add_option("--audio", o.audio, "Audio of the output: auto (the source's, if it has audio), source, target, none")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "source", "target", "none"}));
  c->add_flag("--side-by-side", o.side_by_side, "Write source | target | result panels, labelled");
  c->add_flag("--json", o.json, "Print a JSON summary on stdout (frames, timings per stage, d_beta per window)");
  c->add_option("--debug", o.debug, "Folder for frame-by-frame debugging: panels per frame, run.json, index.html");
  c->add_flag("--check-pose", o.check_pose, "Re-detect the pose in the output and report how well it follows the "
                                            "rendered poses (in the JSON summary)");
  c->add_option("--detail", o.detail, "How much of the target frame's own detail (texture, face, hands) the person "
                                      "takes at their size in the video: 0 = the renderer's crop scaled up, 1 = full, "
                                      "up to 2; auto = 1 to 1.25, as much as brings the person to a third of the "
                                      "video's own sharpness (a soft video takes more)")
      ->capture_default_str()
      ->check([](const std::string& v) {
        if (v == "auto") return std::string();
        try {
          size_t used = 0;
          const double d = std::stod(v, &used);
          if (used == v.size() && d >= 0 && d <= 2) return std::string();
        } catch (const std::exception&) {
        }
        return "give auto or a number in [0, 2], not '" + v + "'";
      });
  c->add_option("--render-batch", o.batch, "Crops per renderer call (speed / memory trade-off)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  c->add_option("--precision", o.precision, "Renderer arithmetic: auto (bf16 where the CPU has it natively, about "
                                            "twice as fast; else fp32), fp32, bf16")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "fp32", "bf16"}));
  c->add_option("--pose-model", o.pose_model, "BlazePose landmark model: lite, full, heavy")
      ->capture_default_str()
      ->check(CLI::IsMember({"lite", "full", "heavy"}));
  c->add_option("--pose-config", o.pose_config, "Pose settings (YAML, configs/pose/default.yaml)")->check(CLI::ExistingFile);
  c->add_option("--models", o.models_dir, "Folder of the pose models");
}

}  // namespace

void add_transfer(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<ReenactCliOptions>();
  CLI::App* t = app.add_subcommand("transfer", "Make the person of TARGET perform the behavior of SOURCE, rendered "
                                               "in the target's scene");
  t->add_option("source", o->source, "Whose behavior: a video, or a motion file (.bvh, .amc with its .asf, DeepMimic "
                                     ".txt, .npz pose sequence or pose track)")->required();
  t->add_option("target", o->target, "Video of the person who performs it (their appearance, posture and scene)")
      ->required();
  add_common(t, *o);
  t->add_option("--source-range", o->source_range, "START:END seconds of the source to use (either may be empty)");
  t->add_option("--unit", o->motion.unit, "Motion source: BVH length unit (auto, m, cm, mm, inch, cmu or metres per unit)")
      ->capture_default_str();
  t->add_option("--capture-fps", o->motion.fps, "Motion source: capture rate, overriding the file's (0 = the file's)")
      ->check(CLI::NonNegativeNumber);
  t->add_option("--asf", o->motion.asf, "Motion source: the ASF skeleton of an .amc (default: the .asf in its folder)");
  t->add_option("--character", o->motion.character, "Motion source: DeepMimic character file");
  t->add_option("--rig-mapping", o->motion.rig_mapping, "Motion source: built-in rig table (default: the one that fits)");
  t->add_option("--take", o->take, "Motion source with several sequences (Human3.6M): e.g. 'S1/Walking 1'");
  t->footer("Examples:\n  reenact transfer dance.mp4 me.mp4 -o me_dancing.mp4 --side-by-side\n"
            "  reenact transfer ../shared/data/cmu_mocap/bvh_cgspeed/.../05_01.bvh me.mp4 -o me.mp4 --source-range 0:8\n"
            "  reenact transfer dance.mp4 me.mp4 -o out.mp4 --appearance-model me.pt --at 2.5s --debug dbg/");
  t->callback([o, &global, &run] { run = [o, &global] { return run_reenact(*o, global, false); }; });
}

void add_sample(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<ReenactCliOptions>();
  CLI::App* s = app.add_subcommand("sample", "New behaviors of the person of TARGET, rendered in the target's scene");
  s->add_option("target", o->target, "Video of the person")->required();
  add_common(s, *o);
  s->add_option("-n,--count", o->count, "Samples (K > 1: a grid of K videos)")->capture_default_str()->check(CLI::Range(1, 16));
  s->add_option("--from", o->from, "flow: through the normalizing flow (paper 3.4); prior: z ~ N(0, I)")
      ->capture_default_str()
      ->check(CLI::IsMember({"flow", "prior"}));
  s->add_option("--windows", o->windows, "Chained 2 s windows per sample")->capture_default_str()->check(CLI::Range(1, 60));
  s->add_option("--seed", o->seed, "Random seed")->capture_default_str();
  s->footer("Example:\n  reenact sample me.mp4 -n 4 --windows 3 -o me_4_behaviors.mp4");
  s->callback([o, &global, &run] { run = [o, &global] { return run_reenact(*o, global, true); }; });
}

}  // namespace reenact::pipeline
