// The fused ELU + dropout of the residual blocks (appearance/detail/elu_dropout.h) against ATen's
// ELU with the same mask: values, gradients, rate, independence and repeatability.
#include "appearance/detail/elu_dropout.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace F = torch::nn::functional;
using reenact::appearance::detail::elu_dropout;
using reenact::appearance::detail::elu_dropout_keeps;

namespace {
void expect_elu_times_mask(torch::MemoryFormat format) {
  torch::manual_seed(3);
  // Spans ELU's both branches, the exponent's clamp and odd sizes (vector tails, several threads' chunks).
  torch::Tensor h = (torch::randn({3, 7, 61, 59}) * 4).contiguous(format).requires_grad_(true);
  const double p = 0.2;
  torch::Tensor y = elu_dropout(h, p);
  torch::Tensor g = torch::randn_like(y);
  (y * g).sum().backward();
  torch::Tensor kept = (y != 0).to(torch::kFloat32);  // h has no exact zeros: y is 0 only where dropped
  const double rate = kept.mean().item<double>();
  EXPECT_NEAR(rate, 1 - p, 0.01);

  torch::Tensor h2 = h.detach().clone().requires_grad_(true);
  torch::Tensor ref = F::elu(h2) * kept / (1 - p);
  (ref * g).sum().backward();
  EXPECT_LT((y - ref).abs().max().item<double>(), 2e-6);
  EXPECT_LT((h.grad() - h2.grad()).abs().max().item<double>(), 2e-6);
  EXPECT_EQ(((h.grad() != 0) & (kept == 0)).sum().item<int64_t>(), 0) << "no gradient where dropped";
  EXPECT_TRUE(y.is_contiguous(format));
}
}  // namespace

TEST(EluDropout, ValueAndGradientAreAtensEluTimesTheMask) { expect_elu_times_mask(torch::MemoryFormat::Contiguous); }

TEST(EluDropout, ChannelsLastTensorsTakeTheFusedPathToo) { expect_elu_times_mask(torch::MemoryFormat::ChannelsLast); }

TEST(EluDropout, MasksAreFreshPerCallAndRepeatWithTheSeed) {
  torch::Tensor h = torch::rand({1 << 16}) + 0.1;  // positive: y != 0 exactly where kept
  torch::manual_seed(11);
  torch::Tensor a = elu_dropout(h, 0.5) != 0, b = elu_dropout(h, 0.5) != 0;
  torch::manual_seed(11);
  torch::Tensor a2 = elu_dropout(h, 0.5) != 0;
  EXPECT_TRUE(a.equal(a2));
  // Two calls agree on about half the elements, as independent fair coins do (σ ≈ 0.002).
  EXPECT_NEAR(a.eq(b).to(torch::kFloat32).mean().item<double>(), 0.5, 0.01);
  // Neighbouring elements are independent: P(both kept) ≈ 0.25.
  torch::Tensor both = a.slice(0, 1).logical_and(a.slice(0, 0, -1));
  EXPECT_NEAR(both.to(torch::kFloat32).mean().item<double>(), 0.25, 0.01);
}

TEST(EluDropout, TheMaskRateHoldsAcrossSeedsAndRates) {
  for (double p : {0.05, 0.3, 0.9}) {
    for (uint64_t seed : {0ULL, 1ULL, 0x9e3779b97f4a7c15ULL}) {
      int64_t kept = 0;
      const int64_t n = 200000;
      for (int64_t i = 0; i < n; ++i) kept += elu_dropout_keeps(seed, i, p);
      EXPECT_NEAR(static_cast<double>(kept) / n, 1 - p, 0.005) << "p " << p << " seed " << seed;
    }
  }
}

TEST(EluDropout, OtherTypesAndLayoutsFallBackToAtenAndStillDrop) {
  torch::manual_seed(5);
  torch::Tensor h = torch::rand({2, 4, 8, 8}, torch::kFloat64) + 0.1;
  torch::Tensor y = elu_dropout(h, 0.5);
  EXPECT_EQ(y.scalar_type(), torch::kFloat64);
  const double rate = (y != 0).to(torch::kFloat32).mean().item<double>();
  EXPECT_GT(rate, 0.3);
  EXPECT_LT(rate, 0.7);
  torch::Tensor strided = torch::rand({8, 8}).t() + 0.1;  // not contiguous
  torch::Tensor ys = elu_dropout(strided, 0.5);
  EXPECT_TRUE(((ys == 0) | (ys - 2 * strided).abs().lt(1e-6)).all().item<bool>());
}
