#include "io/core/motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "io/core/error.h"

namespace reenact {
namespace {

void require_h36m(const PoseSequence& seq, const char* what) {
  if (seq.skeleton != Skeleton::h36m17())
    throw Error(ErrorCode::kInput, std::string(what) + ": '" + seq.source + "' has skeleton '" + seq.skeleton.name() +
                                       "', expected h36m17 (map the rig first)");
}

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0f;
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

PoseSequence resample(const PoseSequence& seq, double fps_out) {
  if (!(fps_out > 0) || !std::isfinite(fps_out))
    throw Error(ErrorCode::kConfig, "resample fps = " + std::to_string(fps_out) + ": must be positive");
  if (seq.frames == 0) return PoseSequence(seq.skeleton, fps_out, 0);
  const double last_t = static_cast<double>(seq.frames - 1) / seq.fps;
  const int64_t n = static_cast<int64_t>(std::floor(last_t * fps_out + 1e-6)) + 1;
  PoseSequence out(seq.skeleton, fps_out, n);
  out.source = seq.source, out.format = seq.format, out.subject = seq.subject, out.action = seq.action;
  const bool any_invalid = !seq.valid.empty();
  if (any_invalid) out.valid.assign(n, 1);
  const int values = seq.joints() * 3;
  for (int64_t k = 0; k < n; ++k) {
    const double src = static_cast<double>(k) / fps_out * seq.fps;
    const int64_t i = std::min<int64_t>(static_cast<int64_t>(std::floor(src)), seq.frames - 1);
    const int64_t i1 = std::min<int64_t>(i + 1, seq.frames - 1);
    const float w = static_cast<float>(src - static_cast<double>(i));
    const float* a = seq.xyz.data() + i * values;
    const float* b = seq.xyz.data() + i1 * values;
    float* o = out.xyz.data() + k * values;
    for (int v = 0; v < values; ++v) o[v] = a[v] + w * (b[v] - a[v]);
    if (any_invalid) out.valid[k] = seq.is_valid(i) && (w == 0.0f || seq.is_valid(i1));
  }
  return out;
}

float stature_m(const PoseSequence& b, int64_t t) {
  using namespace h36m;
  auto d = [&](int x, int y) { return (b.at(t, x) - b.at(t, y)).norm(); };
  const float leg = 0.5f * (d(kLHip, kLKnee) + d(kLKnee, kLAnkle) + d(kRHip, kRKnee) + d(kRKnee, kRAnkle));
  return (leg + d(kPelvis, kThorax) + d(kThorax, kNeckNose) + d(kNeckNose, kHeadTop)) / 0.95f;
}

float median_stature_m(const PoseSequence& body) {
  require_h36m(body, "stature");
  std::vector<float> v;
  for (int64_t t = 0; t < body.frames; ++t)
    if (body.is_valid(t)) v.push_back(stature_m(body, t));
  return percentile(v, 0.5);
}

float floor_height_m(const PoseSequence& body) {
  require_h36m(body, "floor");
  std::vector<float> lows;
  for (int64_t t = 0; t < body.frames; ++t)
    if (body.is_valid(t)) lows.push_back(std::min(body.at(t, h36m::kLAnkle).y(), body.at(t, h36m::kRAnkle).y()));
  return percentile(lows, 0.05) - 0.08f * median_stature_m(body) / 1.7f;
}

float facing_heading_rad(const PoseSequence& body, int64_t t) {
  const Eigen::Vector3f across = body.at(t, h36m::kLHip) - body.at(t, h36m::kRHip);
  const Eigen::Vector3f facing = across.cross(Eigen::Vector3f::UnitY());
  return std::atan2(facing.x(), facing.z());
}

void CanonicalOptions::validate() const {
  if (!(reference_stature_m > 0.5 && reference_stature_m < 3.0))
    throw Error(ErrorCode::kConfig, "canonical.reference_stature_m = " + std::to_string(reference_stature_m) +
                                        ": must be a human height in metres (0.5..3)");
}

Eigen::Vector3f CanonicalTransform::apply(const Eigen::Vector3f& p) const {
  if (!inverted) return scale * (Eigen::AngleAxisf(-heading_rad, Eigen::Vector3f::UnitY()) * (p - origin));
  return Eigen::AngleAxisf(heading_rad, Eigen::Vector3f::UnitY()) * (p / scale) + origin;
}

CanonicalTransform CanonicalTransform::inverse() const {
  CanonicalTransform t = *this;
  t.inverted = !inverted;
  return t;
}

BodyMeasures measure_body(const PoseSequence& body) {
  BodyMeasures m;
  m.stature_m = median_stature_m(body);
  m.floor_m = floor_height_m(body);
  return m;
}

CanonicalTransform canonical_transform(const PoseSequence& body, int64_t t0, const CanonicalOptions& options) {
  if (options.mode == CanonicalOptions::Mode::kAbsolute) return canonical_transform(body, t0, options, {});
  return canonical_transform(body, t0, options, measure_body(body));
}

CanonicalTransform canonical_transform(const PoseSequence& body, int64_t t0, const CanonicalOptions& options,
                                       const BodyMeasures& measures) {
  options.validate();
  CanonicalTransform c;
  if (options.mode == CanonicalOptions::Mode::kAbsolute) return c;
  require_h36m(body, "canonical frame");
  if (t0 < 0 || t0 >= body.frames || !body.is_valid(t0))
    throw Error(ErrorCode::kInput, "canonical frame: frame " + std::to_string(t0) + " of '" + body.source +
                                       "' is out of range or has no pose");
  const Eigen::Vector3f pelvis = body.at(t0, h36m::kPelvis);
  c.origin = {pelvis.x(), measures.floor_m, pelvis.z()};
  c.heading_rad = facing_heading_rad(body, t0);
  if (options.normalize_scale) c.scale = static_cast<float>(options.reference_stature_m) / measures.stature_m;
  return c;
}

PoseSequence apply(const CanonicalTransform& transform, const PoseSequence& seq) {
  PoseSequence out = seq;
  for (int64_t t = 0; t < seq.frames; ++t)
    for (int j = 0; j < seq.joints(); ++j) out.set(t, j, transform.apply(seq.at(t, j)));
  return out;
}

}  // namespace reenact
