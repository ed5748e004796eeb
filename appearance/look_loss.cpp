#include "appearance/look_loss.h"

#include <torch/torch.h>

namespace reenact::appearance {

PartColours part_colours(const torch::Tensor& rgb, const torch::Tensor& weights, double min_pixels) {
  const torch::Tensor w = weights.unsqueeze(2);             // [B, C, 1, S, S]
  const torch::Tensor x = rgb.unsqueeze(1);                 // [B, 1, 3, S, S]
  const torch::Tensor total = w.sum({3, 4});                // [B, C, 1]
  const torch::Tensor n = total.clamp_min(1e-6);
  const torch::Tensor mean = (w * x).sum({3, 4}) / n;       // [B, C, 3]
  const torch::Tensor var = (w * (x - mean.unsqueeze(-1).unsqueeze(-1)).square()).sum({3, 4}) / n;
  // sqrt has an infinite slope at 0 (a flat-coloured part): keep the gradient finite.
  const torch::Tensor sd = (var + 1e-6).sqrt();
  return {torch::cat({mean, sd}, 2), (total.squeeze(2) >= min_pixels).to(torch::kFloat)};
}

torch::Tensor look_loss(const torch::Tensor& render, const torch::Tensor& render_parts, const torch::Tensor& appearance,
                        const torch::Tensor& appearance_parts, double min_pixels) {
  const PartColours r = part_colours(render, render_parts, min_pixels);
  PartColours a;
  {
    torch::NoGradGuard no_grad;
    a = part_colours(appearance, appearance_parts, min_pixels);
  }
  const torch::Tensor valid = r.valid * a.valid;                       // [B, C]
  const torch::Tensor per_part = (r.stats - a.stats).abs().mean(2);    // [B, C]
  return (per_part * valid).sum(1) / valid.sum(1).clamp_min(1);
}

}  // namespace reenact::appearance
