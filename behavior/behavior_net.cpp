#include "behavior/behavior_net.h"

#include <ATen/core/ivalue.h>
#include <torch/autograd.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/modules/activation.h>

#include <algorithm>

namespace reenact::behavior {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;

// The recurrent weight's gradient Σ_k dgates_kᵀ h_k, formed from blocks of 10 steps (640-row
// GEMMs; the blocks stay under the 32 MB mmap threshold) instead of autograd's one 64-row GEMM
// per step plus 49 out-of-place additions of a 16 MB gradient (latent 1024).
struct DeferredWeightGrad : torch::CustomClassHolder {
  std::vector<Tensor> h, g;
  Tensor dw;
  void flush() {
    if (h.empty()) return;
    const Tensor G = torch::cat(g), H = torch::cat(h);
    dw = dw.defined() ? dw.addmm_(G.t(), H) : G.t().mm(H);
    h.clear(), g.clear();
  }
};

// h wᵀ for step `step` of an unrolled recurrence; step 0's backward, which autograd runs last
// (every later step depends on it), returns w's whole gradient, the other steps none.
struct RecurrentMm : torch::autograd::Function<RecurrentMm> {
  static Tensor forward(AutogradContext* ctx, const Tensor& h, const Tensor& w, const Tensor& wt,
                        c10::intrusive_ptr<DeferredWeightGrad> acc, int64_t step) {
    ctx->save_for_backward({h, w});
    ctx->saved_data["acc"] = c10::IValue::make_capsule(std::move(acc));
    ctx->saved_data["step"] = step;
    return h.mm(wt);
  }
  static torch::autograd::variable_list backward(AutogradContext* ctx, torch::autograd::variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const Tensor g = grad[0].contiguous();
    Tensor dh = ctx->needs_input_grad(0) ? g.mm(saved[1]) : Tensor(), dw;
    if (ctx->needs_input_grad(1)) {
      auto acc = c10::static_intrusive_pointer_cast<DeferredWeightGrad>(ctx->saved_data["acc"].toCapsule());
      acc->h.push_back(saved[0]), acc->g.push_back(g);
      const bool last = ctx->saved_data["step"].toInt() == 0;
      if (acc->h.size() == 10 || last) acc->flush();
      if (last) dw = std::move(acc->dw);
    }
    return {dh, dw, Tensor(), Tensor(), Tensor()};
  }
};

// The recurrent product h_k W_hhᵀ of one unroll. Without autograd a single row (transfer,
// sampling) is a matrix-vector product: 5x faster here than a 1-row GEMM.
struct Recurrence {
  Tensor w, wt;
  c10::intrusive_ptr<DeferredWeightGrad> acc;
  explicit Recurrence(const Tensor& weight) : w(weight) {}
  Tensor operator()(const Tensor& h, int64_t step) {
    const bool grad = torch::GradMode::is_enabled() && w.requires_grad();
    if (!grad && h.size(0) == 1) return torch::mv(w, h[0]).unsqueeze(0);
    if (!wt.defined()) wt = w.detach().t().contiguous();
    if (!grad) return h.mm(wt);
    if (!acc) acc = c10::make_intrusive<DeferredWeightGrad>();
    return RecurrentMm::apply(h, w, wt, acc, step);
  }
};

// x wᵀ + b; one row without autograd as a matrix-vector product.
Tensor affine(const Tensor& x, const Tensor& w, const Tensor& b) {
  if (x.size(0) == 1 && !torch::GradMode::is_enabled()) return torch::addmv(b, w, x[0]).unsqueeze(0);
  return torch::addmm(b, x, w.t());
}

// torch's LSTM cell on precomputed gates (order i, f, g, o): {h', c'}.
std::pair<Tensor, Tensor> lstm_cell(const Tensor& gates, const Tensor& c) {
  const auto ch = gates.chunk(4, 1);
  const Tensor c2 = torch::sigmoid(ch[1]) * c + torch::sigmoid(ch[0]) * torch::tanh(ch[2]);
  return {torch::sigmoid(ch[3]) * torch::tanh(c2), c2};
}

}  // namespace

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
  // encoder_'s own computation (torch::nn::LSTM), unrolled here so the recurrent weight's
  // gradient is formed once (RecurrentMm); its parameters are all_weights() = {w_ih, w_hh, b_ih, b_hh}.
  const std::vector<torch::Tensor> p = encoder_->all_weights();
  const torch::Tensor b = p[2] + p[3];
  Recurrence rec(p[1]);
  const int64_t B = poses.size(0), T = poses.size(1), P = poses.size(2), D = options_.latent_dim;
  torch::Tensor h = torch::zeros({B, D}, poses.options()), c = torch::zeros({B, D}, poses.options());
  for (int64_t t0 = 0; t0 < T; t0 += 10) {  // input projections of 10 steps per GEMM
    const int64_t n = std::min<int64_t>(10, T - t0);
    const torch::Tensor x = poses.narrow(1, t0, n).transpose(0, 1).reshape({n * B, P});
    const std::vector<torch::Tensor> pre = torch::addmm(b, x, p[0].t()).view({n, B, 4 * D}).unbind(0);
    for (int64_t k = 0; k < n; ++k) std::tie(h, c) = lstm_cell(pre[k] + rec(h, t0 + k), c);
  }
  return {affine(h, mu_->weight, mu_->bias), affine(h, logstd_->weight, logstd_->bias)};
}

torch::Tensor BehaviorNetImpl::decode(const torch::Tensor& z, const torch::Tensor& start, int steps) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == options_.latent_dim, "decode: z must be [B, ", options_.latent_dim,
              "], got ", z.sizes());
  TORCH_CHECK(start.dim() == 2 && start.size(0) == z.size(0) && start.size(1) == options_.pose_dim,
              "decode: start must be [B, ", options_.pose_dim, "], got ", start.sizes());
  // decoder_'s LSTMCell, unrolled as in encode().
  const torch::Tensor b = decoder_->bias_ih + decoder_->bias_hh;
  Recurrence rec(decoder_->weight_hh);
  torch::Tensor h = z, c = z, x = start;
  std::vector<torch::Tensor> out;
  out.reserve(steps);
  for (int k = 0; k < steps; ++k) {
    std::tie(h, c) = lstm_cell(affine(x, decoder_->weight_ih, b) + rec(h, k), c);
    x = x + affine(h, velocity_->weight, velocity_->bias);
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
