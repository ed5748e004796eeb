// The networks of the behavior model (paper §3, §4.1; sizes from NetworkOptions):
//   encoder q(z|x):  LSTM pose_dim -> latent over the encoded frames; last hidden state -> μ, log σ
//   decoder p(x|z,x_t): LSTMCell with hidden and cell state initialised to z, fed its own output
//                    (no teacher forcing), x_{k+1} = x_k + Linear(h_{k+1}) (residual velocities, [40])
//   posture model p̂ψ(x_t|z): MLP on μ ++ MLP embedding of the one-hot frame index -> posture at t
// Poses are z-scored 51-vectors (17 joints x 3, canonical frame, BehaviorModel's statistics).
//
//   BehaviorNet net(options.network);
//   auto [mu, logstd] = net->encode(x.slice(1, 0, 50));      // x: [B, 51, 51]
//   torch::Tensor xhat = net->decode(mu, x.select(1, 0), 50); // [B, 50, 51]
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/rnn.h>

#include <utility>

#include "behavior/behavior_options.h"

namespace reenact::behavior {

class BehaviorNetImpl : public torch::nn::Module {
 public:
  explicit BehaviorNetImpl(const NetworkOptions& options);

  // poses: [B, T, pose_dim] -> {μ, log σ}: [B, latent_dim] each.
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& poses);
  // z: [B, latent_dim], start: [B, pose_dim] -> the next `steps` postures [B, steps, pose_dim].
  torch::Tensor decode(const torch::Tensor& z, const torch::Tensor& start, int steps);

  const NetworkOptions& options() const { return options_; }

 private:
  NetworkOptions options_;
  torch::nn::LSTM encoder_{nullptr};
  torch::nn::Linear mu_{nullptr}, logstd_{nullptr};
  torch::nn::LSTMCell decoder_{nullptr};
  torch::nn::Linear velocity_{nullptr};
};
TORCH_MODULE(BehaviorNet);

class PostureModelImpl : public torch::nn::Module {
 public:
  explicit PostureModelImpl(const NetworkOptions& options);
  // mu: [B, latent_dim], frame: [B] int64 in [0, seq_len) -> posture [B, pose_dim].
  torch::Tensor forward(const torch::Tensor& mu, const torch::Tensor& frame);

 private:
  NetworkOptions options_;
  torch::nn::Sequential latent_mlp_{nullptr}, frame_mlp_{nullptr};
  torch::nn::Linear head_{nullptr};
};
TORCH_MODULE(PostureModel);

// KL(N(μ, σ²) ‖ N(0, I)) per sample, summed over dimensions (nats): [B].
torch::Tensor kl_standard_normal(const torch::Tensor& mu, const torch::Tensor& logstd);

// The dual gradient-descent step on the Lagrange multiplier of the budget constraint (Eq. 4–5):
// γ_KL <- max(0, γ_KL - η (I_KL - KL)); KL above the budget raises γ_KL.
double dual_step(double gamma_kl, double kl_nats, double budget_nats, double dual_lr);

}  // namespace reenact::behavior
