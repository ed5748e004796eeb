// The variational U-Net (Esser, Sutter, Ommer, CVPR 2018) as the paper's official code builds it,
// every size from NetworkOptions:
//   shape encoder     stickman [B, Cs, R, R] (+ the appearance's part warp, [B, 4, R, R], with
//                     network.warp_appearance) -> features at every scale (the U-Net's skips)
//   appearance encoder appearance image + its stickman [B, 3 + Cs, R, R] -> features; at the
//                     latent_scales coarsest scales a Gaussian posterior q(z_k | appearance):
//                     mean and log sigma, [B, C_k, r_k, r_k] each (log sigma unconstrained — the
//                     official sigmoid kept sigma >= 1)
//   decoder           from the coarsest scale up: residual blocks fed the shape skip of their
//                     scale and, at the latent scales, a sample of z_k; subpixel upsampling;
//                     out: RGB in [-1, 1] and an alpha logit [B, 3 (+1), R, R]
// Residual blocks: ELU, 3x3 convolutions, dropout in training, the skip added through a 1x1
// convolution (VUNet's gated-free "nin" skip). With appearance_branch = false the appearance
// encoder is absent and the decoder gets no z: the plain stickman -> image U-Net baseline.
//
// KeypointRegressor: the adversary that reads the 17 joints from the appearance means; the
// renderer is trained to make it fail (appearance/trainer.h), so the code carries no pose.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <vector>

#include "appearance/appearance_options.h"

namespace reenact::appearance {

class ResBlockImpl : public torch::nn::Module {
 public:
  ResBlockImpl(int64_t channels, int64_t skip_channels, double dropout);
  // x: [B, C, H, W]; skip: [B, Cskip, H, W] or undefined when skip_channels = 0
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& skip = {});

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, nin_{nullptr};
  double dropout_;
};
TORCH_MODULE(ResBlock);

// A pyramid of residual blocks with stride-2 downsampling; returns the features of every scale.
class EncoderImpl : public torch::nn::Module {
 public:
  EncoderImpl(int64_t in_channels, const NetworkOptions& options);
  // x: [B, in, R, R] -> scales() tensors, [B, C_i, R / 2^i, R / 2^i]
  std::vector<torch::Tensor> forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d stem_{nullptr};
  std::vector<std::vector<ResBlock>> blocks_;  // [scale][block]
  std::vector<torch::nn::Conv2d> downs_;       // scale i -> i + 1, stride 2
};
TORCH_MODULE(Encoder);

struct Posterior {
  std::vector<torch::Tensor> mean, log_sigma;  // coarsest first: [B, C_k, r_k, r_k]
  std::vector<torch::Tensor> sample(bool stochastic) const;  // mean + sigma * eps, or the mean
  std::vector<torch::Tensor> sample(const std::vector<torch::Tensor>& eps) const;  // mean + sigma * the given eps
  torch::Tensor kl() const;                                  // [B] nats, KL to N(0, I), summed
};

class VUNetImpl : public torch::nn::Module {
 public:
  explicit VUNetImpl(const AppearanceOptions& options);
  const AppearanceOptions& options() const { return options_; }
  int64_t channels_at(int scale) const;  // scale 0 = full resolution

  // appearance: [B, 3, R, R] in [-1, 1]; its stickman [B, Cs, R, R] in [0, 1]
  Posterior encode(const torch::Tensor& appearance, const torch::Tensor& appearance_stickman);
  // encode() in two halves: the appearance encoder's features at the latent scales (coarsest
  // first, NCHW), and the posterior heads on them. A trainer with the encoder frozen computes the
  // first once per frame and trains the heads on the stored features (appearance/trainer.cpp).
  std::vector<torch::Tensor> appearance_features(const torch::Tensor& appearance, const torch::Tensor& appearance_stickman);
  Posterior posterior(const std::vector<torch::Tensor>& features);
  // shape: the target's stickman [B, Cs, R, R], followed with network.warp_appearance by the
  // appearance's part warp onto it (shape_input below); z: Posterior sample (coarsest first;
  // ignored without the branch) -> [B, 3 (+1), R, R]: RGB in [-1, 1] (tanh), alpha logit
  torch::Tensor decode(const torch::Tensor& shape, const std::vector<torch::Tensor>& z);

  // Activations in channels-last (NHWC) order inside encode and decode; their inputs and outputs
  // stay NCHW. The same numbers up to rounding; what the trainer picks (channels_last_for_training).
  void set_channels_last(bool on) { channels_last_ = on; }
  bool channels_last() const { return channels_last_; }

 private:
  AppearanceOptions options_;
  bool channels_last_ = false;
  Encoder shape_{nullptr}, appearance_{nullptr};
  std::vector<torch::nn::Conv2d> heads_;    // per latent scale (coarsest first): 1x1 C -> 2C (mean, log sigma)
  std::vector<torch::nn::Conv2d> dec_in_;   // per latent scale: 1x1 conv from [x, z] to C
  std::vector<std::vector<ResBlock>> dec_blocks_;  // [scale][block], fed the shape skip
  std::vector<torch::nn::Conv2d> ups_;      // [scale - 1]: conv C_i -> 4 C_{i-1}, then pixel shuffle
  torch::nn::Conv2d out_{nullptr};
};
TORCH_MODULE(VUNet);

class KeypointRegressorImpl : public torch::nn::Module {
 public:
  KeypointRegressorImpl(const VUNetImpl& net, int64_t hidden = 256);
  // means: Posterior::mean -> [B, 34] joints in crop coordinates scaled to [-1, 1]
  torch::Tensor forward(const std::vector<torch::Tensor>& means);

 private:
  torch::nn::Sequential mlp_{nullptr};
};
TORCH_MODULE(KeypointRegressor);

// training.memory_format resolved on this CPU: "auto" is channels-last where the CPU has AVX-512
// (oneDNN's float32 convolutions then take NHWC without a reorder per layer: a 256² step in 0.82x
// the time on a Sapphire Rapids Xeon, README "Benchmarks"), NCHW elsewhere.
bool channels_last_for_training(const TrainingOptions& training);

// Inference in bfloat16, the Renderer's fast path on CPUs with native bf16 dot products: a copy of
// `net` with every weight in bf16 and NHWC order (eval mode), and decode() on it with float32 inputs
// and output. NHWC lets oneDNN run every layer without a reorder (NCHW bf16 is ~1.4x slower), and
// bf16 activations halve the memory traffic of the elementwise layers, where much of a render goes.
VUNet bf16_copy(VUNetImpl& net);
torch::Tensor decode_bf16(VUNetImpl& bf16_net, const torch::Tensor& shape, const std::vector<torch::Tensor>& z);

}  // namespace reenact::appearance
