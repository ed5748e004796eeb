// dropout(elu(h)) of the residual blocks while training, fused into one pass forward and one
// backward. ATen's dropout draws its mask with bernoulli_ (a tenth of a 256² training step on 2
// cores, `appearance_bench --profile`) and keeps it as a float tensor of the activation's size;
// here the mask is a counter-based hash of (seed, element index), so backward recomputes it
// instead of storing it, and backward needs only the output (which the next convolution keeps
// anyway). Same value and gradient as F::dropout(F::elu(h), p) for the same mask. The seed comes
// from torch's global CPU generator: torch::manual_seed makes a run repeat exactly.
//
//   h = elu_dropout(h, 0.05);  // training only: in eval the block calls F::elu
#pragma once

#include <torch/types.h>

#include <cstdint>

namespace reenact::appearance::detail {

// Float32, contiguous or channels-last contiguous, 0 < p < 1 on the fast path; anything else falls back to ATen's ops.
torch::Tensor elu_dropout(const torch::Tensor& h, double p);

// Whether element `index` survives under `seed` at rate p: the fused op's mask, for tests.
bool elu_dropout_keeps(uint64_t seed, uint64_t index, double p);

}  // namespace reenact::appearance::detail
