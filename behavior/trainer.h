// Training of the behavior model (paper §3.2–3.4, reference schedule in configs/behavior/*.yaml).
//
// train_behavior, per iteration on a batch of z-scored windows x [B, 51, 51]:
//   1. q(z|x_0..49) -> μ, log σ; z = μ + σ ε (z = μ for the cAE); x̂_1..50 = decode(z, x_0)
//   2. ψ: posture_steps Adam steps on ‖p̂ψ(μ.detach(), t) − x_t‖² at random t (ψ never sees the VAE loss)
//   3. VAE: rec_weight·MSE + γ_KL·KL − γ_C Σ_c min(L_ψ, c) (cVAE: kl_weight·KL; cAE: no KL), one Adam
//      step on encoder + decoder only (ψ's gradients from this loss are discarded)
//   4. dual step γ_KL <- max(0, γ_KL − η (I_KL − KL_batch)) (full / no_posture)
// After each epoch: held-out reconstruction error and KL (z = μ), a checkpoint (model + both
// optimisers + γ_KL + history), so a killed run resumes where the last epoch ended. Each epoch draws
// its shuffle and noise from (seed, epoch): the same seed gives the same model, resumed or not.
//
// train_flow: the encoder frozen, the flow fits posterior samples z = μ + σ ε of the training
// windows (fresh ε each epoch) by Eq. 6; the held-out log-likelihood is logged per epoch.
//
//   BehaviorModel m = train_behavior(options, dataset, {"m.pt.ckpt"}, callbacks);
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "behavior/behavior_model.h"
#include "training/data_parallel.h"
#include "io/mocap/motion_dataset.h"

namespace reenact::behavior {

// One epoch's numbers; train values are means over the epoch's batches.
struct EpochRecord {
  int epoch = 0;          // 1-based
  double lr = 0;
  double loss = 0;        // the optimised loss (behavior: VAE loss; flow: Eq. 6 per dimension)
  double rec = 0;         // reconstruction MSE, z-scored units
  double kl = 0;          // KL per sample, nats
  double gamma_kl = 0;    // at the epoch's end
  double posture = 0;     // ψ's posture MSE (its own training loss)
  double test_rec = 0;    // held-out reconstruction MSE (z = μ)
  double test_kl = 0;     // held-out KL
  double test_loglik = 0; // flow: held-out mean log p(z) per dimension (nats)
  double seconds = 0;
};

// The columns of a training log, and one row of it (CSV).
std::string csv_header(bool flow);
std::string csv_row(const EpochRecord& r, bool flow);

// Data-parallel training (training/data_parallel.h; training/distributed.h makes one over c10d/Gloo).
using training::DataParallel;

struct TrainerSettings {
  std::string checkpoint;   // written after every epoch (by the main process only); "" = none
  bool resume = false;      // continue from `checkpoint` (Error(kConfig) if options other than the epoch count differ)
  int stop_after = 0;       // stop after this many epochs of this run (0 = train to the end)
  DataParallel parallel;
};

struct TrainerCallbacks {
  std::function<void(int64_t done, int64_t total)> progress;  // batches over the whole run
  std::function<void(const std::vector<EpochRecord>& history, const BehaviorModel& model)> epoch_end;
};

// Windows of one split as a [N, window, 17·3] float tensor in metres (canonical frame).
torch::Tensor dataset_windows(const io::MotionDataset& data, bool test);

BehaviorModel train_behavior(const BehaviorOptions& options, const io::MotionDataset& data, const TrainerSettings& settings,
                             const TrainerCallbacks& callbacks, std::vector<EpochRecord>* history = nullptr);

// Trains model.flow (created fresh unless resuming) on the model's posteriors of data's training split.
void train_flow(BehaviorModel& model, const io::MotionDataset& data, const TrainerSettings& settings,
                const TrainerCallbacks& callbacks, std::vector<EpochRecord>* history = nullptr);

}  // namespace reenact::behavior
