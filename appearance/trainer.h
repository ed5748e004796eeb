// Training of the appearance renderer (configs/appearance/*.yaml). Per step, on a batch of pairs
// (target frame t, appearance frame a: another training frame of the same person, never t itself
// — the official code used the target frame on Human3.6M):
//   1. q(z | image_a, stickman_a); z = mean + sigma * eps; out = decode(stickman_t, z)
//   2. the keypoint regressor takes regressor_steps Adam steps of its own on mean.detach()
//   3. renderer: l1_weight·L1 + perceptual + alpha_weight·BCE(alpha, mask_t) + γ·KL
//      − regressor_weight·min(L_reg, clamp), on the composite over grey (RGB where alpha says
//      person, the truth masked likewise); the regressor term's gradient reaches the appearance
//      encoder (the official code computed it under no_grad, so it did nothing)
//      + look_weight·look on look_pairs codes decoded with another person's stickman (off by
//      default; appearance/look_loss.h)
//   4. dual step γ <- max(0, γ + η (KL − I_KL))
// Deterministic: batch choice, augmentation, dropout and ε come from (seed, step), so a resumed
// run continues exactly as an uninterrupted one.
// Data-parallel (settings.parallel, training/data_parallel.h): every process draws the whole batch, its
// augmentation and ε, and computes its slice; gradients (renderer and each regressor step), the
// perceptual term's normalisers, the regressor clamp's decision, the logged numbers and the
// --minutes stop are summed or decided over all processes, so W processes train the model one
// process does — exactly with dropout 0; with dropout each process draws its own masks (from
// (seed, step, rank)). Only the main process evaluates, draws grids and writes checkpoints. A checkpoint (model, both optimisers, regressor,
// γ, history) is written every checkpoint_every steps and when a --minutes budget ends.
//
//   AppearanceModel m = train_appearance(AppearanceModel::create(o), data, settings, callbacks);
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/appearance_model.h"
#include "appearance/person_dataset.h"
#include "training/data_parallel.h"

namespace reenact::appearance {

struct StepRecord {
  int64_t step = 0;          // 1-based, the step just taken
  double lr = 0;
  double loss = 0;           // the optimised loss, mean over the steps since the last record
  double l1 = 0, perceptual = 0, alpha = 0, kl = 0, regressor = 0;
  double look = 0;           // the look term on swapped renders (0 when it is off)
  double gamma_kl = 0;
  double test_l1 = -1;       // held-out masked-composite L1 (-1: not evaluated at this record)
  double seconds = 0;        // since the run (all sittings) started
};
std::string csv_header();
std::string csv_row(const StepRecord& r, int precision = 8);

struct TrainerSettings {
  std::string checkpoint;    // "" = none
  bool resume = false;       // continue from `checkpoint`
  double minutes = 0;        // stop (checkpoint kept) after this much wall time in this sitting; 0 = none
  int64_t stop_after = 0;    // stop after this many steps of this sitting (tests of --resume)
  std::string models_dir;    // for the BlazePose perceptual network
  int record_every = 25;     // steps per StepRecord
  training::DataParallel parallel;  // one process unless launched as several (training/distributed.h)
  std::function<bool()> stop_requested;  // polled before every step (Ctrl-C): stop, checkpoint kept
  // A fit of unknown length (reenact transfer --fit-appearance auto); off while eval_every is 0,
  // when the lr decays linearly over training.steps. On: the lr stays at training.lr until the
  // held-out L1 (every eval_every steps, on `frames` crops) has gone `patience` checks without
  // beating its best by min_gain (relative), or until 1 − anneal_fraction of the step or time
  // budget (training.steps, `minutes`) is spent; then it decays linearly to lr_end_fraction over
  // anneal_fraction of the whole fit (anneal_fraction / (1 − anneal_fraction) × the steps so far),
  // and the training ends, complete.
  struct Plateau {
    int eval_every = 0;
    int frames = 24;
    int patience = 2;
    double min_gain = 0.01;
    double anneal_fraction = 0.25;
  } plateau;
};

struct TrainerCallbacks {
  std::function<void(int64_t step, int64_t total)> progress;
  std::function<void(const std::vector<StepRecord>& history)> record;
  std::function<void(int64_t step, const cv::Mat& grid)> grid;  // appearance | stickman | (part warp) | output | truth
  std::function<void(int64_t step, double held_out_l1)> held_out;  // each plateau check's number
};

struct TrainResult {
  AppearanceModel model;
  bool complete = false;     // all training.steps done, or a plateau's anneal (else: budget or stop_after ended it)
  std::vector<StepRecord> history;
  int64_t anneal_from = -1;  // with settings.plateau: the step the anneal began at (-1: none)
  std::string anneal_why;    // "plateau", "step budget" or "time budget"
};

// `model` is fresh (AppearanceModel::create) or pre-trained (--init: fine-tuning, the options of
// `model` are used and its step count restarts). Error(kModel) if data and model sizes differ,
// Error(kInput) if the data has no training pairs.
TrainResult train_appearance(AppearanceModel model, const PersonDataset& data, const TrainerSettings& settings,
                             const TrainerCallbacks& callbacks);

// The dual step on the KL multiplier: γ <- max(0, γ + η (KL − I_KL)).
double dual_step(double gamma, double kl_nats, double budget_nats, double lr);

// Masked-composite L1 of the model on held-out frames (appearance: the person's middle training
// frame), at most `max_frames` of them, evenly spaced. Used for the training log.
double held_out_l1(AppearanceModel& model, const PersonDataset& data, int max_frames);

}  // namespace reenact::appearance
