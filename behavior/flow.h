// Normalizing flow T_ξ between the behavior posterior and N(0, I) (paper §3.4, Eq. 6), trained
// after the cVAE on posterior samples z = μ + σ ε. Each of `blocks` blocks is
//   ActNorm (per-dimension affine, initialised from the first training batch to zero mean, unit
//   variance) -> affine coupling of half B given half A -> affine coupling of half A given half B ->
//   a fixed random permutation (drawn from flow.seed, stored with the weights).
// A coupling is y_b = x_b * exp(s(x_a)) + t(x_a), s = tanh(.) for stability; its s/t MLP ends in a
// zero-initialised layer so a fresh flow is the identity. The inverse is exact (closed form).
//
//   Flow flow(latent_dim, options.flow);
//   auto [u, logdet] = flow->forward(z);     // z: [B, D] -> u: [B, D], log|det J|: [B]
//   torch::Tensor z2 = flow->inverse(u);     // == z
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>

#include <utility>
#include <vector>

#include "behavior/behavior_options.h"

namespace reenact::behavior {

class ActNormImpl : public torch::nn::Module {
 public:
  explicit ActNormImpl(int dim);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x);  // -> y, logdet [B]
  torch::Tensor inverse(const torch::Tensor& y);
  bool initialized() const { return initialized_.item<bool>(); }

 private:
  torch::Tensor loc_, logscale_, initialized_;
};
TORCH_MODULE(ActNorm);

class AffineCouplingImpl : public torch::nn::Module {
 public:
  // Transforms the `dim - cond_dim` other dimensions given `cond_dim` ones.
  AffineCouplingImpl(int cond_dim, int out_dim, int hidden, int hidden_layers);
  // cond: [B, cond_dim], x: [B, out_dim] -> y, logdet [B]
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& cond, const torch::Tensor& x);
  torch::Tensor inverse(const torch::Tensor& cond, const torch::Tensor& y);

 private:
  std::pair<torch::Tensor, torch::Tensor> scale_shift(const torch::Tensor& cond);
  int out_dim_;
  torch::nn::Sequential net_{nullptr};
};
TORCH_MODULE(AffineCoupling);

class FlowImpl : public torch::nn::Module {
 public:
  FlowImpl(int dim, const FlowOptions& options);
  // z: [B, dim] -> u = T(z): [B, dim], log|det ∂T/∂z|: [B]
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& z);
  // u: [B, dim] -> z = T⁻¹(u)
  torch::Tensor inverse(const torch::Tensor& u);
  // log p(z) = log N(T(z); 0, I) + log|det J| per sample (nats): [B]
  torch::Tensor log_prob(const torch::Tensor& z);
  int dim() const { return dim_; }

 private:
  int dim_, half_;
  std::vector<ActNorm> norms_;
  std::vector<AffineCoupling> first_, second_;
  std::vector<torch::Tensor> perms_, inverse_perms_;
};
TORCH_MODULE(Flow);

// Eq. 6 as a loss: mean(½‖T(z)‖²) − mean(log|det J|) (the constant D/2·log 2π left out).
torch::Tensor flow_loss(Flow& flow, const torch::Tensor& z);

}  // namespace reenact::behavior
