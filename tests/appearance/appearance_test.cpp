// The appearance stage's units on real frames: stickman drawing against hand-placed keypoints,
// crop -> paste round trip, box smoothing, KL and the dual step, the BlazePose perceptual features
// (differentiable), model save -> load, and the resolution check.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/detail/batch.h"
#include "appearance/look_loss.h"
#include "appearance/perceptual_loss.h"
#include "appearance/person_crop.h"
#include "appearance/stickman.h"
#include "appearance/trainer.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"
#include "io/video/video_reader.h"
#include "pose/pose_models.h"
#include "tests/support/test_support.h"

namespace reenact::appearance {
namespace {

using namespace reenact::h36m;
namespace fs = std::filesystem;

// A person standing in a T-pose, facing the camera (their right on the image's left), in a 128 px crop.
BodyKeypoints t_pose() {
  BodyKeypoints k;
  auto set = [&](int j, float x, float y) { k.px[j] = {x, y}, k.visibility[j] = 1; };
  set(kPelvis, 64, 70), set(kRHip, 56, 70), set(kLHip, 72, 70), set(kRKnee, 56, 90), set(kLKnee, 72, 90);
  set(kRAnkle, 56, 110), set(kLAnkle, 72, 110), set(kSpine, 64, 55), set(kThorax, 64, 40), set(kNeckNose, 64, 30);
  set(kHeadTop, 64, 20), set(kRShoulder, 52, 40), set(kLShoulder, 76, 40), set(kRElbow, 36, 40);
  set(kLElbow, 92, 40), set(kRWrist, 20, 40), set(kLWrist, 108, 40);
  return k;
}

TEST(Stickman, LimbsTorsoAndHeadInTheirChannels) {
  const cv::Mat s = draw_stickman(t_pose(), 128, StickmanOptions{});
  ASSERT_EQ(s.type(), CV_8UC3);
  auto at = [&](int x, int y) { return s.at<cv::Vec3b>(y, x); };
  EXPECT_EQ(at(28, 40), cv::Vec3b(255, 0, 0));  // right forearm: channel 0 only
  EXPECT_EQ(at(100, 40), cv::Vec3b(0, 255, 0)); // left forearm: channel 1 only
  EXPECT_EQ(at(56, 100)[0], 255);               // right shin
  EXPECT_EQ(at(64, 55)[2], 255);                // inside the torso polygon
  EXPECT_EQ(at(64, 55)[0], 0);
  EXPECT_EQ(at(64, 25), cv::Vec3b(127, 127, 0));// head line, half intensity in both limb channels
  EXPECT_EQ(at(28, 45), cv::Vec3b(0, 0, 0));    // 5 px off a 3 px line
  EXPECT_EQ(at(10, 10), cv::Vec3b(0, 0, 0));
  StickmanOptions four;
  four.channels = 4;
  const cv::Mat s4 = draw_stickman(t_pose(), 128, four);
  ASSERT_EQ(s4.channels(), 4);
  EXPECT_EQ(s4.at<cv::Vec4b>(25, 64), cv::Vec4b(0, 0, 0, 255));
}

TEST(Stickman, LineWidthScalesWithTheImage) {
  BodyKeypoints k = t_pose();
  for (auto& p : k.px) p *= 2;
  const cv::Mat s = draw_stickman(k, 256, StickmanOptions{});  // 6 px lines
  EXPECT_EQ(s.at<cv::Vec3b>(80 + 2, 56)[0], 255);
  EXPECT_EQ(s.at<cv::Vec3b>(80 + 5, 56)[0], 0);
}

TEST(Stickman, MirroredSwapsSidesAndFlipsX) {
  const BodyKeypoints m = t_pose().mirrored(128);
  // The right wrist of the mirror image is where the left wrist was, reflected.
  EXPECT_FLOAT_EQ(m.px[kRWrist].x(), 127 - 108.0f);
  EXPECT_FLOAT_EQ(m.px[kLWrist].x(), 127 - 20.0f);
  EXPECT_FLOAT_EQ(m.px[kHeadTop].x(), 127 - 64.0f);
  // Drawn and flipped back, the mirror image is the original with the limb channels swapped (a
  // mirrored person's visual right arm is its left one).
  cv::Mat a = draw_stickman(t_pose(), 128, {}), flipped;
  cv::flip(draw_stickman(m, 128, {}), flipped, 1);
  std::vector<cv::Mat> c;
  cv::split(a, c);
  std::swap(c[0], c[1]);
  cv::merge(c, a);
  EXPECT_GT(test::psnr(a, flipped), 30);
}

TEST(PersonCrop, CropThenPasteIsWithinOnePixel) {
  io::VideoReader reader(test::data_file("videos/romp_sample_video2_aerobics.mp4"));
  io::Frame f;
  ASSERT_TRUE(reader.read(f));
  // A bright dot on the real frame; its centroid must come back where it was.
  cv::Mat frame = f.bgr.clone();
  const cv::Point2d dot(1003.4, 511.7);
  // (large enough that the 5.5x downsampling of the crop does not alias it)
  cv::circle(frame, cv::Point(int(dot.x * 16), int(dot.y * 16)), 30 * 16, cv::Scalar(0, 255, 0), cv::FILLED, cv::LINE_AA, 4);
  const CropBox box{960.3, 540.8, 700.0};
  const cv::Mat crop = crop_image(frame, box, 128);
  cv::Mat back(frame.size(), CV_8UC3, cv::Scalar::all(0));
  paste_crop(back, crop, cv::Mat(128, 128, CV_8U, cv::Scalar(255)), box);
  auto centroid = [&](const cv::Mat& img) {
    cv::Mat green;
    cv::inRange(img, cv::Scalar(0, 200, 0), cv::Scalar(80, 255, 80), green);
    const cv::Moments m = cv::moments(green(cv::Rect(950, 450, 110, 120)), true);
    return cv::Point2d(950 + m.m10 / m.m00, 450 + m.m01 / m.m00);
  };
  const cv::Point2d a = centroid(frame), b = centroid(back);
  EXPECT_LT(std::hypot(a.x - b.x, a.y - b.y), 1.0) << a << " vs " << b;
  // Keypoints make the same round trip exactly.
  const BodyKeypoints k = to_image(to_crop(t_pose(), box, 128), box, 128);
  for (int j = 0; j < 17; ++j) EXPECT_NEAR((k.px[j] - t_pose().px[j]).norm(), 0, 1e-3);
  // A keypoint lands on the crop pixel that shows it.
  const BodyKeypoints in_crop = to_crop(BodyKeypoints{{Eigen::Vector2f(float(dot.x), float(dot.y))}, {}}, box, 128);
  const cv::Vec3b c = crop.at<cv::Vec3b>(int(std::lround(in_crop.px[0].y())), int(std::lround(in_crop.px[0].x())));
  EXPECT_GT(c[1], 200);
}

TEST(PersonCrop, BoxCoversThePoseAndSmoothingFillsGaps) {
  const CropBox b = crop_box_for(t_pose(), {});
  EXPECT_NEAR(b.cx, 64, 1e-9);
  EXPECT_NEAR(b.cy, 65, 1e-9);
  EXPECT_NEAR(b.side_px, 1.3 * 90, 1e-9);  // the longer side: 88 px wide, 90 px tall
  std::vector<std::optional<CropBox>> raw = {CropBox{0, 0, 10}, std::nullopt, CropBox{10, 0, 30}, std::nullopt};
  CropOptions none;
  none.smoothing_s = 0;
  const auto filled = smooth_boxes(raw, 25, none);
  EXPECT_DOUBLE_EQ(filled[1].cx, 0);   // ties go to the earlier frame
  EXPECT_DOUBLE_EQ(filled[3].side_px, 30);
  CropOptions three;
  three.smoothing_s = 2 / 25.0;  // half window = round(2 / 2) = 1 frame each side
  const auto smoothed = smooth_boxes(raw, 25, three);
  EXPECT_NEAR(smoothed[1].cx, (0 + 0 + 10) / 3.0, 1e-9);
  EXPECT_NEAR(smoothed[0].cx, 0, 1e-9);
}

// A smoothed box that lags the body is grown and moved just enough to keep the keypoints 10 % of
// their extent inside; one that holds them is left alone.
TEST(PersonCrop, EncloseKeepsTheBodyInsideALaggingBox) {
  const BodyKeypoints pose = t_pose();  // x 20..108, y 20..110
  const CropBox fits = crop_box_for(pose, {});
  const CropBox same = enclose(fits, pose, 0.1);
  EXPECT_DOUBLE_EQ(same.cx, fits.cx);
  EXPECT_DOUBLE_EQ(same.cy, fits.cy);
  EXPECT_DOUBLE_EQ(same.side_px, fits.side_px);
  // A box of the right size 40 px too low: its top would cut the head. It moves up, no bigger.
  const CropBox low{fits.cx, fits.cy + 40, fits.side_px};
  const CropBox up = enclose(low, pose, 0.1);
  EXPECT_NEAR(up.side_px, fits.side_px, 1e-9);
  EXPECT_NEAR(up.cy - up.side_px / 2, 20 - 9.0, 1e-9);  // the head's margin: 0.1 x 90 px
  EXPECT_NEAR(up.cx, fits.cx, 1e-9);
  // A box too small for the body (it shrank ahead of it): grown to the body with its margin.
  const CropBox small{64, 65, 60};
  const CropBox grown = enclose(small, pose, 0.1);
  EXPECT_NEAR(grown.side_px, 90 + 2 * 9.0, 1e-9);
  for (const Eigen::Vector2f& p : pose.px) {
    EXPECT_GE(p.y() - (grown.cy - grown.side_px / 2), 9 - 1e-6);
    EXPECT_GE((grown.cy + grown.side_px / 2) - p.y(), 9 - 1e-6);
    EXPECT_GE(p.x() - (grown.cx - grown.side_px / 2), 9 - 1e-6);
    EXPECT_GE((grown.cx + grown.side_px / 2) - p.x(), 9 - 1e-6);
  }
}

// Two frames of one person in `size` px crops: images from `image()`, a copy of `mask`, the T-pose.
PersonDataset two_frames(int size, const std::function<cv::Mat()>& image, const cv::Mat& mask) {
  PersonDataset d;
  d.crop_size = size;
  d.videos = {{"v.mp4", 2 * size, 2 * size, 25}};
  for (int i = 0; i < 2; ++i) {
    PersonFrame f;
    f.image = image();
    f.mask = mask.clone();
    f.joints = t_pose();
    for (auto& p : f.joints.px) p *= size / 128.0f;
    d.frames.push_back(f);
  }
  return d;
}

TEST(PairBatch, AugmentationMirrorsThePairAndLeavesTheDatasetAlone) {
  cv::Mat mask = cv::Mat::zeros(32, 32, CV_8U);
  mask.colRange(0, 8).setTo(255);
  PersonDataset d = two_frames(32, [] {
    cv::Mat m(32, 32, CV_8UC3);
    cv::randu(m, 0, 255);
    return m;
  }, mask);
  const cv::Mat before = d.frames[0].image.clone();
  detail::Augment flip;
  flip.flip = true, flip.gain = 1.1f;
  const detail::PairBatch b = detail::make_pair_batch(d, {{0, 1}}, {flip}, AppearanceOptions{});
  EXPECT_EQ(cv::norm(before, d.frames[0].image, cv::NORM_INF), 0);  // the shared frame is untouched
  EXPECT_EQ(cv::countNonZero(d.frames[0].mask.colRange(0, 8)), 8 * 32);
  // The batch's mask is mirrored: the person's columns are now on the right.
  EXPECT_NEAR(b.target_mask[0][0].narrow(1, 24, 8).mean().item<float>(), 1.0f, 1e-6);
  EXPECT_NEAR(b.target_mask[0][0].narrow(1, 0, 8).mean().item<float>(), 0.0f, 1e-6);
  // Joints mirrored with their labels: the right wrist sits where the left one was, reflected.
  EXPECT_NEAR((b.target_joints[0][2 * kRWrist].item<float>() + 1) / 2 * 32, 31 - 108 / 4.0f, 1e-4);
}

// The hue_stretch.yaml augmentations: a stretch moves image, mask and joints alike (each frame by its
// own factors), and a hue turn changes the colour of both frames.
TEST(PairBatch, StretchMovesImageMaskAndJointsTogetherAndHueTurnsBothFrames) {
  cv::Mat mask = cv::Mat::zeros(128, 128, CV_8U);
  mask(cv::Rect(48, 16, 32, 96)).setTo(255);  // columns 48..79
  const PersonDataset d = two_frames(128, [] { return cv::Mat(128, 128, CV_8UC3, cv::Scalar(40, 40, 200)); }, mask);  // red (BGR)
  detail::Augment a;
  a.target_stretch = {1.25f, 1.0f}, a.appearance_stretch = {0.8f, 1.1f}, a.hue_deg = 120;
  const detail::PairBatch b = detail::make_pair_batch(d, {{0, 1}}, {a}, AppearanceOptions{});
  // Mask columns 48..79 about the centre 64, x 1.25: 44..84.
  const torch::Tensor cols = b.target_mask[0][0].mean(0);
  EXPECT_GT(cols[46].item<float>(), 0.3f);
  EXPECT_NEAR(cols[42].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(cols[86].item<float>(), 0.0f, 1e-6);
  // Joints: x' = 64 + 1.25 (x - 64); the appearance frame's by its own factors.
  EXPECT_NEAR((b.target_joints[0][2 * kRWrist].item<float>() + 1) / 2 * 128, 64 + 1.25f * (20 - 64), 1e-3);
  EXPECT_NEAR((b.target_joints[0][2 * kRAnkle + 1].item<float>() + 1) / 2 * 128, 110, 1e-3);
  EXPECT_NEAR((b.appearance_joints[0][2 * kRWrist].item<float>() + 1) / 2 * 128, 64 + 0.8f * (20 - 64), 1e-3);
  EXPECT_NEAR((b.appearance_joints[0][2 * kRAnkle + 1].item<float>() + 1) / 2 * 128, 64 + 1.1f * (110 - 64), 1e-3);
  // The stickman is drawn from the stretched joints: its right wrist line reaches x = 9, not 20.
  EXPECT_GT(b.target_stickman[0][0][40][10].item<float>(), 0.5f);
  // Red turned by 120°: green in both frames (centre pixel, [-1, 1] RGB).
  for (const torch::Tensor& img : {b.target, b.appearance}) {
    const float r = img[0][0][64][64].item<float>(), g = img[0][1][64][64].item<float>();
    EXPECT_GT(g, r + 0.5f);
  }
}

TEST(Objective, KlOfKnownGaussiansAndDualStep) {
  Posterior q;
  q.mean = {torch::zeros({2, 3, 4, 4}), torch::ones({2, 3, 8, 8})};
  q.log_sigma = {torch::zeros({2, 3, 4, 4}), torch::zeros({2, 3, 8, 8})};
  const torch::Tensor kl = q.kl();
  ASSERT_EQ(kl.sizes(), torch::IntArrayRef({2}));
  EXPECT_NEAR(kl[0].item<double>(), 0.5 * 3 * 64, 1e-4);  // (m² + s² − 1)/2 − log s = 1/2 per dim
  q.mean = {torch::zeros({1, 1, 1, 1})};
  q.log_sigma = {torch::full({1, 1, 1, 1}, std::log(2.0))};
  EXPECT_NEAR(q.kl().item<double>(), 0.5 * (4 - 1) - std::log(2.0), 1e-5);
  EXPECT_DOUBLE_EQ(dual_step(0.5, 1500, 1000, 1e-4), 0.55);  // over budget: γ grows
  EXPECT_DOUBLE_EQ(dual_step(0.01, 0, 1000, 1e-4), 0.0);     // never below 0
}

AppearanceOptions tiny_options() {
  AppearanceOptions o;
  o.network.resolution = 32;
  o.network.base_channels = 8;
  o.network.max_channels = 16;
  o.network.blocks_per_scale = 1;
  o.objective.perceptual = PerceptualNet::kNone;
  o.validate();
  return o;
}

// The look term's statistics: per part mean and spread of RGB under the part's weights.
TEST(LookLoss, ComparesPartColoursNotPixelsAndTrainsTheRenderOnly) {
  // A 16 px image, red on the left half, blue on the right; parts: left half, right half, and a
  // 3-pixel part (below min_pixels: left out).
  auto halves = [](bool red_left) {
    torch::Tensor img = torch::zeros({1, 3, 16, 16});
    img[0][red_left ? 0 : 2].narrow(1, 0, 8).fill_(1);
    img[0][red_left ? 2 : 0].narrow(1, 8, 8).fill_(1);
    return img;
  };
  torch::Tensor parts = torch::zeros({1, 3, 16, 16});
  parts[0][0].narrow(1, 0, 8).fill_(1);
  parts[0][1].narrow(1, 8, 8).fill_(1);
  parts[0][2][0].narrow(0, 0, 3).fill_(1);
  const PartColours c = part_colours(halves(true), parts);
  EXPECT_NEAR(c.stats[0][0][0].item<float>(), 1, 1e-6);  // left: mean red 1, blue 0
  EXPECT_NEAR(c.stats[0][0][2].item<float>(), 0, 1e-6);
  EXPECT_NEAR(c.stats[0][1][2].item<float>(), 1, 1e-6);  // right: blue
  EXPECT_LT(c.stats[0][0][3].item<float>(), 2e-3);       // flat: spread ~0
  EXPECT_EQ(c.valid[0][2].item<float>(), 0);
  // Same look: 0. Colours of the two parts exchanged: 4 of the 6 stats of each part off by 1 ...
  EXPECT_NEAR(look_loss(halves(true), parts, halves(true), parts).item<float>(), 0, 1e-6);
  torch::Tensor render = halves(false).requires_grad_(true);
  const torch::Tensor l = look_loss(render, parts, halves(true), parts);
  EXPECT_NEAR(l.item<float>(), 2.0 / 6, 1e-3);
  // ... and the pose does not matter: the same look in another layout (parts moved with it) is 0.
  const torch::Tensor moved_parts = parts.index({torch::indexing::Slice(), torch::tensor({1, 0, 2})});
  EXPECT_NEAR(look_loss(halves(false), moved_parts, halves(true), parts).item<float>(), 0, 1e-6);
  // Gradients reach the render where a valid part is, and nothing else.
  l.backward();
  EXPECT_GT(render.grad().abs().sum().item<float>(), 0);
  torch::Tensor a = halves(true).requires_grad_(true);
  look_loss(halves(false).requires_grad_(true), parts, a, parts).backward();
  EXPECT_FALSE(a.grad().defined());
  // Half-covered part (a soft weight): the weighted mean.
  torch::Tensor soft = torch::zeros({1, 1, 16, 16});
  soft[0][0].fill_(0.5);
  EXPECT_NEAR(part_colours(halves(true), soft).stats[0][0][0].item<float>(), 0.5, 1e-6);
}

// Two people (person 0 in red, person 1 in blue), four frames each, T-poses in 32 px crops.
PersonDataset two_people() {
  PersonDataset d;
  d.crop_size = 32;
  d.videos = {{"red.mp4", 64, 64, 25}, {"blue.mp4", 64, 64, 25}};
  cv::Mat mask = cv::Mat::zeros(32, 32, CV_8U);
  mask(cv::Rect(4, 4, 24, 26)).setTo(255);
  for (int p = 0; p < 2; ++p)
    for (int i = 0; i < 4; ++i) {
      PersonFrame f;
      f.person = p, f.frame = i, f.pts_s = i;
      f.image = cv::Mat(32, 32, CV_8UC3, p == 0 ? cv::Scalar(30, 30, 220) : cv::Scalar(220, 60, 30));
      f.mask = mask.clone();
      f.joints = t_pose();
      for (auto& q : f.joints.px) q *= 32 / 128.0f;
      d.frames.push_back(f);
    }
  return d;
}

// With the look term alone (no L1, no alpha), a swap render can only get the asked-for colours
// through the appearance code: the term must fall.
TEST(LookLoss, TrainingUsesItWithTwoPeopleAndLowersIt) {
  AppearanceOptions o;
  o.network.resolution = 32, o.network.base_channels = 8, o.network.max_channels = 16, o.network.blocks_per_scale = 1;
  o.objective.perceptual = PerceptualNet::kNone;
  o.objective.regressor_weight = 0;
  o.objective.look_weight = 1, o.objective.look_pairs = 4;
  o.objective.l1_weight = 0, o.objective.alpha_weight = 0;  // the look term alone
  o.training.batch = 4, o.training.steps = 60, o.training.eval_every = 0, o.training.grid_every = 0;
  o.training.lr = 3e-3;
  o.training.augment_color = 0;
  o.validate();
  TrainerSettings s;
  s.record_every = 10;
  torch::manual_seed(0);
  const TrainResult r = train_appearance(AppearanceModel::create(o), two_people(), s, {});
  ASSERT_EQ(r.history.size(), 6u);
  EXPECT_GT(r.history.front().look, 0);
  EXPECT_LT(r.history.back().look, 0.5 * r.history.front().look);
  // One person: nothing to swap with, the term stays 0.
  PersonDataset one = two_people();
  one.frames.resize(4);
  one.videos.resize(1);
  o.training.steps = 5;
  const TrainResult single = train_appearance(AppearanceModel::create(o), one, s, {});
  ASSERT_EQ(single.history.size(), 1u);
  EXPECT_EQ(single.history[0].look, 0);
}

TEST(AppearanceModelFile, SaveLoadGivesTheSameOutput) {
  torch::manual_seed(3);
  AppearanceModel m = AppearanceModel::create(tiny_options());
  m.trained_on = {"clip.mp4"};
  m.steps_trained = 7;
  m.eval();
  const torch::Tensor img = torch::rand({2, 3, 32, 32}) * 2 - 1, stick = torch::rand({2, 3, 32, 32});
  torch::NoGradGuard no_grad;
  const torch::Tensor before = m.net->decode(stick, m.net->encode(img, stick).sample(false));
  test::TempDir tmp;
  save_appearance_model(m, tmp.file("m.pt"));
  EXPECT_TRUE(test::part_files(tmp.path()).empty());
  AppearanceModel back = load_appearance_model(tmp.file("m.pt"));
  EXPECT_EQ(back.trained_on, m.trained_on);
  EXPECT_EQ(back.steps_trained, 7);
  EXPECT_EQ(to_yaml(back.options), to_yaml(m.options));
  const torch::Tensor after = back.net->decode(stick, back.net->encode(img, stick).sample(false));
  EXPECT_TRUE(torch::equal(before, after));
  ASSERT_EQ(after.sizes(), torch::IntArrayRef({2, 4, 32, 32}));
}

// Channels-last activations (the trainer's choice on AVX-512 CPUs) are a speed choice only: the
// same outputs, posterior and gradients as NCHW, and NCHW tensors leave the network.
TEST(VUNet, ChannelsLastTrainsTheSameNumbersAsNchw) {
  AppearanceOptions o = tiny_options();
  o.network.dropout = 0;  // the fused dropout's mask follows the memory order
  torch::manual_seed(4);
  VUNet a(o);
  VUNet b(o);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : b->named_parameters()) p.value().copy_(a->named_parameters()[p.key()]);
  }
  b->set_channels_last(true);
  const torch::Tensor img = torch::rand({2, 3, 32, 32}) * 2 - 1, stick = torch::rand({2, 3, 32, 32});
  std::vector<torch::Tensor> out, kl;
  for (VUNet* net : {&a, &b}) {
    (*net)->train();
    const Posterior q = (*net)->encode(img, stick);
    out.push_back((*net)->decode(stick, q.sample(false)));
    kl.push_back(q.kl());
    EXPECT_TRUE(out.back().is_contiguous());
    if (net == &b) EXPECT_TRUE(q.mean[0].is_contiguous());
    (out.back().abs().mean() + 1e-3 * kl.back().mean()).backward();
  }
  EXPECT_LT((out[0] - out[1]).abs().max().item<double>(), 1e-5);
  EXPECT_LT((kl[0] - kl[1]).abs().max().item<double>(), 1e-3);
  for (auto& p : b->named_parameters()) {
    const torch::Tensor ga = a->named_parameters()[p.key()].grad(), gb = p.value().grad();
    ASSERT_TRUE(ga.defined() && gb.defined()) << p.key();
    EXPECT_LT((ga - gb).abs().max().item<double>(), 1e-5 + 1e-4 * ga.abs().max().item<double>()) << p.key();
  }
}

// As for behavior models (fuzzing found it there): options that ask for a far bigger network than the
// file's weights stop while it is being built, with a model error.
TEST(AppearanceModelFile, OptionsBiggerThanTheWeightsFailBeforeTheyAreAllocated) {
  test::TempDir tmp;
  AppearanceModel m = AppearanceModel::create(tiny_options());
  m.options.network.base_channels = 512, m.options.network.max_channels = 1024;
  save_appearance_model(m, tmp.file("big.pt"));
  try {
    load_appearance_model(tmp.file("big.pt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("more memory"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(load_appearance_model(default_appearance_model_path()));
}

TEST(AppearanceModelFile, WrongFilesAndResolutionsAreModelErrors) {
  test::TempDir tmp;
  auto code_of = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.code();
    }
    return ErrorCode::kInternal;
  };
  EXPECT_EQ(code_of([&] { load_appearance_model(tmp.file("missing.pt")); }), ErrorCode::kModel);
  std::ofstream(tmp.file("junk.pt")) << "not a model";
  EXPECT_EQ(code_of([&] { load_appearance_model(tmp.file("junk.pt")); }), ErrorCode::kModel);
  // The right kind with entries of the wrong type: a model error, not libtorch's IValue assert.
  for (const bool string_version : {true, false}) {
    torch::serialize::OutputArchive a;
    a.write("format", c10::IValue(std::string("reenact-appearance-model")));
    a.write("version", string_version ? c10::IValue(std::string("1")) : c10::IValue(int64_t{1}));
    a.write("options", c10::IValue(int64_t{7}));
    a.save_to(tmp.file("typed.pt"));
    std::string what;
    EXPECT_EQ(code_of([&] {
                try {
                  load_appearance_model(tmp.file("typed.pt"));
                } catch (const Error& e) {
                  what = e.what();
                  throw;
                }
              }),
              ErrorCode::kModel);
    EXPECT_NE(what.find("damaged appearance model"), std::string::npos) << what;
    EXPECT_NE(what.find("typed.pt"), std::string::npos) << what;
  }
  const AppearanceModel m = AppearanceModel::create(tiny_options());
  EXPECT_EQ(code_of([&] { require_resolution(m, 64, "the data", "test"); }), ErrorCode::kModel);
  EXPECT_NO_THROW(require_resolution(m, 32, "the data", "test"));
}

TEST(AppearanceOptions, ConfigsLoadAndRoundTripAndBadValuesNameTheField) {
  for (const char* name :
       {"cpu.yaml", "paper.yaml", "unet.yaml", "l1_only.yaml", "hue_stretch.yaml", "look.yaml", "warp.yaml"}) {
    const AppearanceOptions o = read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/" + name);
    EXPECT_EQ(to_yaml(parse_appearance_options(to_yaml(o), "round trip")), to_yaml(o)) << name;
  }
  const AppearanceOptions paper = read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/paper.yaml");
  EXPECT_EQ(paper.network.resolution, 256);
  EXPECT_EQ(paper.network.scales(), 7);
  EXPECT_EQ(paper.training.batch, 12);
  const AppearanceOptions augmented =
      read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/hue_stretch.yaml");
  EXPECT_EQ(augmented.training.augment_hue, 0.5);
  EXPECT_EQ(augmented.training.augment_stretch, 0.12);
  EXPECT_EQ(paper.training.augment_hue, 0.0);
  EXPECT_EQ(paper.objective.look_weight, 0.0);
  EXPECT_EQ(read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/look.yaml").objective.look_weight, 1.0);
  const AppearanceOptions warp = read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/warp.yaml");
  EXPECT_TRUE(warp.network.warp_appearance);
  EXPECT_FALSE(paper.network.warp_appearance);
  EXPECT_EQ(warp.network.shape_channels(warp.stickman), 3 + 4);
  EXPECT_TRUE(parse_appearance_options(to_yaml(warp), "round trip").network.warp_appearance);
  try {
    parse_appearance_options("objective:\n  perceptual: none\ntraining:\n  augment_stretch: 0.5\n", "x.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("training.augment_stretch = 0.5"), std::string::npos) << e.what();
  }
  try {
    parse_appearance_options("network:\n  resolution: 100\n", "x.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_NE(std::string(e.what()).find("network.resolution = 100"), std::string::npos) << e.what();
  }
  EXPECT_EQ(paper.training.memory_format, "auto");
  try {
    parse_appearance_options("objective:\n  perceptual: none\ntraining:\n  memory_format: nhwc\n", "x.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("training.memory_format = nhwc: must be auto, nchw or channels_last"),
              std::string::npos) << e.what();
  }
  try {
    parse_appearance_options("training:\n  stpes: 3\n", "x.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stpes"), std::string::npos) << e.what();
  }
}

TEST(PerceptualLoss, BlazePoseFeaturesAreDifferentiableAndSeeDifferences) {
  const AppearanceOptions o = read_appearance_options(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/cpu.yaml");
  const PerceptualLoss p(o.objective, pose::default_models_dir());
  io::VideoReader reader(test::data_file("videos/romp_sample_video2_aerobics.mp4"));
  io::Frame f;
  ASSERT_TRUE(reader.read(f));
  const cv::Mat crop = crop_image(f.bgr, {960, 540, 900}, 128);
  const torch::Tensor truth = (image_tensor({crop}) + 1) / 2;
  const std::vector<torch::Tensor> feats = p.features(truth);
  ASSERT_EQ(feats.size(), 3u);
  EXPECT_EQ(feats[0].size(2), 64);  // 1/2, 1/4, 1/8 of the input
  EXPECT_EQ(feats[1].size(2), 32);
  EXPECT_EQ(feats[2].size(2), 16);
  torch::Tensor blurred = torch::avg_pool2d(truth, 5, 1, 2).detach().requires_grad_(true);
  const torch::Tensor loss = p(blurred, truth);
  EXPECT_GT(loss.item<double>(), 0.05);
  EXPECT_NEAR(p(truth, truth).item<double>(), 0, 1e-6);
  loss.backward();
  ASSERT_TRUE(blurred.grad().defined());
  EXPECT_GT(blurred.grad().abs().sum().item<double>(), 0);
}

// A fresh model of `o` holding start's weights; whether a weight of two models is the same.
AppearanceModel copy_of(const AppearanceModel& start, const AppearanceOptions& o) {
  AppearanceModel m = AppearanceModel::create(o);
  torch::NoGradGuard g;
  for (size_t k = 0; k < m.net->parameters().size(); ++k) m.net->parameters()[k].copy_(start.net->parameters()[k]);
  return m;
}
bool same_weight(const AppearanceModel& a, const AppearanceModel& b, const std::string& name) {
  return torch::equal(a.net->named_parameters()[name], b.net->named_parameters()[name]);
}

// The plateau schedule (transfer --fit-appearance auto): a gain no check can reach makes the second
// check a plateau, the lr is held until then and annealed over a/(1-a) of the steps so far, and the
// run ends complete, long before training.steps. Killed mid-anneal and resumed, it ends as the
// uninterrupted run does: same steps, same weights. Frozen parts keep their weights.
TEST(Trainer, APlateauStartsTheAnnealAndAResumedFitAnnealsWhereTheWholeOneDid) {
  AppearanceOptions o = tiny_options();
  o.training.batch = 4, o.training.steps = 400, o.training.eval_every = 0, o.training.grid_every = 0;
  o.training.lr = 1e-3, o.training.lr_end_fraction = 0.1;
  o.training.frozen = {"shape", "appearance", "decoder:2"};
  o.validate();
  PersonDataset d = two_people();
  for (PersonFrame& f : d.frames) f.held_out = f.frame == 3;
  TrainerSettings s;
  s.record_every = 1;
  s.plateau.eval_every = 4, s.plateau.frames = 2, s.plateau.patience = 1, s.plateau.min_gain = 0.99;
  s.plateau.anneal_fraction = 0.25;
  std::vector<int64_t> checks;
  TrainerCallbacks cb;
  cb.held_out = [&](int64_t step, double l1) {
    EXPECT_GT(l1, 0);
    checks.push_back(step);
  };
  torch::manual_seed(0);
  const AppearanceModel start = AppearanceModel::create(o);
  auto copy = [&] { return copy_of(start, o); };
  const TrainResult whole = train_appearance(copy(), d, s, cb);
  EXPECT_EQ(checks, (std::vector<int64_t>{4, 8}));  // the anneal has begun at the second: no more checks
  EXPECT_TRUE(whole.complete);
  EXPECT_EQ(whole.anneal_why, "plateau");
  EXPECT_EQ(whole.anneal_from, 8);
  EXPECT_EQ(whole.model.steps_trained, 8 + 3);  // 0.25 / 0.75 × 8, rounded
  ASSERT_EQ(whole.history.size(), 11u);
  EXPECT_DOUBLE_EQ(whole.history[7].lr, 1e-3);    // step 8: held
  EXPECT_DOUBLE_EQ(whole.history[8].lr, 1e-3);    // step 9: the anneal's first
  EXPECT_NEAR(whole.history[10].lr, 1e-3 * (1 - 0.9 * 2 / 3.0), 1e-12);
  // Frozen: the shape encoder and the coarse decoder as they started; the full-resolution decoder trained.
  auto same = [&](const std::string& name) { return same_weight(whole.model, start, name); };
  EXPECT_TRUE(same("shape.stem.weight"));
  EXPECT_TRUE(same("appearance.stem.weight"));
  EXPECT_TRUE(same("dec2_0.conv1.weight"));
  EXPECT_FALSE(same("dec0_0.conv1.weight"));
  EXPECT_FALSE(same("out.weight"));

  const std::string ckpt = (fs::temp_directory_path() / ("plateau_" + std::to_string(::getpid()) + ".ckpt")).string();
  s.checkpoint = ckpt;
  s.stop_after = 9;  // one step into the anneal
  checks.clear();
  const TrainResult first = train_appearance(copy(), d, s, cb);
  EXPECT_FALSE(first.complete);
  s.stop_after = 0, s.resume = true;
  const TrainResult resumed = train_appearance(copy(), d, s, cb);
  fs::remove(ckpt);
  EXPECT_TRUE(resumed.complete);
  EXPECT_EQ(resumed.model.steps_trained, whole.model.steps_trained);
  EXPECT_EQ(resumed.anneal_from, 8);
  for (const auto& p : whole.model.net->named_parameters())
    EXPECT_TRUE(torch::allclose(p.value(), resumed.model.net->named_parameters()[p.key()], 1e-6, 1e-7)) << p.key();
}

// A frozen appearance encoder on unaugmented pairs: the trainer stores its features per frame and
// trains the posterior heads on them (the fit's setting). encode() is the two halves in a row, the
// encoder keeps its weights, the heads and the decoder learn.
TEST(Trainer, AFrozenAppearanceEncodersStoredFeaturesStillTrainTheHeads) {
  AppearanceOptions o = tiny_options();
  o.training.batch = 4, o.training.steps = 6, o.training.eval_every = 0, o.training.grid_every = 0;
  o.training.augment_flip = false, o.training.augment_color = 0;
  o.training.frozen = {"shape", "appearance"};
  o.validate();
  PersonDataset d = two_people();
  for (PersonFrame& f : d.frames) f.held_out = f.frame == 3;
  torch::manual_seed(0);
  AppearanceModel start = AppearanceModel::create(o);
  AppearanceModel m = copy_of(start, o);
  start.net->eval();
  {
    torch::NoGradGuard g;
    const detail::PairBatch b = detail::make_pair_batch(d, {{0, 1}, {4, 5}}, std::vector<detail::Augment>(2), o);
    const Posterior whole = start.net->encode(b.appearance, b.appearance_stickman);
    const Posterior halves = start.net->posterior(start.net->appearance_features(b.appearance, b.appearance_stickman));
    ASSERT_EQ(whole.mean.size(), halves.mean.size());
    for (size_t k = 0; k < whole.mean.size(); ++k) {
      EXPECT_TRUE(torch::equal(whole.mean[k], halves.mean[k]));
      EXPECT_TRUE(torch::equal(whole.log_sigma[k], halves.log_sigma[k]));
    }
  }
  const TrainResult r = train_appearance(std::move(m), d, TrainerSettings{}, TrainerCallbacks{});
  EXPECT_TRUE(r.complete);
  auto same = [&](const std::string& name) { return same_weight(r.model, start, name); };
  EXPECT_TRUE(same("appearance.stem.weight"));
  EXPECT_TRUE(same("shape.stem.weight"));
  EXPECT_FALSE(same("head0.weight"));
  EXPECT_FALSE(same("dec_in0.weight"));
  EXPECT_FALSE(same("out.weight"));
  AppearanceModel trained = r.model;
  EXPECT_GT(held_out_l1(trained, d, 4), 0);
}

}  // namespace
}  // namespace reenact::appearance
