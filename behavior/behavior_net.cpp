#include "behavior/behavior_net.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/modules/activation.h>

#include <algorithm>

namespace reenact::behavior {

BehaviorNetImpl::BehaviorNetImpl(const NetworkOptions& options) : options_(options) {
  options_.validate();
  const int d = options_.latent_dim;
  encoder_ = register_module("encoder", torch::nn::LSTM(torch::nn::LSTMOptions(options_.pose_dim, d).batch_first(true)));
  mu_ = register_module("mu", torch::nn::Linear(d, d));
  logstd_ = register_module("logstd", torch::nn::Linear(d, d));
  decoder_ = register_module("decoder", torch::nn::LSTMCell(options_.pose_dim, d));
  velocity_ = register_module("velocity", torch::nn::Linear(d, options_.pose_dim));
}

std::pair<torch::Tensor, torch::Tensor> BehaviorNetImpl::encode(const torch::Tensor& poses) {
  TORCH_CHECK(poses.dim() == 3 && poses.size(2) == options_.pose_dim, "encode: poses must be [B, T, ",
              options_.pose_dim, "], got ", poses.sizes());
  auto out = encoder_->forward(poses);
  const torch::Tensor h = std::get<0>(std::get<1>(out)).select(0, 0);  // h_n: [1, B, D] -> [B, D]
  return {mu_->forward(h), logstd_->forward(h)};
}

torch::Tensor BehaviorNetImpl::decode(const torch::Tensor& z, const torch::Tensor& start, int steps) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == options_.latent_dim, "decode: z must be [B, ", options_.latent_dim,
              "], got ", z.sizes());
  TORCH_CHECK(start.dim() == 2 && start.size(0) == z.size(0) && start.size(1) == options_.pose_dim,
              "decode: start must be [B, ", options_.pose_dim, "], got ", start.sizes());
  torch::Tensor h = z, c = z, x = start;
  std::vector<torch::Tensor> out;
  out.reserve(steps);
  for (int k = 0; k < steps; ++k) {
    std::tie(h, c) = decoder_->forward(x, std::make_tuple(h, c));
    x = x + velocity_->forward(h);
    out.push_back(x);
  }
  return torch::stack(out, 1);
}

PostureModelImpl::PostureModelImpl(const NetworkOptions& options) : options_(options) {
  options_.validate();
  torch::nn::Sequential latent;
  int in = options_.latent_dim;
  for (int w : options_.posture_hidden) {
    latent->push_back(torch::nn::Linear(in, w));
    latent->push_back(torch::nn::ReLU());
    in = w;
  }
  latent_mlp_ = register_module("latent_mlp", latent);
  torch::nn::Sequential frame;
  frame->push_back(torch::nn::Linear(options_.seq_len, options_.posture_frame_embed));
  frame->push_back(torch::nn::ReLU());
  frame_mlp_ = register_module("frame_mlp", frame);
  head_ = register_module("head", torch::nn::Linear(in + options_.posture_frame_embed, options_.pose_dim));
}

torch::Tensor PostureModelImpl::forward(const torch::Tensor& mu, const torch::Tensor& frame) {
  TORCH_CHECK(mu.dim() == 2 && mu.size(1) == options_.latent_dim, "posture model: mu must be [B, ",
              options_.latent_dim, "], got ", mu.sizes());
  TORCH_CHECK(frame.dim() == 1 && frame.size(0) == mu.size(0), "posture model: frame must be [B], got ", frame.sizes());
  const torch::Tensor onehot = torch::one_hot(frame, options_.seq_len).to(mu.scalar_type());
  return head_->forward(torch::cat({latent_mlp_->forward(mu), frame_mlp_->forward(onehot)}, 1));
}

torch::Tensor kl_standard_normal(const torch::Tensor& mu, const torch::Tensor& logstd) {
  return (-logstd + 0.5 * (torch::exp(2.0 * logstd) + mu * mu) - 0.5).sum(1);
}

double dual_step(double gamma_kl, double kl_nats, double budget_nats, double dual_lr) {
  return std::max(0.0, gamma_kl - dual_lr * (budget_nats - kl_nats));
}

}  // namespace reenact::behavior
