// `reenact appearance dataset VIDEO... -o person.npz`: person crops, masks and keypoints from
// videos, for training the appearance renderer (appearance/person_dataset.h).
// `reenact appearance render --model M --poses P.npz --appearance VIDEO[:FRAME] -o out.mp4|DIR`:
// renders a person in the poses of a pose track (pipeline/cli/appearance_render.cpp).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "appearance/person_dataset.h"
#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/process/progress.h"
#include "pose/pose_config.h"
#include "pose/pose_models.h"
#include "pose/video_track.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

struct DatasetCliOptions {
  std::vector<std::string> inputs;
  std::string out, model = "full", models_dir, config, mask = "blazepose";
  int size = 128;
  double held_out = 0.15, gap_s = 1.0, margin = 1.3;
  int64_t max_frames = 0;
  bool strict = false;
  bool json = false, no_cache = false;
};

// Videos given one by one or as folders (their video files, sorted by name).
std::vector<std::string> expand_videos(const std::vector<std::string>& inputs) {
  static const std::vector<std::string> kExt = {".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v"};
  std::vector<std::string> out;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(in)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (e.is_regular_file() && std::find(kExt.begin(), kExt.end(), ext) != kExt.end()) found.push_back(e.path().string());
      }
      if (found.empty()) throw Error(ErrorCode::kInput, "folder '" + in + "' holds no video files (" + "mp4, mov, avi, mkv, webm)");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else {
      out.push_back(in);
    }
  }
  return out;
}

int run_dataset(const DatasetCliOptions& o, const GlobalOptions& global) {
  const fs::path dir = fs::absolute(o.out).parent_path();
  if (!fs::is_directory(dir))
    throw Error(ErrorCode::kOutput, "cannot write '" + o.out + "': folder '" + dir.string() + "' does not exist");
  const std::vector<std::string> videos = expand_videos(o.inputs);
  appearance::DatasetOptions d;
  d.crop_size = o.size;
  d.held_out_fraction = o.held_out;
  d.gap_s = o.gap_s;
  d.crop.margin = o.margin;
  d.mask = appearance::parse_mask_source(o.mask);
  d.models_dir = o.models_dir;
  d.validate();
  for (const std::string& v : videos) io::probe_video(v);  // every input is checked before minutes of work
  pose::TrackOptions track;
  track.config = o.config.empty() ? pose::PoseConfig{} : pose::read_pose_config(o.config);
  track.landmark_model = o.model;
  track.models_dir = o.models_dir;
  track.masks = true;
  track.max_frames = o.max_frames;
  track.use_cache = !o.no_cache;
  track.strict = o.strict;
  fit_threads_to_load();
  install_interrupt_handler();  // polled at every frame; the dataset is written only at the end
  appearance::PersonDataset data;
  data.crop_size = d.crop_size;
  for (const std::string& video : videos) {
    const std::string name = fs::path(video).filename().string();
    std::optional<ProgressBar> bar;
    pose::TrackCallbacks cb;
    cb.progress = [&](int64_t done, int64_t total) {
      throw_if_interrupted();
      if (!bar) bar.emplace("pose " + name, total, progress_wanted(global.quiet));
      bar->update(done);
    };
    cb.waiting = [](const std::string&, double) { throw_if_interrupted(); };
    const pose::VideoTrack t = pose::track_video(video, track, cb);
    if (bar) bar->finish();
    bar.reset();
    appearance::DatasetProgress progress;
    progress.frame = [&](const std::string&, int64_t done, int64_t total) {
      throw_if_interrupted();
      if (!bar) bar.emplace("crops " + name, total, progress_wanted(global.quiet));
      bar->update(done);
    };
    appearance::add_person_video(data, t, d, progress);
    if (bar) bar->finish();
  }
  appearance::save_person_dataset(data, o.out);
  nlohmann::json summary = {{"output", o.out}, {"crop_size", data.crop_size}, {"videos", nlohmann::json::array()}};
  for (size_t v = 0; v < data.videos.size(); ++v)
    summary["videos"].push_back({{"video", data.videos[v].path},
                                 {"train", data.indices(false, static_cast<int>(v)).size()},
                                 {"held_out", data.indices(true, static_cast<int>(v)).size()}});
  if (o.json) std::cout << summary.dump(2) << "\n";
  spdlog::info("wrote '{}': {} crops of {}² from {} video(s)", o.out, data.frames.size(), data.crop_size, data.videos.size());
  return 0;
}

}  // namespace

void add_appearance_render(CLI::App& appearance, const GlobalOptions& global, Run& run);

void add_appearance(CLI::App& app, const GlobalOptions& global, Run& run) {
  CLI::App* a = app.add_subcommand("appearance", "The appearance renderer: person datasets from video, rendering");
  a->require_subcommand(1);
  auto o = std::make_shared<DatasetCliOptions>();
  CLI::App* d = a->add_subcommand("dataset", "Person crops, masks and keypoints of every frame with a pose, split by time "
                                             "into train and held-out (one appearance per video)");
  d->add_option("videos", o->inputs, "Videos, or folders of videos")->required();
  d->add_option("-o,--out", o->out, "Output .npz")->required();
  d->add_option("--size", o->size, "Crop side in pixels (= the model's network.resolution)")->capture_default_str();
  d->add_option("--held-out", o->held_out, "Fraction of each video (its end) held out")->capture_default_str();
  d->add_option("--gap", o->gap_s, "Seconds dropped before the held-out part")->capture_default_str();
  d->add_option("--margin", o->margin, "Crop side / longer side of the keypoints' box")->capture_default_str();
  d->add_option("--model", o->model, "Landmark model: lite, full, heavy")->capture_default_str();
  d->add_option("--mask", o->mask, "Person mask: blazepose (its segmentation) or rvm (RVM's matte, near the tracked "
                                   "person; README: bench/mask_check)")->capture_default_str();
  d->add_option("--config", o->config, "Pose settings (YAML, configs/pose/default.yaml)");
  d->add_option("--max-frames", o->max_frames, "Per video, stop after this many frames (0 = all)");
  d->add_flag("--strict", o->strict, "A damaged video (fewer frames than its header says, corrupt packets) is an "
                                     "error (exit 3) instead of a warning");
  d->add_option("--models", o->models_dir, "Folder of the pose models (default: models/human-models/models)");
  d->add_flag("--json", o->json, "Print a JSON summary");
  d->add_flag("--no-cache", o->no_cache, "Neither read nor write the track cache ($XDG_CACHE_HOME/reenact/tracks)");
  d->footer("Example:\n  reenact appearance dataset ../shared/data/videos/romp_sample_video2_aerobics.mp4 --size 128 -o aerobics.npz");
  d->callback([o, &global, &run] { run = [o, &global] { return run_dataset(*o, global); }; });
  add_appearance_render(*a, global, run);
}

}  // namespace reenact::pipeline
