#include "pose/h36m_from_blazepose.h"

#include <algorithm>
#include <initializer_list>

#include "io/core/skeleton.h"

namespace reenact::pose {
namespace {

namespace bp = blazepose;

// H36M joints copied from one landmark.
constexpr std::array<std::pair<int, int>, 12> kCopied = {{
    {h36m::kRHip, bp::kRHip}, {h36m::kRKnee, bp::kRKnee}, {h36m::kRAnkle, bp::kRAnkle},
    {h36m::kLHip, bp::kLHip}, {h36m::kLKnee, bp::kLKnee}, {h36m::kLAnkle, bp::kLAnkle},
    {h36m::kLShoulder, bp::kLShoulder}, {h36m::kLElbow, bp::kLElbow}, {h36m::kLWrist, bp::kLWrist},
    {h36m::kRShoulder, bp::kRShoulder}, {h36m::kRElbow, bp::kRElbow}, {h36m::kRWrist, bp::kRWrist},
}};

template <typename V>
std::array<V, 17> map_points(const std::array<V, 33>& b) {
  std::array<V, 17> h;
  for (const auto& [joint, landmark] : kCopied) h[joint] = b[landmark];
  const V pelvis = (b[bp::kLHip] + b[bp::kRHip]) / 2.0f;
  const V thorax = (b[bp::kLShoulder] + b[bp::kRShoulder]) / 2.0f;
  const V head = (b[bp::kNose] + (b[bp::kLEar] + b[bp::kREar]) / 2.0f) / 2.0f;
  h[h36m::kPelvis] = pelvis;
  h[h36m::kThorax] = thorax;
  h[h36m::kSpine] = pelvis + kSpineFraction * (thorax - pelvis);
  h[h36m::kNeckNose] = thorax + kNeckNoseFraction * (head - thorax);
  h[h36m::kHeadTop] = thorax + kHeadTopFraction * (head - thorax);
  return h;
}

float min_of(const std::array<float, 33>& v, std::initializer_list<int> idx) {
  float m = 1.0f;
  for (int i : idx) m = std::min(m, v[i]);
  return m;
}

}  // namespace

std::array<Eigen::Vector2f, 17> h36m_from_blazepose(const std::array<Eigen::Vector2f, 33>& image_px) {
  return map_points(image_px);
}

std::array<Eigen::Vector3f, 17> h36m_from_blazepose(const std::array<Eigen::Vector3f, 33>& world_m) {
  return map_points(world_m);
}

std::array<float, 17> h36m_visibility_from_blazepose(const std::array<float, 33>& v) {
  std::array<float, 17> h{};
  for (const auto& [joint, landmark] : kCopied) h[joint] = v[landmark];
  h[h36m::kPelvis] = min_of(v, {bp::kLHip, bp::kRHip});
  h[h36m::kThorax] = min_of(v, {bp::kLShoulder, bp::kRShoulder});
  h[h36m::kSpine] = min_of(v, {bp::kLHip, bp::kRHip, bp::kLShoulder, bp::kRShoulder});
  const float head = min_of(v, {bp::kNose, bp::kLEar, bp::kREar, bp::kLShoulder, bp::kRShoulder});
  h[h36m::kNeckNose] = head;
  h[h36m::kHeadTop] = head;
  return h;
}

}  // namespace reenact::pose
