#include "appearance/vunet.h"

#include <torch/torch.h>

#include <string>

#include "appearance/detail/elu_dropout.h"

namespace reenact::appearance {
namespace {

namespace F = torch::nn::functional;

torch::nn::Conv2d conv(int64_t in, int64_t out, int64_t k, int64_t stride = 1) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2));
}

int64_t channels(const NetworkOptions& o, int scale) {
  int64_t c = o.base_channels;
  for (int i = 0; i < scale; ++i) c = std::min<int64_t>(c * 2, o.max_channels);
  return c;
}

}  // namespace

ResBlockImpl::ResBlockImpl(int64_t c, int64_t skip_channels, double dropout) : dropout_(dropout) {
  conv1_ = register_module("conv1", conv(c, c, 3));
  conv2_ = register_module("conv2", conv(c, c, 3));
  if (skip_channels > 0) nin_ = register_module("nin", conv(skip_channels, c, 1));
}

torch::Tensor ResBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& skip) {
  torch::Tensor h = conv1_(F::elu(x));
  if (!nin_.is_empty()) {
    TORCH_CHECK(skip.defined() && skip.size(2) == x.size(2), "ResBlock: skip of the block's size required");
    h = h + nin_(F::elu(skip));
  }
  // Training: ELU and dropout in one fused pass (detail/elu_dropout.h), not ATen's bernoulli_ mask.
  h = dropout_ > 0 && is_training() ? detail::elu_dropout(h, dropout_) : F::elu(h);
  return x + conv2_(h);
}

EncoderImpl::EncoderImpl(int64_t in_channels, const NetworkOptions& o) {
  const int n = o.scales();
  stem_ = register_module("stem", conv(in_channels, channels(o, 0), 3));
  blocks_.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int b = 0; b < o.blocks_per_scale; ++b)
      blocks_[i].push_back(register_module("block" + std::to_string(i) + "_" + std::to_string(b),
                                           ResBlock(channels(o, i), 0, o.dropout)));
    if (i + 1 < n)
      downs_.push_back(register_module("down" + std::to_string(i), conv(channels(o, i), channels(o, i + 1), 3, 2)));
  }
}

std::vector<torch::Tensor> EncoderImpl::forward(const torch::Tensor& x) {
  std::vector<torch::Tensor> out;
  torch::Tensor h = stem_(x);
  for (size_t i = 0; i < blocks_.size(); ++i) {
    for (ResBlock& b : blocks_[i]) h = b(h);
    out.push_back(h);
    if (i < downs_.size()) h = downs_[i](F::elu(h));
  }
  return out;
}

std::vector<torch::Tensor> Posterior::sample(bool stochastic) const {
  std::vector<torch::Tensor> z;
  for (size_t k = 0; k < mean.size(); ++k)
    z.push_back(stochastic ? mean[k] + log_sigma[k].exp() * torch::randn_like(mean[k]) : mean[k]);
  return z;
}

std::vector<torch::Tensor> Posterior::sample(const std::vector<torch::Tensor>& eps) const {
  std::vector<torch::Tensor> z;
  for (size_t k = 0; k < mean.size(); ++k) z.push_back(mean[k] + log_sigma[k].exp() * eps.at(k));
  return z;
}

torch::Tensor Posterior::kl() const {
  torch::Tensor total;
  for (size_t k = 0; k < mean.size(); ++k) {
    // KL(N(m, s^2) || N(0, 1)) = (m^2 + s^2 - 1) / 2 - log s, summed over every dimension
    const torch::Tensor term = (0.5 * (mean[k].pow(2) + (2 * log_sigma[k]).exp() - 1) - log_sigma[k]).flatten(1).sum(1);
    total = total.defined() ? total + term : term;
  }
  return total;
}

VUNetImpl::VUNetImpl(const AppearanceOptions& options) : options_(options) {
  options_.validate();
  const NetworkOptions& o = options_.network;
  const int n = o.scales(), cs = options_.stickman.channels;
  shape_ = register_module("shape", Encoder(o.shape_channels(options_.stickman), o));
  if (o.appearance_branch) {
    appearance_ = register_module("appearance", Encoder(3 + cs, o));
    for (int k = 0; k < o.latent_scales; ++k) {
      const int64_t c = channels(o, n - 1 - k);
      heads_.push_back(register_module("head" + std::to_string(k), conv(c, 2 * c, 1)));
      dec_in_.push_back(register_module("dec_in" + std::to_string(k), conv(2 * c, c, 1)));
    }
  }
  dec_blocks_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int64_t c = channels(o, i);
    for (int b = 0; b < o.blocks_per_scale; ++b)
      dec_blocks_[i].push_back(
          register_module("dec" + std::to_string(i) + "_" + std::to_string(b), ResBlock(c, c, o.dropout)));
    if (i > 0) ups_.push_back(register_module("up" + std::to_string(i), conv(c, 4 * channels(o, i - 1), 3)));
  }
  out_ = register_module("out", conv(channels(o, 0), o.alpha ? 4 : 3, 3));
}

int64_t VUNetImpl::channels_at(int scale) const { return channels(options_.network, scale); }

Posterior VUNetImpl::encode(const torch::Tensor& appearance, const torch::Tensor& appearance_stickman) {
  if (appearance_.is_empty()) return {};
  return posterior(appearance_features(appearance, appearance_stickman));
}

std::vector<torch::Tensor> VUNetImpl::appearance_features(const torch::Tensor& appearance,
                                                          const torch::Tensor& appearance_stickman) {
  std::vector<torch::Tensor> f;
  if (appearance_.is_empty()) return f;
  const int64_t R = options_.network.resolution;
  TORCH_CHECK(appearance.dim() == 4 && appearance.size(1) == 3 && appearance.size(2) == R && appearance.size(3) == R,
              "VUNet::encode: appearance must be [B, 3, ", R, ", ", R, "], got ", appearance.sizes());
  torch::Tensor in = torch::cat({appearance, appearance_stickman}, 1);
  if (channels_last_) in = in.contiguous(torch::MemoryFormat::ChannelsLast);
  const std::vector<torch::Tensor> h = appearance_(in);
  const int n = static_cast<int>(h.size());
  for (size_t k = 0; k < heads_.size(); ++k) f.push_back(h[n - 1 - k].contiguous());  // small; NCHW
  return f;
}

Posterior VUNetImpl::posterior(const std::vector<torch::Tensor>& features) {
  Posterior q;
  TORCH_CHECK(features.size() == heads_.size(), "VUNet::posterior: ", heads_.size(), " feature maps expected, got ",
              features.size());
  for (size_t k = 0; k < heads_.size(); ++k) {
    const torch::Tensor h = channels_last_ ? features[k].contiguous(torch::MemoryFormat::ChannelsLast) : features[k];
    std::vector<torch::Tensor> ms = heads_[k](F::elu(h)).chunk(2, 1);
    if (channels_last_) ms = {ms[0].contiguous(), ms[1].contiguous()};  // NCHW for the rest of the trainer
    q.mean.push_back(ms[0]);
    q.log_sigma.push_back(ms[1]);
  }
  return q;
}

torch::Tensor VUNetImpl::decode(const torch::Tensor& shape, const std::vector<torch::Tensor>& z) {
  const int64_t R = options_.network.resolution, cs = options_.network.shape_channels(options_.stickman);
  TORCH_CHECK(shape.dim() == 4 && shape.size(1) == cs && shape.size(2) == R && shape.size(3) == R,
              "VUNet::decode: the shape input must be [B, ", cs, ", ", R, ", ", R, "], got ", shape.sizes());
  TORCH_CHECK(appearance_.is_empty() || z.size() == heads_.size(), "VUNet::decode: ", heads_.size(),
              " latent tensors expected, got ", z.size());
  const std::vector<torch::Tensor> skips =
      shape_(channels_last_ ? shape.contiguous(torch::MemoryFormat::ChannelsLast) : shape);
  const int n = static_cast<int>(skips.size());
  torch::Tensor x = skips[n - 1];
  for (int i = n - 1; i >= 0; --i) {
    const int k = n - 1 - i;  // latent index at this scale
    if (!appearance_.is_empty() && k < static_cast<int>(dec_in_.size())) x = dec_in_[k](torch::cat({x, z[k]}, 1));
    for (ResBlock& b : dec_blocks_[i]) x = b(x, skips[i]);
    if (i > 0) x = F::pixel_shuffle(ups_[i - 1](F::elu(x)), 2);
  }
  torch::Tensor y = out_(F::elu(x));
  // NHWC paths (decode_bf16, channels_last_): the 3-4 channel output leaves NHWC here, since tanh
  // on a channel slice of an NHWC tensor takes ATen's strided path (43 ms of a ~110 ms 256² bf16
  // render, scripts/bench/trace_ops.py; 0.6 ms on NCHW planes). The outputs are float32 NCHW.
  if (y.scalar_type() != torch::kFloat || !y.is_contiguous()) y = y.to(torch::kFloat).contiguous();
  torch::Tensor rgb = torch::tanh(y.narrow(1, 0, 3));
  return options_.network.alpha ? torch::cat({rgb, y.narrow(1, 3, 1)}, 1) : rgb;
}

bool channels_last_for_training(const TrainingOptions& training) {
  if (training.memory_format != "auto") return training.memory_format == "channels_last";
#if defined(__GNUC__) && defined(__x86_64__)
  return __builtin_cpu_supports("avx512f");
#else
  return false;
#endif
}

namespace {
torch::Tensor to_bf16_nhwc(const torch::Tensor& t) {
  torch::Tensor b = t.to(torch::kBFloat16);
  return b.dim() == 4 ? b.contiguous(at::MemoryFormat::ChannelsLast) : b.contiguous();
}
}  // namespace

VUNet bf16_copy(VUNetImpl& net) {
  VUNet copy(net.options());
  copy->eval();
  torch::NoGradGuard no_grad;
  const auto from = net.named_parameters(), from_buffers = net.named_buffers();
  for (auto& p : copy->named_parameters()) p.value().set_data(to_bf16_nhwc(from[p.key()]));
  for (auto& b : copy->named_buffers()) b.value().set_data(to_bf16_nhwc(from_buffers[b.key()]));
  return copy;
}

torch::Tensor decode_bf16(VUNetImpl& bf16_net, const torch::Tensor& shape, const std::vector<torch::Tensor>& z) {
  std::vector<torch::Tensor> zb;
  for (const torch::Tensor& t : z) zb.push_back(to_bf16_nhwc(t));
  return bf16_net.decode(to_bf16_nhwc(shape), zb).to(torch::kFloat).contiguous();
}

KeypointRegressorImpl::KeypointRegressorImpl(const VUNetImpl& net, int64_t hidden) {
  const NetworkOptions& o = net.options().network;
  int64_t in = 0;
  const int n = o.scales();
  for (int k = 0; k < o.latent_scales; ++k) {
    int64_t r = o.resolution;
    for (int i = 0; i < n - 1 - k; ++i) r /= 2;
    in += net.channels_at(n - 1 - k) * r * r;
  }
  mlp_ = register_module("mlp", torch::nn::Sequential(torch::nn::Linear(in, hidden), torch::nn::ELU(),
                                                      torch::nn::Linear(hidden, hidden), torch::nn::ELU(),
                                                      torch::nn::Linear(hidden, 34)));
}

torch::Tensor KeypointRegressorImpl::forward(const std::vector<torch::Tensor>& means) {
  std::vector<torch::Tensor> flat;
  for (const torch::Tensor& m : means) flat.push_back(m.flatten(1));
  return mlp_->forward(torch::cat(flat, 1));
}

}  // namespace reenact::appearance
