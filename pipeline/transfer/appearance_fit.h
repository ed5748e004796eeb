// The appearance model of a target person when none is given: the shipped model fine-tuned on the
// target video for a wall-time budget, cached by the video's and the base model's content, so the
// second transfer onto the same target renders at once.
//
// Fine-tuning: a person dataset at the model's resolution, cropped along the target's own pose
// track (the transfer's: same landmark model and settings, no second tracking pass) (10 % held out after a
// 0.3 s gap, to report the fit), then the base model's objective with the fit's schedule
// (FitOptions): the encoders and the decoder's coarse scales frozen (a new person's look is the
// full-resolution layers' business; 40 % less time per step at equal held-out L1), and either a
// fixed budget whose lr decay ends with it, or `auto`: lr held until the held-out L1 stops
// improving, then annealed; stopped by the budget in any case. Cache: <cache>/appearance/<key>.pt, a checkpoint <key>.pt.ckpt while it runs
// (an interrupted fit resumes from it). One fit per key across processes: the fit holds
// <key>.pt.lock (io/file_lock.h); a second process wanting the same model waits for it, then loads
// what the first one wrote (`how` = "waited"); a holder killed mid-fit frees the lock, and the next
// process resumes from the checkpoint. Part files of a killed writer are removed, never read.
//
//   FittedAppearance f = fit_appearance({&target.pose, default_appearance_model_path(), "", 10}, cb);
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "appearance/appearance_model.h"
#include "appearance/person_dataset.h"
#include "pose/video_track.h"

namespace reenact::pipeline {

struct AppearanceFitRequest {
  const pose::VideoTrack* track = nullptr;  // the target's, with masks
  std::string base_model;          // the model fine-tuned (the shipped default)
  std::string models_dir;          // pose models ("" = default)
  double minutes = 10;             // wall-time budget of the training (with `until_plateau`: its ceiling; 0 = the config's)
  // Stop when the held-out L1 stops improving (appearance/trainer.h TrainerSettings::Plateau): the
  // lr held, then annealed; `minutes` only bounds it.
  bool until_plateau = false;
  std::string config;              // the fit's options ("" = default_fit_config_path())
  bool use_cache = true;
  // until_plateau: end by then if the ceiling would end later (the transfer's goal for the whole
  // command, FitOptions::transfer_minutes), but train for at least FitOptions::floor_minutes. Not
  // in the cache key: a fit is the same fit however long it was given.
  std::optional<std::chrono::steady_clock::time_point> end_by;
};

struct FittedAppearance {
  appearance::AppearanceModel model;
  std::string path;                // the cache file ("" without the cache)
  bool from_cache = false;
  std::string how = "fitted";      // "fitted" here, "cached" (found done), "waited" (fitted by another process meanwhile)
  double waited_seconds = 0;       // for another process's fit of the same key
  std::string waited_for;          // that process, as its lock file names it
  int64_t steps = 0;
  double held_out_l1 = -1;         // the fitted model's on the video's last 10 % (-1: not measured)
  bool stopped_early = false;      // until_plateau: the anneal began on a plateau (not at the ceiling)
  int64_t anneal_from = -1;        // until_plateau: the step it began at
  double seconds = 0;
  double budget_minutes = 0;       // what it was given, dataset included (fitted here only)
  std::string budget_by;           // "ceiling", "transfer" (end_by came first) or "floor" (end_by left less)
};

struct FitCallbacks {
  std::function<void(int64_t done, int64_t total)> dataset;  // frames decoded for the crops
  std::function<void(int64_t step, int64_t total)> train;
  std::function<void(int64_t step, double held_out_l1)> held_out;  // until_plateau: each check's number
  // About every 0.2 s while another process fits the same model: who, and for how long we waited.
  std::function<void(const std::string& holder, double seconds)> waiting;
};

// How the fit trains: configs/appearance/fit.yaml (each field documented there; measured in
// docs/results/fit.md). Error(kConfig) naming the file and field on a bad value.
struct FitOptions {
  std::vector<std::string> frozen = {"shape", "appearance", "decoder:3"};  // training.frozen of the fit
  double lr = 1e-3;                // held, then decayed to the base config's lr_end_fraction
  bool augment_flip = false;       // one person's own frames: no mirrored dress, no colour jitter
  double augment_color = 0;
  double seconds_per_step = 1.0;   // a fixed budget's step count = minutes · 60 / this
  double auto_minutes = 2;         // --fit-appearance auto: the ceiling
  double transfer_minutes = 0;     // auto in `transfer`/`sample`: the whole command's goal (0 = the ceiling only) ...
  double render_seconds_per_frame = 0.035;  // ... minus the render's estimate per output frame ...
  double floor_minutes = 0.5;      // ... but the fit gets at least this
  int check_every = 15;            // auto: steps between held-out checks ...
  int check_frames = 16;           // ... on this many held-out crops
  int patience = 3;                // auto: checks without a new best before the anneal
  double min_gain = 0.005;         // auto: relative improvement that counts as a new best
  double anneal_fraction = 0.25;   // auto: the anneal's share of the fit
  void validate(const std::string& where) const;
};
FitOptions load_fit_options(const std::string& path);
std::string default_fit_config_path();  // <data dir>/configs/appearance/fit.yaml

// `--fit-appearance`: "auto" (until the held-out L1 stops improving, at most FitOptions::auto_minutes)
// or minutes in [0.1, 600] (a fixed schedule whose lr decay ends with them). Error(kUsage) otherwise.
struct FitBudget {
  double minutes = 0;  // 0 with until_plateau: the config's ceiling
  bool until_plateau = true;
};
FitBudget parse_fit_budget(const std::string& text);

// The fit's data: crops of `crop_size` along the target's track (the last 10 % held out after a
// 0.3 s gap). The same crops `reenact appearance dataset --held-out 0.1 --gap 0.3` makes from the
// same track settings. Error(kNoPerson) / Error(kInput) as build_person_dataset.
appearance::PersonDataset fit_dataset(const pose::VideoTrack& track, int crop_size,
                                      const std::function<void(int64_t done, int64_t total)>& progress = {});

// Error(kNoPerson) / Error(kInput) as build_person_dataset (too few frames with a whole person).
FittedAppearance fit_appearance(const AppearanceFitRequest& request, const FitCallbacks& callbacks = {});

}  // namespace reenact::pipeline
