// The metrics of the appearance evaluation against hand-computed values and an outside SSIM
// reference, and its error paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/core.hpp>

#include "appearance/evaluation.h"
#include "io/core/error.h"

namespace reenact::appearance {
namespace {

cv::Mat constant(int value, int size = 32) { return cv::Mat(size, size, CV_8UC3, cv::Scalar::all(value)); }

cv::Mat noise(int size, uint64_t seed) {
  cv::Mat m(size, size, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

// A standing figure in a 100 px crop: pelvis at (50, 60), torso 30 px, limbs straight down/out.
BodyKeypoints figure(float arm_dx) {
  BodyKeypoints k;
  const float x = 50, y = 60;
  k.px = {Eigen::Vector2f(x, y),                                                          // pelvis
          {x - 8, y}, {x - 8, y + 20}, {x - 8, y + 40},                                   // right leg
          {x + 8, y}, {x + 8, y + 20}, {x + 8, y + 40},                                   // left leg
          {x, y - 15}, {x, y - 30}, {x, y - 36}, {x, y - 45},                             // spine .. head_top
          {x + 10, y - 30}, {x + 10 + arm_dx, y - 20}, {x + 10 + 2 * arm_dx, y - 10},     // left arm
          {x - 10, y - 30}, {x - 10 - arm_dx, y - 20}, {x - 10 - 2 * arm_dx, y - 10}};    // right arm
  k.visibility.fill(1);
  return k;
}

BodyKeypoints scaled(const BodyKeypoints& k, float s, Eigen::Vector2f shift) {
  BodyKeypoints out = k;
  for (auto& p : out.px) p = p * s + shift;
  return out;
}

TEST(EvalMetrics, PsnrOfConstantImagesIsHandComputed) {
  // MSE = 10² on every channel: 10 log10(255² / 100).
  EXPECT_NEAR(psnr(constant(100), constant(110)), 28.130803608679106, 1e-9);
  EXPECT_TRUE(std::isinf(psnr(constant(7), constant(7))));
}

TEST(EvalMetrics, SsimIsOneForIdenticalAndNegativeForInvertedImages) {
  const cv::Mat a = noise(64, 1);
  EXPECT_NEAR(ssim(a, a), 1.0, 1e-12);
  cv::Mat inverse;
  cv::bitwise_not(a, inverse);
  EXPECT_LT(ssim(a, inverse), -0.9);  // σ_xy = −σ², so the structure term is about −1 everywhere
  // Constant images: σ = 0, only the luminance term (2·100·110 + C1) / (100² + 110² + C1) is left.
  const double c1 = (0.01 * 255) * (0.01 * 255);
  EXPECT_NEAR(ssim(constant(100), constant(110)), (22000 + c1) / (22100 + c1), 1e-9);
}

TEST(EvalMetrics, SsimMatchesWangsValidWindowReference) {
  // Reference: a pure-Python transcription of ssim_index.m (11x11 Gaussian σ = 1.5, 'valid' windows)
  // on the same two formula images, 24 x 20 px (printed 0.9339360296069817).
  cv::Mat a(20, 24, CV_8U), b(20, 24, CV_8U);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 24; ++x) {
      const int v = (x * x * 3 + y * 5 + x * y) % 256;
      a.at<uint8_t>(y, x) = static_cast<uint8_t>(v);
      b.at<uint8_t>(y, x) = static_cast<uint8_t>(std::clamp(v + (x * 17 + y * 29) % 101 - 50, 0, 255));
    }
  EXPECT_NEAR(ssim(a, b), 0.9339360296069817, 1e-9);
  // Colour: the mean over channels (here three equal ones).
  cv::Mat a3, b3;
  cv::merge(std::vector<cv::Mat>{a, a, a}, a3);
  cv::merge(std::vector<cv::Mat>{b, b, b}, b3);
  EXPECT_NEAR(ssim(a3, b3), 0.9339360296069817, 1e-9);
}

TEST(EvalMetrics, MaskedL1CountsTheDilatedMaskOnly) {
  // Truth 51 (= 0.2) on columns 0..9, 0 elsewhere; prediction 0; mask = columns 0..9.
  cv::Mat truth = constant(0, 20), mask(20, 20, CV_8U, cv::Scalar(0));
  truth.colRange(0, 10).setTo(cv::Scalar::all(51));
  mask.colRange(0, 10).setTo(255);
  const cv::Mat pred = constant(0, 20);
  EXPECT_NEAR(masked_l1(pred, truth, mask, 0), 0.2, 1e-12);
  // Dilated by 3 px: columns 0..12, of which 10 differ by 0.2.
  EXPECT_NEAR(masked_l1(pred, truth, mask, 3), 0.2 * 10 / 13, 1e-12);
  EXPECT_NEAR(mean_abs_difference(pred, truth), 0.1, 1e-12);
  EXPECT_TRUE(std::isnan(masked_l1(pred, truth, cv::Mat(20, 20, CV_8U, cv::Scalar(0)), 3)));
}

TEST(EvalMetrics, CompositeOverGreyMixesByAlpha) {
  const cv::Mat bgr = constant(228, 4);
  EXPECT_EQ(composite_over_grey(bgr, cv::Mat(4, 4, CV_8U, cv::Scalar(0))).at<cv::Vec3b>(1, 2), cv::Vec3b(128, 128, 128));
  EXPECT_EQ(composite_over_grey(bgr, cv::Mat(4, 4, CV_8U, cv::Scalar(255))).at<cv::Vec3b>(1, 2), cv::Vec3b(228, 228, 228));
  // α = 0.2: 0.2·228 + 0.8·128 = 148.
  EXPECT_EQ(composite_over_grey(bgr, cv::Mat(4, 4, CV_8U, cv::Scalar(51))).at<cv::Vec3b>(1, 2), cv::Vec3b(148, 148, 148));
}

TEST(EvalMetrics, FlickerRatioComparesConsecutiveFramesOnly) {
  // Prediction steps by 20 per frame, truth by 10: ratio 2. Frames 0, 1, 2, then a gap to 10 whose
  // huge jump must not count.
  const cv::Mat mask(16, 16, CV_8U, cv::Scalar(255));
  const std::vector<cv::Mat> pred{constant(0, 16), constant(20, 16), constant(40, 16), constant(250, 16)};
  const std::vector<cv::Mat> truth{constant(0, 16), constant(10, 16), constant(20, 16), constant(30, 16)};
  EXPECT_NEAR(flicker_ratio(pred, truth, {mask, mask, mask, mask}, {0, 1, 2, 10}), 2.0, 1e-12);
  // Only inside the masks' union: a change outside both masks is not flicker.
  cv::Mat half(16, 16, CV_8U, cv::Scalar(0));
  half.colRange(0, 8).setTo(255);
  cv::Mat p1 = constant(20, 16);
  p1.colRange(8, 16).setTo(cv::Scalar::all(200));
  const auto [p, t] = flicker_terms(constant(0, 16), p1, constant(0, 16), constant(10, 16), half, half);
  EXPECT_NEAR(p, 20.0 / 255, 1e-12);
  EXPECT_NEAR(t, 10.0 / 255, 1e-12);
  EXPECT_TRUE(std::isnan(flicker_ratio(pred, truth, {mask, mask, mask, mask}, {0, 2, 4, 6})));
}

TEST(EvalMetrics, NearestPoseIgnoresPositionAndScale) {
  const BodyKeypoints query = figure(5);
  // Candidate 0: nearly the query's pixels but another arm pose; candidate 1: the query's pose
  // at half the size elsewhere in the crop; candidate 2: a third pose.
  const std::vector<BodyKeypoints> candidates{figure(9), scaled(query, 0.5f, {20, -10}), figure(-5)};
  EXPECT_EQ(nearest_pose(query, candidates), 1);
  EXPECT_EQ(nearest_pose(query, {figure(9), figure(-5)}), 0);
  EXPECT_EQ(nearest_pose(query, {}), -1);
  EXPECT_NEAR(torso_length_px(query), 30.0, 1e-6);
  const auto aligned = aligned_pose(query);
  EXPECT_NEAR(aligned[0].norm(), 0.0, 1e-6);
  EXPECT_NEAR(aligned[10].y(), -1.5, 1e-6);  // head_top 45 px above the pelvis, torso 30 px
}

TEST(EvalMetrics, PoseAgreementUsesTheTwelveSharedJointsInTorsoLengths) {
  const BodyKeypoints joints = figure(5);
  std::array<Eigen::Vector3f, 17> coco;
  for (int k = 0; k < 17; ++k) {
    const int j = kH36mFromCoco[k];
    coco[k] = j >= 0 ? Eigen::Vector3f(joints.px[j].x(), joints.px[j].y(), 0.9f) : Eigen::Vector3f(0, 0, 0.0f);
  }
  coco[9].x() += 15;  // left wrist half a torso off
  coco[16].z() = 0.1f;  // right ankle missed
  const PoseAgreement a = pose_agreement(coco, joints, 0.3);
  EXPECT_EQ(a.detected, 11);
  EXPECT_EQ(a.missed, 1);  // the face keypoints (score 0) are not among the shared ones
  EXPECT_NEAR(a.distance_sum, 0.5, 1e-6);
  // Per part: the wrists carry all the distance, the ankles the miss.
  EXPECT_EQ(std::string(kBodyPartNames[body_part_of_coco(9)]), "wrists");
  EXPECT_EQ(std::string(kBodyPartNames[body_part_of_coco(16)]), "ankles");
  EXPECT_NEAR(a.part_distance_sum[2], 0.5, 1e-6);
  EXPECT_EQ(a.part_detected[2], 2);
  EXPECT_EQ(a.part_detected[5], 1);
  EXPECT_EQ(a.part_missed[5], 1);
  for (int p : {0, 1, 3, 4}) {
    EXPECT_NEAR(a.part_distance_sum[p], 0.0, 1e-6) << kBodyPartNames[p];
    EXPECT_EQ(a.part_detected[p] + a.part_missed[p], 2) << kBodyPartNames[p];
  }
  // COCO left wrist (9) is H36M l_wrist (13), COCO right hip (12) is r_hip (1).
  EXPECT_EQ(kH36mFromCoco[9], 13);
  EXPECT_EQ(kH36mFromCoco[12], 1);
}

TEST(EvalMetrics, JudgeAgreementComparesTheJudgeWithItselfOnTheRealFrame) {
  const BodyKeypoints joints = figure(5);  // torso 30 px
  std::array<Eigen::Vector3f, 17> real, render;
  for (int k = 0; k < 17; ++k) {
    const int j = kH36mFromCoco[k];
    // The judge reads the real frame 6 px right of the conditioning joints: the detectors disagree.
    real[k] = j >= 0 ? Eigen::Vector3f(joints.px[j].x() + 6, joints.px[j].y(), 0.9f) : Eigen::Vector3f(0, 0, 0.9f);
  }
  render = real;
  EXPECT_NEAR(pose_agreement(render, joints, 0.3).distance_sum / 12, 0.2, 1e-6);  // vs the conditioning
  PoseAgreement same = judge_agreement(render, real, joints, 0.3);
  EXPECT_EQ(same.detected, 12);  // the 12 body keypoints only, not the face's
  EXPECT_NEAR(same.distance_sum, 0.0, 1e-9);
  render[9].y() += 15;    // left wrist half a torso off
  render[16].z() = 0.1f;  // right ankle missed on the render
  real[15].z() = 0.1f;    // left ankle not found on the real frame: not counted at all
  const PoseAgreement a = judge_agreement(render, real, joints, 0.3);
  EXPECT_EQ(a.detected, 10);
  EXPECT_EQ(a.missed, 1);
  EXPECT_NEAR(a.distance_sum, 0.5, 1e-6);
}

TEST(EvalOptions, BadScoreThresholdIsConfigErrorNamingField) {
  AppearanceEvalOptions o;
  o.min_keypoint_score = 1.5;
  try {
    o.validate();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_NE(std::string(e.what()).find("min_keypoint_score = 1.5"), std::string::npos) << e.what();
  }
}

TEST(EvalAppearance, DatasetWithoutHeldOutFramesIsInputError) {
  PersonDataset data;
  data.crop_size = 32;
  data.videos.push_back({"a.mp4", 64, 64, 25});
  for (int i = 0; i < 3; ++i) {
    PersonFrame f;
    f.frame = i;
    f.image = constant(100);
    f.mask = cv::Mat(32, 32, CV_8U, cv::Scalar(255));
    data.frames.push_back(f);
  }
  try {
    evaluate_appearance({}, data, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("held-out"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::appearance
