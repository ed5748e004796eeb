#include "appearance/detail/elu_dropout.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

namespace reenact::appearance::detail {
namespace {

// Plain loops that GCC vectorises; target_clones builds AVX-512 and AVX2 copies and picks one
// at load time (Debian's default target is baseline x86-64).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define REENACT_VECTOR_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define REENACT_VECTOR_CLONES
#endif

// A 32-bit integer hash (lowbias32, Wellons), twice: mixes the element index with both halves of
// the seed well enough that neighbouring elements and consecutive seeds give unrelated bits.
inline uint32_t mix(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

inline uint32_t draw(uint32_t seed_lo, uint32_t seed_hi, uint32_t index) {
  return mix(mix(index + seed_lo) ^ seed_hi);
}

// Dropped where the draw falls below p · 2^32.
uint32_t threshold(double p) {
  return static_cast<uint32_t>(std::min(std::ldexp(p, 32), 4294967295.0));
}

// e^x − 1 for x ≤ 0 (clamped at −87): 2^n · e^r with |r| ≤ ln2/2 and a degree-6 Taylor
// polynomial, absolute error below 2e-7 — written without library calls so that it vectorises.
inline float expm1_nonpositive(float x) {
  x = x < -87.f ? -87.f : x;
  const float n = (x * 1.44269504f + 12582912.f) - 12582912.f;  // round to nearest
  const float r = x - n * 0.693145751953125f - n * 1.428606765330187e-06f;
  float p = 1.f / 720;
  p = p * r + 1.f / 120;
  p = p * r + 1.f / 24;
  p = p * r + 1.f / 6;
  p = p * r + 0.5f;
  p = p * r + 1.f;
  p = p * r + 1.f;
  const int32_t bits = (static_cast<int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale - 1.f;
}

REENACT_VECTOR_CLONES
void forward_kernel(const float* h, float* y, int64_t begin, int64_t end, uint32_t seed_lo, uint32_t seed_hi,
                    uint32_t cut, float scale) {
  for (int64_t i = begin; i < end; ++i) {
    const float v = h[i];
    const float e = v > 0.f ? v : expm1_nonpositive(v < 0.f ? v : 0.f);
    const bool keep = draw(seed_lo, seed_hi, static_cast<uint32_t>(i)) >= cut;
    y[i] = keep ? e * scale : 0.f;
  }
}

// d/dh scale·elu(h) = scale where h > 0, else scale·(elu(h) + 1) = y + scale: the output is enough.
REENACT_VECTOR_CLONES
void backward_kernel(const float* g, const float* y, float* gin, int64_t begin, int64_t end, uint32_t seed_lo,
                     uint32_t seed_hi, uint32_t cut, float scale) {
  for (int64_t i = begin; i < end; ++i) {
    const bool keep = draw(seed_lo, seed_hi, static_cast<uint32_t>(i)) >= cut;
    const float d = y[i] > 0.f ? scale : y[i] + scale;
    gin[i] = keep ? g[i] * d : 0.f;
  }
}

constexpr int64_t kGrain = 1 << 15;

struct EluDropoutFunction : torch::autograd::Function<EluDropoutFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& h, double p,
                               int64_t seed) {
    torch::Tensor y = torch::empty_like(h);  // h's dense layout (NCHW or channels-last): element i is h's i-th in memory
    const auto s = static_cast<uint64_t>(seed);
    const uint32_t lo = static_cast<uint32_t>(s), hi = static_cast<uint32_t>(s >> 32), cut = threshold(p);
    const float scale = static_cast<float>(1 / (1 - p));
    const float* in = h.data_ptr<float>();
    float* out = y.data_ptr<float>();
    at::parallel_for(0, h.numel(), kGrain, [&](int64_t b, int64_t e) { forward_kernel(in, out, b, e, lo, hi, cut, scale); });
    ctx->save_for_backward({y});
    ctx->saved_data["p"] = p;
    ctx->saved_data["seed"] = seed;
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor y = ctx->get_saved_variables()[0];
    torch::Tensor g = grads[0];
    if (!g.strides().equals(y.strides())) g = torch::empty_like(y).copy_(g);  // the mask is by memory position
    const double p = ctx->saved_data["p"].toDouble();
    const auto s = static_cast<uint64_t>(ctx->saved_data["seed"].toInt());
    const uint32_t lo = static_cast<uint32_t>(s), hi = static_cast<uint32_t>(s >> 32), cut = threshold(p);
    const float scale = static_cast<float>(1 / (1 - p));
    torch::Tensor gin = torch::empty_like(y);
    const float* gp = g.data_ptr<float>();
    const float* yp = y.data_ptr<float>();
    float* op = gin.data_ptr<float>();
    at::parallel_for(0, y.numel(), kGrain,
                     [&](int64_t b, int64_t e) { backward_kernel(gp, yp, op, b, e, lo, hi, cut, scale); });
    return {gin, torch::Tensor(), torch::Tensor()};
  }
};

int64_t draw_seed() {
  at::CPUGeneratorImpl* gen = at::get_generator_or_default<at::CPUGeneratorImpl>(
      c10::nullopt, at::detail::getDefaultCPUGenerator());
  std::lock_guard<std::mutex> lock(gen->mutex_);
  return static_cast<int64_t>(gen->random64());
}

}  // namespace

torch::Tensor elu_dropout(const torch::Tensor& h, double p) {
  namespace F = torch::nn::functional;
  const bool dense = h.is_contiguous() || h.is_contiguous(torch::MemoryFormat::ChannelsLast);
  const bool fast = h.scalar_type() == torch::kFloat32 && dense && p > 0 && p < 1 && !h.is_cuda() &&
                    h.numel() < std::numeric_limits<uint32_t>::max();
  if (!fast) return F::dropout(F::elu(h), F::DropoutFuncOptions().p(p).training(true));
  return EluDropoutFunction::apply(h, p, draw_seed());
}

bool elu_dropout_keeps(uint64_t seed, uint64_t index, double p) {
  return draw(static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32), static_cast<uint32_t>(index)) >=
         threshold(p);
}

}  // namespace reenact::appearance::detail
