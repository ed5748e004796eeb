#include "pipeline/transfer/appearance_fit.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>

#include "appearance/person_dataset.h"
#include "appearance/trainer.h"
#include "io/cache.h"
#include "io/config_reader.h"
#include "io/data_dir.h"
#include "io/core/error.h"
#include "io/file_lock.h"
#include "pipeline/process/interrupt.h"
#include "pose/pose_models.h"

namespace reenact::pipeline {

namespace fs = std::filesystem;


void FitOptions::validate(const std::string& where) const {
  auto require = [&](bool ok, const std::string& field, const std::string& what) {
    if (!ok) throw Error(ErrorCode::kConfig, where + "." + field + ": " + what);
  };
  appearance::TrainingOptions t;
  t.frozen = frozen;
  t.augment_color = augment_color;
  try {
    t.validate();
  } catch (const Error& e) {
    throw Error(ErrorCode::kConfig, where + ": " + e.what());
  }
  require(lr > 0 && lr < 1, "lr", "must be in (0, 1)");
  require(seconds_per_step > 0, "seconds_per_step", "must be > 0");
  require(auto_minutes >= 0.1 && auto_minutes <= 600, "auto.ceiling_minutes", "must be in [0.1, 600]");
  require(transfer_minutes == 0 || (transfer_minutes >= 0.1 && transfer_minutes <= 600), "auto.transfer_minutes",
          "must be 0 (off) or in [0.1, 600]");
  require(render_seconds_per_frame >= 0 && render_seconds_per_frame <= 60, "auto.render_seconds_per_frame",
          "must be in [0, 60]");
  require(floor_minutes >= 0.1 && floor_minutes <= auto_minutes, "auto.floor_minutes",
          "must be in [0.1, ceiling_minutes]");
  require(check_every >= 1, "auto.check_every", "must be >= 1");
  require(check_frames >= 1, "auto.check_frames", "must be >= 1");
  require(patience >= 1, "auto.patience", "must be >= 1");
  require(min_gain >= 0 && min_gain < 1, "auto.min_gain", "must be in [0, 1)");
  require(anneal_fraction > 0 && anneal_fraction < 1, "auto.anneal_fraction", "must be in (0, 1)");
}

FitOptions load_fit_options(const std::string& path) {
  const YAML::Node root = io::load_yaml_file(path);
  FitOptions o;
  io::ConfigReader in(root, path);
  in.read("frozen", o.frozen);
  in.read("lr", o.lr);
  in.read("augment_flip", o.augment_flip);
  in.read("augment_color", o.augment_color);
  in.read("seconds_per_step", o.seconds_per_step);
  if (const YAML::Node a = in.child("auto")) {
    io::ConfigReader c(a, path + ":auto");
    c.read("ceiling_minutes", o.auto_minutes);
    c.read("transfer_minutes", o.transfer_minutes);
    c.read("render_seconds_per_frame", o.render_seconds_per_frame);
    c.read("floor_minutes", o.floor_minutes);
    c.read("check_every", o.check_every);
    c.read("check_frames", o.check_frames);
    c.read("patience", o.patience);
    c.read("min_gain", o.min_gain);
    c.read("anneal_fraction", o.anneal_fraction);
    c.reject_unknown();
  }
  in.reject_unknown();
  o.validate(path);
  return o;
}

std::string default_fit_config_path() { return io::data_path("configs/appearance/fit.yaml"); }

FitBudget parse_fit_budget(const std::string& text) {
  if (text == "auto") return {};
  size_t used = 0;
  double minutes = 0;
  try {
    minutes = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !(minutes >= 0.1 && minutes <= 600))
    throw Error(ErrorCode::kUsage, "--fit-appearance " + text + ": give auto or minutes in [0.1, 600]");
  return {minutes, false};
}

appearance::PersonDataset fit_dataset(const pose::VideoTrack& track, int crop_size,
                                      const std::function<void(int64_t done, int64_t total)>& progress) {
  appearance::DatasetOptions d;
  d.crop_size = crop_size;
  d.held_out_fraction = 0.1;
  d.gap_s = 0.3;
  appearance::DatasetProgress p;
  p.frame = [&progress](const std::string&, int64_t done, int64_t total) {
    throw_if_interrupted();
    if (progress) progress(done, total);
  };
  return appearance::build_person_dataset({track}, d, p);
}

FittedAppearance fit_appearance(const AppearanceFitRequest& r, const FitCallbacks& cb) {
  const auto t0 = std::chrono::steady_clock::now();
  FittedAppearance out;
  const pose::VideoTrack& track = *r.track;
  const std::string& video = track.video;
  if (!fs::is_regular_file(r.base_model))  // named now: its hash is in the key
    throw Error(ErrorCode::kModel, "base appearance model '" + r.base_model + "' not found");
  const std::string config = r.config.empty() ? default_fit_config_path() : r.config;
  const FitOptions fit = load_fit_options(config);
  const double minutes = r.until_plateau && r.minutes <= 0 ? fit.auto_minutes : r.minutes;
  // The crops follow the track, so its key (the video's content and the pose settings) is in the model's.
  const std::string key = io::text_hash((track.key.empty() ? io::file_hash(video) : track.key) + "|" +
                                        io::file_hash(r.base_model) + "|fit-3|" + io::file_hash(config) + "|" +
                                        std::to_string(minutes) + (r.until_plateau ? "|auto" : ""));
  // The finished model of this key, if one is in the cache.
  auto from_cache = [&](const char* how) {
    // open(), not stat(): on NFS an open revalidates what another machine wrote (close-to-open).
    if (!std::ifstream(out.path).good() || fs::exists(out.path + ".ckpt")) return false;
    try {
      out.model = appearance::load_appearance_model(out.path);
      out.from_cache = true;
      out.how = how;
      out.steps = out.model.steps_trained;
      out.held_out_l1 = out.model.fit_held_out_l1;
      spdlog::info("appearance model of '{}' from the cache ({}{})", video, out.path,
                   out.how == std::string("waited") ? ", fitted by " + out.waited_for : "");
      return true;
    } catch (const Error& e) {
      spdlog::warn("cached appearance model '{}' is unusable ({}); fitting again", out.path, e.what());
      return false;
    }
  };
  std::unique_ptr<io::FileLock> lock;  // held until the model is in the cache
  if (r.use_cache) {
    out.path = (io::cache_dir("appearance") / (key + ".pt")).string();
    if (from_cache("cached")) return out;
    bool said = false;
    lock = std::make_unique<io::FileLock>(
        out.path + ".lock", "fit of '" + video + "'", [&](const std::string& holder, double seconds) {
          throw_if_interrupted();
          if (!said) spdlog::info("waiting for the appearance fit of '{}' by another process ({})", video, holder);
          said = true;
          if (cb.waiting) cb.waiting(holder, seconds);
        });
    out.waited_seconds = lock->waited_seconds();
    out.waited_for = lock->holder_seen();
    if (from_cache(lock->waited() ? "waited" : "cached")) {  // it may have been finished while we locked
      if (lock->waited()) spdlog::info("waited {:.1f} s for it", out.waited_seconds);
      return out;
    }
    // Whoever held the lock before us is gone: what it left half-written is not to be read.
    if (const int stale = io::remove_stale_parts(out.path, 0); stale > 0)
      spdlog::info("removed {} part file(s) a killed fit left in the cache", stale);
  }
  // Loaded only for a fit: a cached model's run does not read it (0.2 s of a warm transfer).
  appearance::AppearanceModel model = appearance::load_appearance_model(r.base_model);
  const appearance::PersonDataset data = fit_dataset(track, model.resolution(), cb.dataset);
  // The budget, counted like the ceiling from the fit's start (dataset included): the ceiling, or
  // less where the caller must be done earlier, never under the floor.
  double budget = minutes;
  out.budget_by = "ceiling";
  if (r.until_plateau && r.end_by) {
    const double left = std::chrono::duration<double>(*r.end_by - t0).count() / 60;
    if (left < budget) {
      budget = std::max(std::min(fit.floor_minutes, minutes), left);
      out.budget_by = left < fit.floor_minutes ? "floor" : "transfer";
    }
  }
  out.budget_minutes = budget;

  appearance::TrainingOptions& t = model.options.training;
  // auto: a ceiling of steps the time ceiling ends first (as fast a step as this machine takes).
  t.steps = std::max(10, static_cast<int>(std::lround(minutes * 60 / (r.until_plateau ? 0.25 : fit.seconds_per_step))));
  t.frozen = fit.frozen;
  t.lr = fit.lr;
  t.augment_flip = fit.augment_flip;
  t.augment_color = fit.augment_color;
  t.eval_every = t.steps;  // once, at the end: the fit's held-out L1 (or the plateau's last)
  t.grid_every = 0;
  t.checkpoint_every = std::max(10, std::min(t.checkpoint_every, t.steps / 4));
  model.gamma_kl = model.options.objective.gamma_kl_init;
  model.trained_on = {fs::path(video).filename().string()};
  model.options.validate();
  spdlog::info("fitting the appearance model to '{}': {} crops, {} {:.1f} min{} from '{}'", video,
               data.indices(false).size(), r.until_plateau ? "until the held-out L1 stops improving, at most" : "for",
               budget, out.budget_by == "ceiling" ? "" : " (the transfer's time goal)", r.base_model);
  appearance::TrainerSettings s;
  // The budget is the fit's, dataset included (at least a tenth of it is left to train).
  const double spent_min = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60;
  // ... and what comes after the last step (the 48-crop held-out check and the save, ~3 s on 2
  // cores: a 2-minute fit ended 2.7 s over its ceiling without this).
  constexpr double kFinish_s = 3.0;
  s.minutes = std::max(budget * 0.1, budget - spent_min - kFinish_s / 60);
  s.models_dir = r.models_dir.empty() ? pose::default_models_dir() : r.models_dir;
  if (r.use_cache) {
    s.checkpoint = out.path + ".ckpt";
    s.resume = fs::exists(s.checkpoint);
  }
  if (r.until_plateau) {
    s.plateau.eval_every = fit.check_every;
    s.plateau.frames = fit.check_frames;
    s.plateau.patience = fit.patience;
    s.plateau.min_gain = fit.min_gain;
    s.plateau.anneal_fraction = fit.anneal_fraction;
  }
  appearance::TrainerCallbacks tc;
  tc.held_out = cb.held_out;
  const auto train_start = std::chrono::steady_clock::now();
  tc.progress = [&](int64_t step, int64_t total) {
    throw_if_interrupted();
    if (!cb.train) return;
    if (r.until_plateau) {  // the steps the ceiling leaves at this pace: the bar's ETA is the time left, at most
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - train_start).count();
      if (sec > 0) total = std::clamp<int64_t>(std::llround(step * s.minutes * 60 / sec), step, total);
    }
    cb.train(step, total);
  };
  appearance::TrainResult result = appearance::train_appearance(std::move(model), data, s, tc);
  for (auto it = result.history.rbegin(); it != result.history.rend(); ++it)
    if (it->test_l1 >= 0) {
      out.held_out_l1 = it->test_l1;
      break;
    }
  out.model = std::move(result.model);
  out.steps = out.model.steps_trained;
  out.anneal_from = result.anneal_from;
  out.stopped_early = result.anneal_why == "plateau";
  if (out.held_out_l1 < 0) out.held_out_l1 = appearance::held_out_l1(out.model, data, 20);  // the budget ended it
  out.model.fit_held_out_l1 = out.held_out_l1;  // kept in the file: a cached fit reports it too
  if (r.use_cache) {
    appearance::save_appearance_model(out.model, out.path);
    std::error_code ec;
    fs::remove(s.checkpoint, ec);
    // Render with the model as every later process loads it: the trained one in memory may keep
    // channels-last weights, whose convolutions round differently, so this run's video would differ
    // from theirs.
    out.model = appearance::load_appearance_model(out.path);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace reenact::pipeline
