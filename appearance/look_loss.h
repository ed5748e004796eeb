// The look term: a loss for renders that have no ground truth — one person's appearance code
// decoded with *another* person's stickman. With few people the decoder can tell them apart by
// their stickmen and keep each look in its weights, so that the appearance code carries nothing and
// identity swaps wear the pose person's clothes (README, "Identity swaps"). Same-person pairs
// cannot show that; a swapped render can, if the loss compares it with the look it was asked for:
// per stickman channel (right limbs, left limbs, torso, [head]) the mean and the standard
// deviation of RGB under that channel's strokes, in the render (under the partner's stickman) and
// in the appearance image (under its own stickman, inside its person mask). Pose-free by
// construction: only statistics pooled over a body part are compared, never pixels.
//
//   torch::Tensor l = look_loss(render01, partner_stickman, appearance01, appearance_stickman * mask);
#pragma once

#include <torch/types.h>

namespace reenact::appearance {

struct PartColours {
  torch::Tensor stats;  // [B, C, 6]: mean R, G, B, then standard deviation R, G, B
  torch::Tensor valid;  // [B, C] float: 1 where the part covers at least min_pixels of weight
};

// rgb: [B, 3, S, S] in [0, 1]; weights: [B, C, S, S] in [0, 1] (one soft mask per part).
PartColours part_colours(const torch::Tensor& rgb, const torch::Tensor& weights, double min_pixels = 16);

// [B]: mean |stats(render) - stats(appearance)| over the parts valid in both (0 where none is).
// Gradients reach `render` only: the appearance side is the target.
torch::Tensor look_loss(const torch::Tensor& render, const torch::Tensor& render_parts, const torch::Tensor& appearance,
                        const torch::Tensor& appearance_parts, double min_pixels = 16);

}  // namespace reenact::appearance
