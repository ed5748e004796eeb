// One training iteration of the behavior model (steps 1–4 of behavior/trainer.h), exposed for
// the benchmark (bench/behavior_bench.cpp), which times exactly what training runs.
#pragma once

#include <torch/optim/adam.h>

#include <array>

#include "behavior/behavior_model.h"
#include "behavior/trainer.h"

namespace reenact::behavior::detail {

struct Optimizers {
  torch::optim::Adam vae, psi;  // encoder + decoder; posture model ψ
};

// x: [B, seq_len + 1, pose_dim] z-scored, the whole batch. frozen: only ψ trains. Returns {loss,
// rec, kl, ψ mse} over the whole batch. With parallel.world > 1 this process computes its slice of
// the batch (rank r of W: rows [r·B/W, (r+1)·B/W)) and the gradients and numbers are combined
// across processes; every random draw is made for the whole batch and sliced, so W processes make
// the same step as one.
std::array<double, 4> train_step(BehaviorModel& model, Optimizers& opt, const torch::Tensor& x, bool frozen,
                                 const DataParallel& parallel = {});

}  // namespace reenact::behavior::detail
