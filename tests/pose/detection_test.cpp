// Detector decode, weighted NMS and letterbox on hand-made tensors and images. Expected values are
// computed by hand (sigmoid(2) = 0.880797, sigmoid(1) = 0.731059, sigmoid(0.5) = 0.622459).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "io/core/error.h"
#include "pose/anchors.h"
#include "pose/detection.h"

namespace reenact::pose {
namespace {

constexpr int kCentreAnchor = 1960 + 24 * 6;  // stride-32 cell (3, 3), centre (0.5, 0.5)
constexpr int kCornerAnchor = 1960;           // stride-32 cell (0, 0), centre (1/14, 1/14)

std::vector<float> empty_raw() {
  std::vector<float> raw(2254 * 13, 0.0f);
  for (int i = 0; i < 2254; ++i) raw[i * 13] = -10.0f;  // score 4.5e-5: dropped
  return raw;
}

// Offsets in 224-px units; w = h = 44.8 px (0.2), as the real model always outputs.
void set_row(std::vector<float>& raw, int row, float logit, float dx, float dy, float kp1_dy) {
  float* r = raw.data() + row * 13;
  r[0] = logit;
  r[1] = dx, r[2] = dy, r[3] = 44.8f, r[4] = 44.8f;
  r[5] = dx, r[6] = dy;                  // kp0 at the box centre
  r[7] = dx, r[8] = dy + kp1_dy;         // kp1 above it
  r[9] = dx, r[10] = dy - 22.4f;
  r[11] = dx, r[12] = dy - 33.6f;
}

TEST(Detection, DecodeAddsAnchorToOffsetsOver224) {
  auto raw = empty_raw();
  set_row(raw, kCentreAnchor, 2.0f, 11.2f, -22.4f, -44.8f);
  const auto d = decode_detections(raw);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].score, 0.880797f, 1e-6f);
  EXPECT_NEAR(d[0].centre.x(), 0.55f, 1e-6f);
  EXPECT_NEAR(d[0].centre.y(), 0.40f, 1e-6f);
  EXPECT_NEAR(d[0].size.x(), 0.2f, 1e-6f);
  EXPECT_NEAR(d[0].keypoints[1].y(), 0.2f, 1e-6f);
  EXPECT_NEAR(d[0].keypoints[3].y(), 0.25f, 1e-6f);
}

TEST(Detection, HugeLogitsAreClampedNotNan) {
  auto raw = empty_raw();
  raw[kCentreAnchor * 13] = 1e30f;
  raw[kCornerAnchor * 13] = -1e30f;
  const auto d = decode_detections(raw);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_FLOAT_EQ(d[0].score, 1.0f);
}

TEST(Detection, WeightedNmsMergesOverlapKeepsFarDropsLowScore) {
  auto raw = empty_raw();
  set_row(raw, kCentreAnchor, 2.0f, 0.0f, 0.0f, -44.8f);        // A: centre (0.5, 0.5), kp1 y 0.3
  set_row(raw, kCentreAnchor + 1, 1.0f, 11.2f, 0.0f, -67.2f);   // B: x 0.55 (IoU 0.6), kp1 y 0.2
  set_row(raw, kCentreAnchor + 2, -1.0f, 5.6f, 0.0f, -44.8f);   // score 0.269 < 0.5: never merged
  set_row(raw, kCornerAnchor, 0.5f, 0.0f, 0.0f, -44.8f);        // C: far away, kept on its own
  const auto found = weighted_nms(decode_detections(raw));
  ASSERT_EQ(found.size(), 2u);
  // A ∪ B: weights 0.880797 and 0.731059; x = (0.880797·0.5 + 0.731059·0.55) / 1.611856.
  EXPECT_NEAR(found[0].score, 0.880797f, 1e-6f);  // the best score, not an average
  EXPECT_NEAR(found[0].centre.x(), 0.522678f, 1e-5f);
  EXPECT_NEAR(found[0].centre.y(), 0.5f, 1e-6f);
  EXPECT_NEAR(found[0].keypoints[0].x(), 0.522678f, 1e-5f);
  EXPECT_NEAR(found[0].keypoints[1].y(), 0.254645f, 1e-5f);  // (0.880797·0.3 + 0.731059·0.2) / 1.611856
  EXPECT_NEAR(found[0].size.x(), 0.2f, 1e-6f);
  EXPECT_NEAR(found[1].score, 0.622459f, 1e-6f);
  EXPECT_NEAR(found[1].centre.x(), 1.0f / 14, 1e-6f);
  EXPECT_NEAR(found[1].keypoints[1].y(), 1.0f / 14 - 0.2f, 1e-6f);
}

TEST(Detection, IouOfShiftedSquares) {
  Detection a, b;
  a.centre = {0.5f, 0.5f}, a.size = {0.2f, 0.2f};
  b.centre = {0.55f, 0.5f}, b.size = {0.2f, 0.2f};
  EXPECT_NEAR(box_iou(a, b), 0.03f / 0.05f, 1e-6f);
  b.centre = {0.75f, 0.5f};
  EXPECT_EQ(box_iou(a, b), 0.0f);
}

TEST(Detection, WrongOutputSizeIsModelError) {
  try {
    decode_detections(std::vector<float>(2254 * 12));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("27048"), std::string::npos) << e.what();
  }
}

TEST(Detection, LetterboxRoundTripLandscape) {
  const Letterbox lb = Letterbox::for_image(640, 480);  // square 640: 80 px above and below
  EXPECT_FLOAT_EQ(lb.pad_left, 0.0f);
  EXPECT_FLOAT_EQ(lb.pad_top, 0.125f);
  EXPECT_FLOAT_EQ(lb.pad_bottom, 0.125f);
  const Eigen::Vector2f top = lb.remove(Eigen::Vector2f(0.5f, 0.125f));
  EXPECT_NEAR(top.y(), 0.0f, 1e-7f);
  EXPECT_NEAR(lb.remove(Eigen::Vector2f(0.3f, 0.875f)).y(), 1.0f, 1e-6f);
  const Eigen::Vector2f p(0.3f, 0.7f);
  EXPECT_TRUE(lb.apply(lb.remove(p)).isApprox(p, 1e-6f));
}

TEST(Detection, LetterboxRoundTripPortrait) {
  const Letterbox lb = Letterbox::for_image(480, 640);
  EXPECT_FLOAT_EQ(lb.pad_left, 0.125f);
  EXPECT_FLOAT_EQ(lb.pad_top, 0.0f);
  // Image px (120, 320) = normalised (0.25, 0.5) → square x = 0.25·0.75 + 0.125.
  const Eigen::Vector2f sq = lb.apply(Eigen::Vector2f(0.25f, 0.5f));
  EXPECT_NEAR(sq.x(), 0.3125f, 1e-7f);
  EXPECT_NEAR(sq.y(), 0.5f, 1e-7f);
  EXPECT_TRUE(lb.remove(sq).isApprox(Eigen::Vector2f(0.25f, 0.5f), 1e-6f));
  Detection d;
  d.centre = sq, d.size = {0.15f, 0.2f};
  const Detection img = lb.remove(d);
  EXPECT_NEAR(img.size.x(), 0.2f, 1e-6f);  // 0.15 / 0.75
  EXPECT_NEAR(img.size.y(), 0.2f, 1e-6f);
}

TEST(Detection, InputIsLetterboxedRgbInMinusOneToOne) {
  // 448×224, BGR (10, 100, 200): scale 0.5, 56 rows of padding above and below.
  const cv::Mat bgr(224, 448, CV_8UC3, cv::Scalar(10, 100, 200));
  const DetectorInput in = detector_input(bgr);
  ASSERT_EQ(in.nhwc.size(), 224u * 224u * 3u);
  EXPECT_FLOAT_EQ(in.letterbox.pad_top, 0.25f);
  auto at = [&](int y, int x, int c) { return in.nhwc[(y * 224 + x) * 3 + c]; };
  for (int y : {0, 40, 180, 223}) EXPECT_FLOAT_EQ(at(y, 100, 0), -1.0f) << "padding row " << y;
  for (int y : {60, 112, 160}) {
    EXPECT_NEAR(at(y, 100, 0), 200 / 127.5f - 1, 1e-6f) << "R first, row " << y;
    EXPECT_NEAR(at(y, 100, 1), 100 / 127.5f - 1, 1e-6f);
    EXPECT_NEAR(at(y, 100, 2), 10 / 127.5f - 1, 1e-6f);
  }
}

TEST(Detection, InputOfGrayImageIsInputError) {
  try {
    detector_input(cv::Mat(10, 10, CV_8UC1));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("CV_8UC3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::pose
