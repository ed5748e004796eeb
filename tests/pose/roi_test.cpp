// ROI from two alignment points, the crop ↔ image affine and the crop itself, against hand-derived
// values. θ: image y points down, so "kp1 straight above kp0" is dy < 0 and gives
// θ = π/2 − atan2(+, 0) = 0; to the right atan2(0, +) = 0 gives θ = π/2; to the left atan2(0, −) = π
// gives −π/2; below atan2(−, 0) = −π/2 gives π, which wraps to −π.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/core.hpp>

#include "io/core/error.h"
#include "pose/roi.h"

namespace reenact::pose {
namespace {

constexpr float kPi = 3.14159265f;

TEST(Roi, KeypointAboveIsUpright) {
  const Roi roi = roi_from_alignment({100.0f, 200.0f}, {100.0f, 100.0f});
  EXPECT_NEAR(roi.rotation_rad, 0.0f, 1e-7f);
  EXPECT_FLOAT_EQ(roi.side_px, 250.0f);  // 2 · 100 · 1.25
  EXPECT_EQ(roi.centre_px, Eigen::Vector2f(100.0f, 200.0f));
}

TEST(Roi, KeypointRightIsPlusHalfPiAndCropUpPointsRight) {
  const Roi roi = roi_from_alignment({100.0f, 200.0f}, {200.0f, 200.0f});
  EXPECT_NEAR(roi.rotation_rad, kPi / 2, 1e-6f);
  // The crop's top centre (128, 0) lies half a side towards kp1.
  const Eigen::Vector2f top = crop_point_to_image(roi, {128.0f, 0.0f});
  EXPECT_NEAR(top.x(), 225.0f, 1e-4f);
  EXPECT_NEAR(top.y(), 200.0f, 1e-4f);
}

TEST(Roi, KeypointLeftIsMinusHalfPi) {
  EXPECT_NEAR(roi_from_alignment({100.0f, 200.0f}, {0.0f, 200.0f}).rotation_rad, -kPi / 2, 1e-6f);
}

TEST(Roi, KeypointBelowWrapsToMinusPi) {
  const Roi roi = roi_from_alignment({100.0f, 200.0f}, {100.0f, 300.0f});
  EXPECT_NEAR(std::fabs(roi.rotation_rad), kPi, 1e-6f);
  EXPECT_GE(roi.rotation_rad, -kPi - 1e-6f);
  EXPECT_LT(roi.rotation_rad, kPi);
}

TEST(Roi, WrapAngleIsHalfOpen) {
  EXPECT_NEAR(wrap_angle(3 * kPi / 2), -kPi / 2, 1e-6f);
  EXPECT_NEAR(wrap_angle(-3 * kPi / 2), kPi / 2, 1e-6f);
  EXPECT_NEAR(wrap_angle(0.25f), 0.25f, 1e-7f);
}

TEST(Roi, CropCornerMapsToRectCornerAndInverseRoundTrips) {
  const Roi roi{{300.0f, 200.0f}, 512.0f, 0.3f};
  const Eigen::Vector2f centre = crop_point_to_image(roi, {128.0f, 128.0f});
  EXPECT_TRUE(centre.isApprox(roi.centre_px, 1e-6f));
  const Roi upright{{300.0f, 200.0f}, 512.0f, 0.0f};
  EXPECT_TRUE(crop_point_to_image(upright, {0.0f, 0.0f}).isApprox(Eigen::Vector2f(44.0f, -56.0f), 1e-6f));
  const Affine2x3 fwd = crop_to_image(roi), inv = image_to_crop(roi);
  const Eigen::Vector2f p(17.0f, 230.0f);
  const Eigen::Vector2f q = fwd.leftCols<2>() * p + fwd.col(2);
  EXPECT_TRUE((inv.leftCols<2>() * q + inv.col(2)).isApprox(p, 1e-5f));
}

TEST(Roi, FromDetectionUsesKeypointsZeroAndOneInPixels) {
  Detection d;
  d.keypoints[0] = {0.5f, 0.5f};
  d.keypoints[1] = {0.5f, 0.25f};
  const Roi roi = roi_from_detection(d, 640, 400);  // kp0 (320, 200), kp1 (320, 100)
  EXPECT_TRUE(roi.centre_px.isApprox(Eigen::Vector2f(320.0f, 200.0f)));
  EXPECT_FLOAT_EQ(roi.side_px, 250.0f);
  EXPECT_NEAR(roi.rotation_rad, 0.0f, 1e-7f);
}

// B = x, G = y, R = 77: every pixel names itself.
cv::Mat coordinate_image() {
  cv::Mat bgr(160, 200, CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(x, y, 77);
  return bgr;
}

// Crop pixel (u, v) as (R, G, B) · 255.
Eigen::Vector3f crop_rgb(const std::vector<float>& c, int size, int u, int v) {
  const float* p = c.data() + (v * size + u) * 3;
  return Eigen::Vector3f(p[0], p[1], p[2]) * 255.0f;
}

TEST(Roi, UprightCropIsAShiftedWindowInRgb) {
  // side 128 on a 128 crop: scale 1, crop (u, v) = image (u + 36, v + 16).
  const Roi roi{{100.0f, 80.0f}, 128.0f, 0.0f};
  const auto c = crop(coordinate_image(), roi, 128);
  ASSERT_EQ(c.size(), 128u * 128u * 3u);
  for (auto [u, v] : {std::pair{0, 0}, {10, 20}, {127, 100}}) {
    const Eigen::Vector3f rgb = crop_rgb(c, 128, u, v);
    EXPECT_NEAR(rgb[0], 77.0f, 1e-3f);
    EXPECT_NEAR(rgb[1], v + 16.0f, 1e-3f) << u << "," << v;
    EXPECT_NEAR(rgb[2], u + 36.0f, 1e-3f) << u << "," << v;
    const Eigen::Vector2f img = crop_point_to_image(roi, Eigen::Vector2f(u, v), 128);
    EXPECT_NEAR(img.x(), u + 36.0f, 1e-4f);
  }
}

TEST(Roi, QuarterTurnCropSamplesRotatedPixels) {
  // θ = π/2: crop (u, v) = centre + R·(u − 64, v − 64) = (164 − v, 16 + u).
  const Roi roi{{100.0f, 80.0f}, 128.0f, kPi / 2};
  const auto c = crop(coordinate_image(), roi, 128);
  for (auto [u, v] : {std::pair{10, 20}, {64, 64}, {100, 3}}) {
    const Eigen::Vector3f rgb = crop_rgb(c, 128, u, v);
    EXPECT_NEAR(rgb[2], 164.0f - v, 1e-3f) << u << "," << v;
    EXPECT_NEAR(rgb[1], 16.0f + u, 1e-3f) << u << "," << v;
    const Eigen::Vector2f img = crop_point_to_image(roi, Eigen::Vector2f(u, v), 128);
    EXPECT_NEAR(img.x(), 164.0f - v, 1e-4f);
    EXPECT_NEAR(img.y(), 16.0f + u, 1e-4f);
  }
}

TEST(Roi, CropOutsideTheImageReplicatesTheBorder) {
  const Roi roi{{10.0f, 10.0f}, 128.0f, 0.0f};  // crop (u, v) = image (u − 54, v − 54)
  const auto c = crop(coordinate_image(), roi, 128);
  EXPECT_NEAR(crop_rgb(c, 128, 0, 0)[2], 0.0f, 1e-3f);
  const Eigen::Vector3f top = crop_rgb(c, 128, 69, 0);  // image (15, −54) → row 0
  EXPECT_NEAR(top[2], 15.0f, 1e-3f);
  EXPECT_NEAR(top[1], 0.0f, 1e-3f);
}

TEST(Roi, CropOfFloatImageIsInputError) {
  try {
    crop(cv::Mat(10, 10, CV_32FC3), Roi{{5.0f, 5.0f}, 10.0f, 0.0f});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
  }
}

}  // namespace
}  // namespace reenact::pose
