#include "behavior/reenactment.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <cmath>

#include "io/core/error.h"
#include "io/core/motion.h"

namespace reenact::behavior {
namespace {

constexpr int kJoints = 17;

// Frames [t0, t0 + count) of `seq` in the canonical frame of t0, flattened: [count * 51] metres.
std::vector<float> canonical_window(const PoseSequence& seq, int64_t t0, int64_t count, const CanonicalTransform& c) {
  std::vector<float> out(count * kJoints * 3);
  for (int64_t t = 0; t < count; ++t)
    for (int j = 0; j < kJoints; ++j) {
      const Eigen::Vector3f p = c.apply(seq.at(t0 + t, j));
      for (int k = 0; k < 3; ++k) out[(t * kJoints + j) * 3 + k] = p[k];
    }
  return out;
}

torch::Tensor as_tensor(std::vector<float> v, std::vector<int64_t> shape) {
  return torch::from_blob(v.data(), shape, torch::kFloat32).clone();
}

void check_frame(const PoseSequence& seq, int64_t frame, const std::string& what) {
  if (frame < 0 || frame >= seq.frames)
    throw Error(ErrorCode::kInput, what + " '" + seq.source + "': frame " + std::to_string(frame) + " is out of range (it has " +
                                       std::to_string(seq.frames) + " frames)");
  if (!seq.is_valid(frame))
    throw Error(ErrorCode::kInput, what + " '" + seq.source + "': frame " + std::to_string(frame) +
                                       " has no pose; pick a frame where the person is visible");
}

// Linear interpolation over invalid frames; ends take the nearest valid frame.
PoseSequence fill_gaps(const PoseSequence& seq, const std::string& what) {
  PoseSequence out = seq;
  std::vector<int64_t> valid;
  for (int64_t t = 0; t < seq.frames; ++t)
    if (seq.is_valid(t)) valid.push_back(t);
  if (valid.empty()) throw Error(ErrorCode::kNoPerson, what + " '" + seq.source + "' has no frame with a pose");
  if (static_cast<int64_t>(valid.size()) == seq.frames) return out;
  size_t next = 0;
  for (int64_t t = 0; t < seq.frames; ++t) {
    while (next < valid.size() && valid[next] < t) ++next;
    if (seq.is_valid(t)) continue;
    const int64_t a = next > 0 ? valid[next - 1] : valid[next];
    const int64_t b = next < valid.size() ? valid[next] : valid.back();
    const float w = b == a ? 0.0f : static_cast<float>(t - a) / static_cast<float>(b - a);
    for (int j = 0; j < kJoints; ++j) out.set(t, j, (1 - w) * seq.at(a, j) + w * seq.at(b, j));
  }
  spdlog::info("{} '{}': {} frames without a pose interpolated", what, seq.source, seq.frames - valid.size());
  out.valid.clear();
  return out;
}

}  // namespace

void keep_bone_lengths(PoseSequence& seq, int64_t first, int64_t count, const std::vector<float>& lengths) {
  const Skeleton& sk = seq.skeleton;
  for (int64_t t = first; t < first + count && t < seq.frames; ++t) {
    std::vector<Eigen::Vector3f> raw(kJoints);
    for (int j = 0; j < kJoints; ++j) raw[j] = seq.at(t, j);
    for (int j = 0; j < kJoints; ++j) {  // parents come first (parents[j] < j)
      const int p = sk.parent(j);
      if (p < 0) continue;
      const Eigen::Vector3f d = raw[j] - raw[p];
      const float n = d.norm();
      if (n > 1e-6f) seq.set(t, j, seq.at(t, p) + d * (lengths[j] / n));
    }
  }
}

PoseSequence prepare_sequence(const BehaviorModel& model, const PoseSequence& seq, const std::string& what) {
  if (seq.joints() != kJoints || model.pose_dim() != kJoints * 3)
    throw Error(ErrorCode::kInput, what + " '" + seq.source + "' has " + std::to_string(seq.joints()) +
                                       " joints; the behavior model needs H36M-17 poses (convert mocap with "
                                       "'reenact motion convert', videos with 'reenact pose')");
  seq.validate(what + " '" + seq.source + "'");
  PoseSequence filled = fill_gaps(seq, what);
  if (std::fabs(filled.fps - model.fps) > 1e-6) filled = resample(filled, model.fps);
  return filled;
}

std::vector<BehaviorCode> encode(BehaviorModel& model, const PoseSequence& prepared, int64_t stride) {
  const int L = model.seq_len();
  if (stride <= 0) stride = L;
  std::vector<int64_t> starts;
  for (int64_t s = 0; s + L <= prepared.frames; s += stride) starts.push_back(s);
  return encode_at(model, prepared, starts);
}

std::vector<BehaviorCode> encode_at(BehaviorModel& model, const PoseSequence& prepared, const std::vector<int64_t>& starts) {
  const int L = model.seq_len();
  if (prepared.frames < L)
    throw Error(ErrorCode::kInput, "'" + prepared.source + "' has " + std::to_string(prepared.frames) + " frames at " +
                                       std::to_string(model.fps) + " Hz; a behavior window needs " + std::to_string(L));
  const BodyMeasures measures = measure_body(prepared);  // of the whole sequence, as in training
  std::vector<BehaviorCode> codes;
  std::vector<float> windows;
  for (int64_t s : starts) {
    if (s < 0 || s + L > prepared.frames)
      throw Error(ErrorCode::kUsage, "window at frame " + std::to_string(s) + " is outside the sequence");
    const CanonicalTransform c = canonical_transform(prepared, s, model.canonical, measures);
    const std::vector<float> w = canonical_window(prepared, s, L, c);
    windows.insert(windows.end(), w.begin(), w.end());
    codes.push_back({s, {}, {}});
  }
  if (codes.empty()) return codes;
  torch::NoGradGuard no_grad;
  const int64_t n = static_cast<int64_t>(codes.size());
  auto [mu, logstd] = model.net->encode(model.normalize(as_tensor(windows, {n, L, kJoints * 3})));
  mu = mu.contiguous(), logstd = logstd.contiguous();
  const int D = model.latent_dim();
  for (int64_t i = 0; i < n; ++i) {
    codes[i].mu.assign(mu.data_ptr<float>() + i * D, mu.data_ptr<float>() + (i + 1) * D);
    codes[i].logstd.assign(logstd.data_ptr<float>() + i * D, logstd.data_ptr<float>() + (i + 1) * D);
  }
  return codes;
}

PoseSequence decode_chain(BehaviorModel& model, const std::vector<std::vector<float>>& codes, const PoseSequence& target,
                          int64_t target_frame, bool rigid) {
  std::vector<DecodeStep> steps;
  const int L = model.seq_len();
  for (size_t k = 0; k < codes.size(); ++k) steps.push_back({codes[k], static_cast<int64_t>(k) * L, L});
  return decode_steps(model, steps, target, target_frame, rigid);
}

PoseSequence decode_steps(BehaviorModel& model, const std::vector<DecodeStep>& steps, const PoseSequence& target,
                          int64_t target_frame, bool rigid) {
  check_frame(target, target_frame, "target");
  const PoseSequence body = fill_gaps(target, "target");
  const BodyMeasures measures = model.canonical.mode == CanonicalOptions::Mode::kAbsolute ? BodyMeasures{}
                                                                                            : measure_body(body);
  int64_t frames = 1;
  for (const DecodeStep& d : steps) {
    if (d.from < 0 || d.from >= frames || d.length < 1)
      throw Error(ErrorCode::kUsage, "decode step from frame " + std::to_string(d.from) + " of " + std::to_string(frames));
    frames = std::max(frames, d.from + 1 + d.length);
  }
  PoseSequence out(Skeleton::h36m17(), model.fps, frames);
  for (int j = 0; j < kJoints; ++j) out.set(0, j, body.at(target_frame, j));
  std::vector<float> lengths(kJoints, 0.0f);  // the target's bones at its start posture
  for (int j = 1; j < kJoints; ++j) lengths[j] = (out.at(0, j) - out.at(0, out.skeleton.parent(j))).norm();
  torch::NoGradGuard no_grad;
  for (size_t k = 0; k < steps.size(); ++k) {
    const DecodeStep& d = steps[k];
    if (static_cast<int>(d.code.size()) != model.latent_dim())
      throw Error(ErrorCode::kInput, "behavior code " + std::to_string(k) + " has " + std::to_string(d.code.size()) +
                                         " dimensions; the model's latent has " + std::to_string(model.latent_dim()));
    const int64_t last = d.from;
    const CanonicalTransform c = canonical_transform(out, last, model.canonical, measures);
    const torch::Tensor start = model.normalize(as_tensor(canonical_window(out, last, 1, c), {1, kJoints * 3}));
    const torch::Tensor z = as_tensor(d.code, {1, model.latent_dim()});
    const int n = static_cast<int>(d.length);
    const torch::Tensor poses = model.denormalize(model.net->decode(z, start, n)).contiguous();  // [1, n, 51]
    const float* p = poses.data_ptr<float>();
    const CanonicalTransform back = c.inverse();
    for (int t = 0; t < n; ++t)
      for (int j = 0; j < kJoints; ++j) {
        const float* q = p + (t * kJoints + j) * 3;
        out.set(last + 1 + t, j, back.apply({q[0], q[1], q[2]}));
      }
    if (rigid) keep_bone_lengths(out, last + 1, n, lengths);  // before the next window starts from it
  }
  out.subject = target.subject;
  return out;
}

PoseSequence transfer(BehaviorModel& model, const PoseSequence& source, const PoseSequence& target, int64_t target_frame,
                      bool rigid) {
  PoseSequence src = prepare_sequence(model, source, "source");
  const int64_t L = model.seq_len(), F = src.frames;
  std::vector<DecodeStep> steps;
  PoseSequence out;
  if (F >= L) {
    // Whole windows one after another. A remainder is re-enacted from the window that ends at the
    // source's end, decoded from where the chain stands at that window's start; the chain is kept
    // up to its end, the remainder's frames come from that last decode, and the few frames before
    // the junction blend from one into the other (no jump, every window's own frames its own).
    std::vector<int64_t> starts;
    for (int64_t s = 0; s + L <= F; s += L) starts.push_back(s);
    const int64_t covered = starts.back() + L;
    if (covered < F) starts.push_back(F - L);
    const std::vector<BehaviorCode> codes = encode_at(model, src, starts);  // the posterior mean: the behavior itself
    for (const BehaviorCode& c : codes) steps.push_back({c.mu, c.start_frame, L});
    if (covered == F) {
      out = decode_steps(model, steps, target, target_frame, rigid);
    } else {
      const PoseSequence last = decode_steps(model, steps, target, target_frame, rigid);
      steps.pop_back();
      out = decode_steps(model, steps, target, target_frame, rigid);  // the chain: frames 0 .. covered
      const int64_t blend = std::min<int64_t>(10, L - (F - covered) - 1);
      PoseSequence joined = last;
      for (int64_t t = covered - blend + 1; t <= covered; ++t) {
        const float w = static_cast<float>(t - (covered - blend)) / (blend + 1);
        for (int j = 0; j < kJoints; ++j) joined.set(t, j, (1 - w) * out.at(t, j) + w * last.at(t, j));
      }
      for (int64_t t = 0; t <= covered - blend; ++t)
        for (int j = 0; j < kJoints; ++j) joined.set(t, j, out.at(t, j));
      if (rigid && blend > 0) {
        std::vector<float> lengths(kJoints, 0.0f);  // the target's bones at its start posture
        for (int j = 1; j < kJoints; ++j) lengths[j] = (joined.at(0, j) - joined.at(0, joined.skeleton.parent(j))).norm();
        keep_bone_lengths(joined, covered - blend + 1, blend, lengths);
      }
      out = std::move(joined);
      spdlog::info("source '{}': its last {} frames (after {} whole {}-frame windows) are re-enacted from the window "
                   "that ends at the source's end", source.source, F - covered, covered / L, L);
    }
  } else {
    // Shorter than one window: its behavior is read from the clip played forth and back to a
    // window's length (dynamics kept, no freeze), and only its own length is decoded.
    if (F < 2)
      throw Error(ErrorCode::kInput, "the source '" + source.source + "' has " + std::to_string(F) + " frame(s) at " +
                                         std::to_string(model.fps) + " Hz; a behavior needs at least 2");
    PoseSequence padded = src;
    padded.frames = L;
    padded.xyz.resize(static_cast<size_t>(L) * kJoints * 3);
    for (int64_t t = F; t < L; ++t) {
      const int64_t period = 2 * (F - 1), k = t % period, from = k < F ? k : period - k;
      for (int j = 0; j < kJoints; ++j) padded.set(t, j, src.at(from, j));
    }
    if (!padded.valid.empty()) padded.valid.assign(static_cast<size_t>(L), 1);
    spdlog::info("source '{}': {} frames, shorter than one {}-frame window; its behavior is read from it played "
                 "forth and back, and {} frames are re-enacted", source.source, F, L, F);
    steps.push_back({encode_at(model, padded, {0}).front().mu, 0, F});
    out = decode_steps(model, steps, target, target_frame, rigid);
  }
  out.source = "transfer: behavior of '" + source.source + "' from '" + target.source + "' frame " + std::to_string(target_frame);
  out.format = "reenact behavior transfer";
  out.action = source.action;
  return out;
}

std::vector<PoseSequence> sample(BehaviorModel& model, const PoseSequence& target, int64_t target_frame, int count,
                                 SampleFrom from, uint64_t seed, int windows, bool rigid) {
  if (count < 1 || windows < 1) throw Error(ErrorCode::kUsage, "sample: count and windows must be >= 1");
  if (from == SampleFrom::kFlow && !model.has_flow())
    throw Error(ErrorCode::kModel, "the behavior model has no flow; train one with 'reenact train flow' or sample the prior");
  torch::NoGradGuard no_grad;
  torch::Generator gen = at::detail::createCPUGenerator(seed);
  std::vector<PoseSequence> out;
  for (int i = 0; i < count; ++i) {
    torch::Tensor z = torch::randn({windows, model.latent_dim()}, gen);
    if (from == SampleFrom::kFlow) z = model.flow->inverse(z);
    z = z.contiguous();
    std::vector<std::vector<float>> codes;
    for (int w = 0; w < windows; ++w)
      codes.emplace_back(z.data_ptr<float>() + w * model.latent_dim(), z.data_ptr<float>() + (w + 1) * model.latent_dim());
    PoseSequence s = decode_chain(model, codes, target, target_frame, rigid);
    s.source = std::string("sample ") + std::to_string(i) + (from == SampleFrom::kFlow ? " (flow)" : " (prior)") +
               " from '" + target.source + "' frame " + std::to_string(target_frame);
    s.format = "reenact behavior sample";
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace reenact::behavior
