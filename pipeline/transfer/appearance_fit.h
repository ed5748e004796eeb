// The appearance model of a target person when none is given: the shipped model fine-tuned on the
// target video for a wall-time budget, cached by the video's and the base model's content, so the
// second transfer onto the same target renders at once.
//
// Fine-tuning: a person dataset at the model's resolution, cropped along the target's own pose
// track (the transfer's: same landmark model and settings, no second tracking pass) (10 % held out after a
// 0.3 s gap, to report the fit), then the base model's training schedule shortened so that its
// learning-rate decay ends with the budget (steps = budget / seconds_per_step), stopped by the
// budget in any case. Cache: <cache>/appearance/<key>.pt, a checkpoint <key>.pt.ckpt while it runs
// (an interrupted fit resumes from it). One fit per key across processes: the fit holds
// <key>.pt.lock (io/file_lock.h); a second process wanting the same model waits for it, then loads
// what the first one wrote (`how` = "waited"); a holder killed mid-fit frees the lock, and the next
// process resumes from the checkpoint. Part files of a killed writer are removed, never read.
//
//   FittedAppearance f = fit_appearance({&target.pose, default_appearance_model_path(), "", 10}, cb);
#pragma once

#include <functional>
#include <string>

#include "appearance/appearance_model.h"
#include "appearance/person_dataset.h"
#include "pose/video_track.h"

namespace reenact::pipeline {

struct AppearanceFitRequest {
  const pose::VideoTrack* track = nullptr;  // the target's, with masks
  std::string base_model;          // the model fine-tuned (the shipped default)
  std::string models_dir;          // pose models ("" = default)
  double minutes = 10;             // wall-time budget of the training
  double seconds_per_step = 2.5;   // measured on 2 cores at 128² (README, appearance bench)
  bool use_cache = true;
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
  double seconds = 0;
};

struct FitCallbacks {
  std::function<void(int64_t done, int64_t total)> dataset;  // frames decoded for the crops
  std::function<void(int64_t step, int64_t total)> train;
  // About every 0.2 s while another process fits the same model: who, and for how long we waited.
  std::function<void(const std::string& holder, double seconds)> waiting;
};

// The fit's data: crops of `crop_size` along the target's track (the last 10 % held out after a
// 0.3 s gap). The same crops `reenact appearance dataset --held-out 0.1 --gap 0.3` makes from the
// same track settings. Error(kNoPerson) / Error(kInput) as build_person_dataset.
appearance::PersonDataset fit_dataset(const pose::VideoTrack& track, int crop_size,
                                      const std::function<void(int64_t done, int64_t total)>& progress = {});

// Error(kNoPerson) / Error(kInput) as build_person_dataset (too few frames with a whole person).
FittedAppearance fit_appearance(const AppearanceFitRequest& request, const FitCallbacks& callbacks = {});

}  // namespace reenact::pipeline
