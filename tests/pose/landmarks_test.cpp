// Landmark-model decoding on hand-made output arrays: sigmoid of the logits, crop → image
// projection (x, y, z), MediaPipe's heatmap refinement on a hand-made 64×64 map, world rotation,
// the 33 + 2 split, the tracking ROI and the segmentation warp.
#include <gtest/gtest.h>

#include <cmath>

#include "io/core/error.h"
#include "pose/landmarks.h"

namespace reenact::pose {
namespace {

constexpr float kPi = 3.14159265f;

std::vector<float> ld_3d_with(std::initializer_list<std::pair<int, std::array<float, 5>>> set) {
  std::vector<float> ld(195, 0.0f);
  for (const auto& [i, v] : set)
    for (int k = 0; k < 5; ++k) ld[i * 5 + k] = v[k];
  return ld;
}

TEST(Landmarks, DecodeAppliesSigmoidToVisibilityAndPresence) {
  const auto crop = decode_crop_landmarks(ld_3d_with({{3, {10.0f, 20.0f, -5.0f, 0.0f, std::log(3.0f)}}}));
  EXPECT_EQ(crop.xyz_px[3], Eigen::Vector3f(10.0f, 20.0f, -5.0f));
  EXPECT_FLOAT_EQ(crop.visibility[3], 0.5f);
  EXPECT_NEAR(crop.presence[3], 0.75f, 1e-6f);
}

TEST(Landmarks, ProjectionMapsCropPixelsAndScalesZBySide) {
  // side 512 on a 256 crop: image = centre + 2·p − 256 when θ = 0.
  auto crop = decode_crop_landmarks(
      ld_3d_with({{0, {128.0f, 128.0f, 0.0f, 0.0f, 0.0f}}, {1, {256.0f, 0.0f, 64.0f, 0.0f, 0.0f}}}));
  const auto up = project_landmarks(crop, Roi{{300.0f, 200.0f}, 512.0f, 0.0f});
  EXPECT_TRUE(up[0].image_px.isApprox(Eigen::Vector3f(300.0f, 200.0f, 0.0f), 1e-6f));
  EXPECT_TRUE(up[1].image_px.isApprox(Eigen::Vector3f(556.0f, -56.0f, 128.0f), 1e-6f));  // z = 64/256·512
  // θ = π/2 turns the offset (256, −256) into (256, 256).
  const auto turned = project_landmarks(crop, Roi{{300.0f, 200.0f}, 512.0f, kPi / 2});
  EXPECT_NEAR(turned[1].image_px.x(), 556.0f, 1e-3f);
  EXPECT_NEAR(turned[1].image_px.y(), 456.0f, 1e-3f);
  EXPECT_NEAR(turned[1].image_px.z(), 128.0f, 1e-4f);
}

// hm[(r·64 + c)·39 + lm] = h.
void put(std::vector<float>& hm, int lm, int r, int c, float h) { hm[(r * 64 + c) * 39 + lm] = h; }

TEST(Landmarks, HeatmapRefinementIsMediaPipesWeightedMeanWithoutHalfCell) {
  std::vector<float> hm(64 * 64 * 39, 0.0f);
  // Landmark 0 at crop (100, 60): cell col 25, row 15; window cols 22..28, rows 12..18.
  put(hm, 0, 15, 26, 1.0f);
  put(hm, 0, 17, 24, 0.5f);
  put(hm, 0, 15, 33, 0.9f);  // 8 cells away: outside the 7×7 window, ignored
  // Landmark 1: a single peak at cell (r 20, c 30) → its corner, 30/64·256 = 120 px, not 122.
  put(hm, 1, 20, 30, 0.8f);
  // Landmark 2: weak (max 0.4 < 0.5): left alone.
  put(hm, 2, 20, 30, 0.4f);
  CropLandmarks lms = decode_crop_landmarks(std::vector<float>(195, 0.0f));
  lms.xyz_px[0] = {100.0f, 60.0f, 7.0f};
  lms.xyz_px[1] = {121.0f, 81.0f, 0.0f};
  lms.xyz_px[2] = {121.0f, 81.0f, 0.0f};
  lms.xyz_px[3] = {-10.0f, 81.0f, 0.0f};  // cell −2: outside the map, left alone
  put(hm, 3, 20, 0, 1.0f);
  refine_from_heatmap(hm, lms);
  // x = (26·1 + 24·0.5) / 1.5 / 64 · 256 = 101.333; y = (15·1 + 17·0.5) / 1.5 / 64 · 256 = 62.667.
  EXPECT_NEAR(lms.xyz_px[0].x(), 101.3333f, 1e-3f);
  EXPECT_NEAR(lms.xyz_px[0].y(), 62.6667f, 1e-3f);
  EXPECT_FLOAT_EQ(lms.xyz_px[0].z(), 7.0f);
  EXPECT_NEAR(lms.xyz_px[1].x(), 120.0f, 1e-4f);
  EXPECT_NEAR(lms.xyz_px[1].y(), 80.0f, 1e-4f);
  EXPECT_EQ(lms.xyz_px[2], Eigen::Vector3f(121.0f, 81.0f, 0.0f));
  EXPECT_EQ(lms.xyz_px[3], Eigen::Vector3f(-10.0f, 81.0f, 0.0f));
}

TEST(Landmarks, HeatmapWindowIsClippedAtTheEdge) {
  std::vector<float> hm(64 * 64 * 39, 0.0f);
  put(hm, 0, 0, 0, 0.6f);
  put(hm, 0, 2, 0, 0.6f);
  CropLandmarks lms = decode_crop_landmarks(std::vector<float>(195, 0.0f));
  lms.xyz_px[0] = {2.0f, 2.0f, 0.0f};  // cell (0, 0): window rows and cols 0..3
  refine_from_heatmap(hm, lms);
  EXPECT_NEAR(lms.xyz_px[0].x(), 0.0f, 1e-6f);
  EXPECT_NEAR(lms.xyz_px[0].y(), 4.0f, 1e-5f);  // row mean 1 → 1/64·256
}

TEST(Landmarks, WorldLandmarksRotateByRoiAngle) {
  std::vector<float> world(117, 0.0f);
  world[0] = 1.0f, world[1] = 0.0f, world[2] = 0.5f;  // landmark 0
  world[3] = 0.0f, world[4] = 2.0f, world[5] = -1.0f;  // landmark 1
  const auto same = decode_world_landmarks(world, Roi{{0.0f, 0.0f}, 1.0f, 0.0f});
  EXPECT_EQ(same[0], Eigen::Vector3f(1.0f, 0.0f, 0.5f));
  const auto w = decode_world_landmarks(world, Roi{{0.0f, 0.0f}, 1.0f, kPi / 2});
  EXPECT_TRUE(w[0].isApprox(Eigen::Vector3f(0.0f, 1.0f, 0.5f), 1e-6f));
  EXPECT_TRUE(w[1].isApprox(Eigen::Vector3f(-2.0f, 0.0f, -1.0f), 1e-6f));
}

TEST(Landmarks, SplitKeeps33BodyAndAux33And34AndGivesTrackingRoi) {
  // Identity ROI (centre 128, side 256, θ 0): image px = crop px.
  const auto ld = ld_3d_with({{32, {1.0f, 2.0f, 3.0f, 0.0f, 0.0f}},
                              {33, {128.0f, 128.0f, 0.0f, 0.0f, 0.0f}},
                              {34, {128.0f, 64.0f, 0.0f, 0.0f, 0.0f}},
                              {35, {9.0f, 9.0f, 9.0f, 0.0f, 0.0f}}});
  std::vector<float> world(117, 0.0f);
  world[32 * 3] = 0.25f;
  const Roi identity{{128.0f, 128.0f}, 256.0f, 0.0f};
  const PoseLandmarks pose = decode_pose_landmarks(ld, world, {}, identity);
  EXPECT_TRUE(pose.body[32].image_px.isApprox(Eigen::Vector3f(1.0f, 2.0f, 3.0f), 1e-6f));
  EXPECT_FLOAT_EQ(pose.world_m[32].x(), 0.25f);
  EXPECT_TRUE(pose.aux[0].image_px.isApprox(Eigen::Vector3f(128.0f, 128.0f, 0.0f), 1e-6f));
  EXPECT_TRUE(pose.aux[1].image_px.isApprox(Eigen::Vector3f(128.0f, 64.0f, 0.0f), 1e-6f));
  const Roi next = tracking_roi(pose);
  EXPECT_TRUE(next.centre_px.isApprox(Eigen::Vector2f(128.0f, 128.0f)));
  EXPECT_FLOAT_EQ(next.side_px, 160.0f);  // 2 · 64 · 1.25
  EXPECT_NEAR(next.rotation_rad, 0.0f, 1e-7f);
}

TEST(Landmarks, WrongLd3dSizeIsModelErrorNamingOutput) {
  try {
    decode_crop_landmarks(std::vector<float>(117));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("ld_3d"), std::string::npos) << e.what();
  }
}

TEST(Landmarks, SegmentationWarpsIntoTheRoiWithZeroOutside) {
  // Left half of the crop is person. θ = π turns it to the right of the ROI centre.
  std::vector<float> mask(256 * 256, 0.0f);
  for (int v = 0; v < 256; ++v)
    for (int u = 0; u < 128; ++u) mask[v * 256 + u] = 1.0f;
  const cv::Mat upright = segmentation_to_image(mask, Roi{{50.0f, 50.0f}, 40.0f, 0.0f}, 100, 120);
  ASSERT_EQ(upright.type(), CV_32FC1);
  ASSERT_EQ(upright.rows, 120);
  EXPECT_NEAR(upright.at<float>(50, 40), 1.0f, 1e-6f);  // inside, left half
  EXPECT_NEAR(upright.at<float>(50, 60), 0.0f, 1e-6f);  // inside, right half
  EXPECT_NEAR(upright.at<float>(50, 20), 0.0f, 1e-6f);  // left of the ROI: BORDER_ZERO
  EXPECT_NEAR(upright.at<float>(10, 40), 0.0f, 1e-6f);  // above the ROI
  const cv::Mat turned = segmentation_to_image(mask, Roi{{50.0f, 50.0f}, 40.0f, kPi}, 100, 120);
  EXPECT_NEAR(turned.at<float>(50, 60), 1.0f, 1e-6f);
  EXPECT_NEAR(turned.at<float>(50, 40), 0.0f, 1e-6f);
  const cv::Mat person = person_mask(upright);
  ASSERT_EQ(person.type(), CV_8UC1);
  EXPECT_EQ(person.at<uint8_t>(50, 40), 255);
  EXPECT_EQ(person.at<uint8_t>(50, 60), 0);
}

}  // namespace
}  // namespace reenact::pose
