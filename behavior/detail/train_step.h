// One training iteration of the behavior model (steps 1–4 of behavior/trainer.h), exposed for
// the benchmark (bench/behavior_bench.cpp), which times exactly what training runs.
#pragma once

#include <torch/optim/adam.h>

#include <array>

#include "behavior/behavior_model.h"

namespace reenact::behavior::detail {

struct Optimizers {
  torch::optim::Adam vae, psi;  // encoder + decoder; posture model ψ
};

// x: [B, seq_len + 1, pose_dim] z-scored. frozen: only ψ trains. Returns {loss, rec, kl, ψ mse}.
std::array<double, 4> train_step(BehaviorModel& model, Optimizers& opt, const torch::Tensor& x, bool frozen);

}  // namespace reenact::behavior::detail
