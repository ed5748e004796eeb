// BlazePose 33 → H36M-17 on a hand-made pose: copied joints keep their side (BlazePose's left is
// the person's left, as ours), pelvis/thorax are exact midpoints, spine/neck_nose/head_top sit at
// the documented fractions; the same in 2D; visibility is the minimum over the sources.
#include <gtest/gtest.h>

#include "io/core/skeleton.h"
#include "pose/h36m_from_blazepose.h"

namespace reenact::pose {
namespace {

std::array<Eigen::Vector3f, 33> hand_made_pose() {
  std::array<Eigen::Vector3f, 33> b;
  for (int i = 0; i < 33; ++i) b[i] = Eigen::Vector3f(0.01f * i, 0.02f * i, 0.03f * i);  // all distinct
  b[23] = {0.1f, 0.0f, 0.0f};     // left hip (the person's left: +x here)
  b[24] = {-0.1f, 0.0f, 0.02f};   // right hip
  b[11] = {0.2f, 0.5f, 0.0f};     // left shoulder
  b[12] = {-0.2f, 0.5f, 0.0f};    // right shoulder
  b[0] = {0.0f, 0.7f, 0.1f};      // nose
  b[7] = {0.08f, 0.68f, -0.05f};  // left ear
  b[8] = {-0.08f, 0.68f, -0.05f}; // right ear
  return b;
}

TEST(H36mFromBlazePose, DerivedJointsFollowTheDocumentedFormulas) {
  const auto b = hand_made_pose();
  const auto h = h36m_from_blazepose(b);
  EXPECT_TRUE(h[h36m::kPelvis].isApprox(Eigen::Vector3f(0.0f, 0.0f, 0.01f)));
  EXPECT_TRUE(h[h36m::kThorax].isApprox(Eigen::Vector3f(0.0f, 0.5f, 0.0f)));
  // spine: pelvis + 233/490 · (thorax − pelvis) = (0, 0.237755, 0.005245).
  EXPECT_NEAR(h[h36m::kSpine].y(), 0.237755f, 1e-6f);
  EXPECT_NEAR(h[h36m::kSpine].z(), 0.01f * (1 - 233.0f / 490.0f), 1e-7f);
  // head centre H = (nose + ear midpoint) / 2 = (0, 0.69, 0.025); H − thorax = (0, 0.19, 0.025).
  EXPECT_NEAR(h[h36m::kNeckNose].x(), 0.0f, 1e-7f);
  EXPECT_NEAR(h[h36m::kNeckNose].y(), 0.5f + 0.71f * 0.19f, 1e-6f);
  EXPECT_NEAR(h[h36m::kNeckNose].z(), 0.71f * 0.025f, 1e-6f);
  EXPECT_NEAR(h[h36m::kHeadTop].y(), 0.5f + 1.39f * 0.19f, 1e-6f);
  EXPECT_NEAR(h[h36m::kHeadTop].z(), 1.39f * 0.025f, 1e-6f);
}

TEST(H36mFromBlazePose, LimbsAreCopiedWithoutSideSwap) {
  const auto b = hand_made_pose();
  const auto h = h36m_from_blazepose(b);
  const std::array<std::pair<int, int>, 12> expected = {{{1, 24}, {2, 26}, {3, 28}, {4, 23}, {5, 25}, {6, 27},
                                                        {11, 11}, {12, 13}, {13, 15}, {14, 12}, {15, 14}, {16, 16}}};
  for (const auto& [joint, landmark] : expected) EXPECT_EQ(h[joint], b[landmark]) << "joint " << joint;
  EXPECT_GT(h[h36m::kLHip].x(), 0.0f);
  EXPECT_GT(h[h36m::kLShoulder].x(), 0.0f);
}

TEST(H36mFromBlazePose, ImagePointsUseTheSameMapping) {
  const auto b3 = hand_made_pose();
  std::array<Eigen::Vector2f, 33> b2;
  for (int i = 0; i < 33; ++i) b2[i] = b3[i].head<2>() * 100.0f;  // "pixels"
  const auto h2 = h36m_from_blazepose(b2);
  const auto h3 = h36m_from_blazepose(b3);
  for (int j = 0; j < 17; ++j) EXPECT_TRUE(h2[j].isApprox(h3[j].head<2>() * 100.0f, 1e-5f)) << "joint " << j;
}

TEST(H36mFromBlazePose, DerivedVisibilityIsTheMinimumOfItsSources) {
  std::array<float, 33> v;
  v.fill(0.9f);
  v[24] = 0.3f;  // right hip
  v[8] = 0.2f;   // right ear
  const auto h = h36m_visibility_from_blazepose(v);
  EXPECT_FLOAT_EQ(h[h36m::kRHip], 0.3f);
  EXPECT_FLOAT_EQ(h[h36m::kPelvis], 0.3f);
  EXPECT_FLOAT_EQ(h[h36m::kSpine], 0.3f);
  EXPECT_FLOAT_EQ(h[h36m::kThorax], 0.9f);
  EXPECT_FLOAT_EQ(h[h36m::kHeadTop], 0.2f);
  EXPECT_FLOAT_EQ(h[h36m::kLKnee], 0.9f);
}

TEST(H36mFromBlazePose, CocoSubsetIsMoveNetsOrder) {
  const std::array<int, 17> expected = {0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28};
  EXPECT_EQ(kBlazePoseFromCoco, expected);
  EXPECT_EQ(kBlazePoseFromCoco[11], blazepose::kLHip);   // COCO 11 = left hip
  EXPECT_EQ(kBlazePoseFromCoco[6], blazepose::kRShoulder);
}

}  // namespace
}  // namespace reenact::pose
