// Data-parallel training over `world` processes, as the trainers (behavior/, appearance/) see it:
// every process draws the whole batch the same way, computes its slice [lo, hi) of it, and weights
// its losses by its share of the batch; gradients and logged numbers are then summed across the
// processes. training/distributed.h supplies `allreduce_sum` over c10d/Gloo. world = 1: one
// process, no sums.
//
// Header-only: only the torch-using stages include it (reenact_io itself does not link torch).
#pragma once

#include <torch/types.h>

#include <functional>
#include <utility>
#include <vector>

namespace reenact::training {

struct DataParallel {
  int rank = 0, world = 1;
  std::function<void(std::vector<torch::Tensor>& tensors)> allreduce_sum;  // in place, every process
  bool is_main() const { return rank == 0; }

  // This process's rows of a batch of B: [lo, hi).
  std::pair<int64_t, int64_t> slice(int64_t B) const { return {B * rank / world, B * (rank + 1) / world}; }

  // Gradients of `params` (each already of this process's share of the mean loss) summed over the
  // processes; absent gradients count as zero.
  void sync_gradients(const std::vector<torch::Tensor>& params) const {
    if (world <= 1) return;
    std::vector<torch::Tensor> grads;
    for (const torch::Tensor& w : params) {
      if (!w.grad().defined()) w.mutable_grad() = torch::zeros_like(w);
      grads.push_back(w.grad());
    }
    allreduce_sum(grads);
  }

  // Numbers summed over the processes (each already weighted by its share); unchanged for one.
  void sum(std::vector<double>& values) const {
    if (world <= 1 || values.empty()) return;
    std::vector<torch::Tensor> t = {torch::tensor(values, torch::kFloat64)};
    allreduce_sum(t);
    for (size_t k = 0; k < values.size(); ++k) values[k] = t[0][static_cast<int64_t>(k)].item<double>();
  }
};

}  // namespace reenact::training
