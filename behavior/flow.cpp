#include "behavior/flow.h"

#include <torch/nn/init.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>

#include <cmath>
#include <string>

namespace reenact::behavior {

ActNormImpl::ActNormImpl(int dim) {
  loc_ = register_parameter("loc", torch::zeros({dim}));
  logscale_ = register_parameter("logscale", torch::zeros({dim}));
  initialized_ = register_buffer("initialized", torch::zeros({}, torch::kBool));
}

std::pair<torch::Tensor, torch::Tensor> ActNormImpl::forward(const torch::Tensor& x) {
  if (is_training() && !initialized()) {
    // Data-dependent init (Glow): the first batch comes out with zero mean and unit variance.
    torch::NoGradGuard no_grad;
    TORCH_CHECK(x.size(0) >= 2, "ActNorm initialises from a batch of at least 2 samples");
    loc_.copy_(-x.mean(0));
    logscale_.copy_(-torch::log(x.std(0) + 1e-6));
    initialized_.fill_(true);
  }
  const torch::Tensor y = (x + loc_) * torch::exp(logscale_);
  return {y, logscale_.sum().expand({x.size(0)})};
}

torch::Tensor ActNormImpl::inverse(const torch::Tensor& y) { return y * torch::exp(-logscale_) - loc_; }

AffineCouplingImpl::AffineCouplingImpl(int cond_dim, int out_dim, int hidden, int hidden_layers) : out_dim_(out_dim) {
  torch::nn::Sequential net;
  int in = cond_dim;
  for (int i = 0; i < hidden_layers; ++i) {
    net->push_back(torch::nn::Linear(in, hidden));
    net->push_back(torch::nn::LeakyReLU());
    in = hidden;
  }
  torch::nn::Linear last(in, 2 * out_dim);
  torch::nn::init::zeros_(last->weight);  // a fresh coupling is the identity
  torch::nn::init::zeros_(last->bias);
  net->push_back(last);
  net_ = register_module("net", net);
}

std::pair<torch::Tensor, torch::Tensor> AffineCouplingImpl::scale_shift(const torch::Tensor& cond) {
  const torch::Tensor st = net_->forward(cond);
  return {torch::tanh(st.narrow(1, 0, out_dim_)), st.narrow(1, out_dim_, out_dim_)};
}

std::pair<torch::Tensor, torch::Tensor> AffineCouplingImpl::forward(const torch::Tensor& cond, const torch::Tensor& x) {
  auto [s, t] = scale_shift(cond);
  return {x * torch::exp(s) + t, s.sum(1)};
}

torch::Tensor AffineCouplingImpl::inverse(const torch::Tensor& cond, const torch::Tensor& y) {
  auto [s, t] = scale_shift(cond);
  return (y - t) * torch::exp(-s);
}

FlowImpl::FlowImpl(int dim, const FlowOptions& options) : dim_(dim), half_(dim / 2) {
  options.validate();
  TORCH_CHECK(dim >= 2 && dim % 2 == 0, "flow dimension must be even, got ", dim);
  // The permutations are buffers: drawn once from the seed, then loaded with the weights.
  torch::Generator gen = at::detail::createCPUGenerator(options.seed);
  for (int b = 0; b < options.blocks; ++b) {
    const std::string n = std::to_string(b);
    norms_.push_back(register_module("norm" + n, ActNorm(dim)));
    first_.push_back(register_module("couple_a" + n, AffineCoupling(half_, dim - half_, options.hidden, options.hidden_layers)));
    second_.push_back(register_module("couple_b" + n, AffineCoupling(dim - half_, half_, options.hidden, options.hidden_layers)));
    const torch::Tensor perm = torch::randperm(dim, gen, torch::kLong);
    perms_.push_back(register_buffer("perm" + n, perm));
    inverse_perms_.push_back(register_buffer("inverse_perm" + n, torch::argsort(perm)));
  }
}

std::pair<torch::Tensor, torch::Tensor> FlowImpl::forward(const torch::Tensor& z) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == dim_, "flow: z must be [B, ", dim_, "], got ", z.sizes());
  torch::Tensor x = z;
  torch::Tensor logdet = torch::zeros({z.size(0)}, z.options());
  for (size_t b = 0; b < norms_.size(); ++b) {
    auto [y, ld] = norms_[b]->forward(x);
    logdet = logdet + ld;
    torch::Tensor xa = y.narrow(1, 0, half_), xb = y.narrow(1, half_, dim_ - half_);
    auto [yb, ld_b] = first_[b]->forward(xa, xb);
    auto [ya, ld_a] = second_[b]->forward(yb, xa);
    logdet = logdet + ld_b + ld_a;
    x = torch::cat({ya, yb}, 1).index_select(1, perms_[b]);
  }
  return {x, logdet};
}

torch::Tensor FlowImpl::inverse(const torch::Tensor& u) {
  TORCH_CHECK(u.dim() == 2 && u.size(1) == dim_, "flow inverse: u must be [B, ", dim_, "], got ", u.sizes());
  torch::Tensor x = u;
  for (size_t i = norms_.size(); i-- > 0;) {
    const torch::Tensor y = x.index_select(1, inverse_perms_[i]);
    const torch::Tensor ya = y.narrow(1, 0, half_), yb = y.narrow(1, half_, dim_ - half_);
    const torch::Tensor xa = second_[i]->inverse(yb, ya);
    const torch::Tensor xb = first_[i]->inverse(xa, yb);
    x = norms_[i]->inverse(torch::cat({xa, xb}, 1));
  }
  return x;
}

torch::Tensor FlowImpl::log_prob(const torch::Tensor& z) {
  auto [u, logdet] = forward(z);
  return -0.5 * (u * u).sum(1) - 0.5 * dim_ * std::log(2.0 * M_PI) + logdet;
}

torch::Tensor flow_loss(Flow& flow, const torch::Tensor& z) {
  auto [u, logdet] = flow->forward(z);
  return 0.5 * (u * u).sum(1).mean() - logdet.mean();
}

}  // namespace reenact::behavior
