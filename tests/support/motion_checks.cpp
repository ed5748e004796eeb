#include "tests/support/motion_checks.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <sstream>

#include "io/core/error.h"

namespace reenact::test {

float max_bone_drift_m(const PoseSequence& seq) {
  const auto lengths = bone_lengths(seq);
  const size_t bones = seq.skeleton.bones().size();
  float worst = 0;
  for (size_t b = 0; b < bones; ++b) {
    float lo = 1e9f, hi = -1e9f;
    for (int64_t t = 0; t < seq.frames; ++t)
      lo = std::min(lo, lengths[t * bones + b]), hi = std::max(hi, lengths[t * bones + b]);
    worst = std::max(worst, hi - lo);
  }
  return worst;
}

BodyFacts body_facts(const PoseSequence& rig, const PoseSequence& body, const FootJoints& feet) {
  using namespace h36m;
  auto idx = [&](const std::vector<std::string>& names) {
    std::vector<int> out;
    for (const auto& n : names) out.push_back(rig.skeleton.index_of(n));
    return out;
  };
  const std::vector<int> lf = idx(feet.left), rf = idx(feet.right);
  auto lowest_of = [&](int64_t t, const std::vector<int>& f) {
    int best = f[0];
    for (int j : f) best = rig.at(t, j).y() < rig.at(t, best).y() ? j : best;
    return best;
  };
  auto straight = [&](int64_t t, int hip, int knee, int ankle) {
    const float full = (body.at(t, hip) - body.at(t, knee)).norm() + (body.at(t, knee) - body.at(t, ankle)).norm();
    return (body.at(t, hip) - body.at(t, ankle)).norm() > 0.92f * full;
  };
  BodyFacts r;
  std::vector<float> heights;
  const int lt = rig.skeleton.index_of(feet.left_toe), rt = rig.skeleton.index_of(feet.right_toe);
  int foot_lowest = 0, left = 0, shoulders = 0, sided = 0;
  for (int64_t t = 1; t < rig.frames; ++t) {
    const int l = lowest_of(t, lf), rr = lowest_of(t, rf);
    const bool left_down = rig.at(t, l).y() < rig.at(t, rr).y();
    const int foot = left_down ? l : rr;
    const float speed = (rig.at(t, foot) - rig.at(t - 1, foot)).norm() * static_cast<float>(rig.fps);
    const bool leg = left_down ? straight(t, kLHip, kLKnee, kLAnkle) : straight(t, kRHip, kRKnee, kRAnkle);
    if ((body.at(t, kThorax) - body.at(t, kPelvis)).normalized().y() < 0.9f || speed > 0.5f || !leg) continue;
    r.standing.push_back(t);
    heights.push_back(body.at(t, kHeadTop).y() - rig.at(t, foot).y());
    int lowest = 0;
    for (int j = 1; j < rig.joints(); ++j) lowest = rig.at(t, j).y() < rig.at(t, lowest).y() ? j : lowest;
    foot_lowest += std::count(lf.begin(), lf.end(), lowest) + std::count(rf.begin(), rf.end(), lowest) > 0;
  }
  // Sides, over every upright frame whose feet point within 90 deg of each other.
  for (int64_t t = 0; t < rig.frames; ++t) {
    if ((body.at(t, kThorax) - body.at(t, kPelvis)).normalized().y() < 0.9f) continue;
    Eigen::Vector3f lfoot = rig.at(t, lt) - body.at(t, kLAnkle), rfoot = rig.at(t, rt) - body.at(t, kRAnkle);
    lfoot.y() = rfoot.y() = 0;
    if (lfoot.dot(rfoot) <= 0) continue;  // feet more than 90 deg apart: no clear facing
    ++sided;
    const Eigen::Vector3f facing = lfoot + rfoot;
    const Eigen::Vector3f right = facing.cross(Eigen::Vector3f::UnitY());  // right-handed, y up
    left += (body.at(t, kLHip) - body.at(t, kRHip)).dot(right) < 0;
    shoulders += (body.at(t, kLShoulder) - body.at(t, kRShoulder)).dot(right) < 0;
  }
  r.sided = sided;
  r.left_on_left = sided ? left / static_cast<float>(sided) : 0.0f;
  r.shoulders_on_left = sided ? shoulders / static_cast<float>(sided) : 0.0f;
  if (r.standing.empty()) return r;
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  r.height_m = heights[heights.size() / 2];
  r.lowest_is_foot = foot_lowest / static_cast<float>(r.standing.size());
  return r;
}

void expect_mapping_names_rig_joints(const io::RigMapping& mapping, const Skeleton& rig) {
  ASSERT_EQ(mapping.joints.size(), static_cast<size_t>(h36m::kCount));
  for (const io::JointRecipe& r : mapping.joints) {
    float sum = 0;
    for (const auto& [name, w] : r.terms) {
      EXPECT_GE(rig.index_of(name), 0) << name;
      sum += w;
    }
    EXPECT_FLOAT_EQ(sum, 1.0f);
  }
}

void expect_input_error(const std::function<void()>& read, std::initializer_list<std::string> parts) {
  try {
    read();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput) << e.what();
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

std::string MotionFilesTest::write(const std::string& name, const std::string& text) {
  const std::string p = tmp_.file(name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string MotionFilesTest::slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace reenact::test
