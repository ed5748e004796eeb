// The part warp (appearance/part_warp.h, network.warp_appearance): parts land where the target
// pose puts them (hand-painted parts, hand-placed poses), the warp onto the frame's own pose gives
// the frame back, on real frames it brings the person's pixels closer to another frame of them than
// the unwarped image is, and training and rendering build the same shape input.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <memory>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/detail/batch.h"
#include "appearance/part_warp.h"
#include "appearance/person_dataset.h"
#include "appearance/renderer.h"
#include "io/core/skeleton.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"
#include "pose/video_track.h"
#include "tests/support/test_support.h"

namespace reenact::appearance {
namespace {

using namespace reenact::h36m;

BodyKeypoints pose(std::initializer_list<std::tuple<int, float, float>> joints) {
  BodyKeypoints k;
  for (const auto& [j, x, y] : joints) k.px[j] = {x, y}, k.visibility[j] = 1;
  return k;
}

// Facing the camera, arms out to the sides (their right on the image's left), 128 px.
BodyKeypoints arms_out() {
  return pose({{kPelvis, 64, 70}, {kRHip, 56, 70}, {kLHip, 72, 70}, {kRKnee, 56, 90}, {kLKnee, 72, 90},
               {kRAnkle, 56, 110}, {kLAnkle, 72, 110}, {kSpine, 64, 55}, {kThorax, 64, 40}, {kNeckNose, 64, 30},
               {kHeadTop, 64, 20}, {kRShoulder, 52, 40}, {kLShoulder, 76, 40}, {kRElbow, 36, 40},
               {kLElbow, 92, 40}, {kRWrist, 20, 40}, {kLWrist, 108, 40}});
}
// The same person moved right by 6 px, arms hanging down, the left leg stepping out.
BodyKeypoints arms_down() {
  return pose({{kPelvis, 70, 70}, {kRHip, 62, 70}, {kLHip, 78, 70}, {kRKnee, 62, 90}, {kLKnee, 86, 89},
               {kRAnkle, 62, 110}, {kLAnkle, 94, 108}, {kSpine, 70, 55}, {kThorax, 70, 40}, {kNeckNose, 70, 30},
               {kHeadTop, 70, 20}, {kRShoulder, 58, 40}, {kLShoulder, 82, 40}, {kRElbow, 56, 56},
               {kLElbow, 84, 56}, {kRWrist, 55, 72}, {kLWrist, 85, 72}});
}

cv::Vec3b at(const cv::Mat& warp, const Eigen::Vector2f& p) {
  const cv::Vec4b v = warp.at<cv::Vec4b>(cvRound(p.y()), cvRound(p.x()));
  EXPECT_EQ(v[3], 255) << "not covered at " << p.transpose();
  return {v[0], v[1], v[2]};
}

TEST(PartWarp, EachPartTakesItsOwnColoursToTheNewPose) {
  // The appearance: each part painted in its own colour along the arms-out pose.
  const BodyKeypoints a = arms_out(), b = arms_down();
  cv::Mat image(128, 128, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar torso(200, 0, 0), right_forearm(0, 0, 200), left_forearm(0, 200, 0), left_shin(0, 200, 200),
      head(200, 0, 200);
  auto cvp = [](const Eigen::Vector2f& p) { return cv::Point(cvRound(p.x()), cvRound(p.y())); };
  cv::rectangle(image, cvp(a.px[kRShoulder]), cvp(a.px[kLHip]), torso, cv::FILLED);
  cv::line(image, cvp(a.px[kRElbow]), cvp(a.px[kRWrist]), right_forearm, 5);
  cv::line(image, cvp(a.px[kLElbow]), cvp(a.px[kLWrist]), left_forearm, 5);
  cv::line(image, cvp(a.px[kLKnee]), cvp(a.px[kLAnkle]), left_shin, 5);
  cv::circle(image, cvp((a.px[kNeckNose] + a.px[kHeadTop]) / 2), 6, head, cv::FILLED);

  const cv::Mat w = warp_parts(image, a, b, 128);
  ASSERT_EQ(w.type(), CV_8UC4);
  auto near = [](const cv::Vec3b& v, const cv::Scalar& c) {
    return std::abs(v[0] - c[0]) + std::abs(v[1] - c[1]) + std::abs(v[2] - c[2]) < 30;
  };
  // Midpoints of the moved parts carry their paint; the hanging forearms are now vertical.
  EXPECT_TRUE(near(at(w, (b.px[kRElbow] + b.px[kRWrist]) / 2), right_forearm));
  EXPECT_TRUE(near(at(w, (b.px[kLElbow] + b.px[kLWrist]) / 2), left_forearm));
  EXPECT_TRUE(near(at(w, (b.px[kLKnee] + b.px[kLAnkle]) / 2), left_shin));
  EXPECT_TRUE(near(at(w, (b.px[kNeckNose] + b.px[kHeadTop]) / 2), head));
  EXPECT_TRUE(near(at(w, (b.px[kThorax] + b.px[kPelvis]) / 2 + Eigen::Vector2f(4, 0)), torso));
  // Where the old arm was (now empty in b), nothing is covered; neither far from the body.
  EXPECT_EQ(w.at<cv::Vec4b>(40, 26)[3], 0);
  EXPECT_EQ(w.at<cv::Vec4b>(5, 5)[3], 0);
  EXPECT_EQ(w.at<cv::Vec4b>(40, 26), cv::Vec4b(0, 0, 0, 0));

  // Onto its own pose, the warp is the image itself wherever it covers.
  const cv::Mat same = warp_parts(image, a, a, 128);
  std::vector<cv::Mat> planes;
  cv::split(same, planes);
  const cv::Mat covered = planes[3] > 0;
  cv::Mat bgr;
  cv::merge(std::vector<cv::Mat>(planes.begin(), planes.begin() + 3), bgr);
  cv::Mat diff;
  cv::absdiff(bgr, image, diff);
  double worst = 0;
  cv::Mat diff_covered;
  diff.copyTo(diff_covered, covered);
  cv::minMaxLoc(diff_covered.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);
  EXPECT_GT(cv::countNonZero(covered), 1500);  // the body, not a few pixels
}

const PersonDataset& real_person() {
  static const PersonDataset data = [] {
    DatasetOptions o;
    o.crop_size = 64;
    pose::TrackOptions t;
    t.masks = true, t.max_frames = 90, t.use_cache = false;  // 46 training frames: 15 % and a 1 s gap are held out
    o.min_train_frames = 5;
    return build_person_dataset({pose::track_video(test::data_file("videos/romp_sample_video2_aerobics.mp4"), t)}, o);
  }();
  return data;
}

// Mean |a - b| over the pixels of `where`, in grey levels.
double masked_l1(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::mean(diff, where)[0] / 3 + cv::mean(diff, where)[1] / 3 + cv::mean(diff, where)[2] / 3;
}

TEST(PartWarp, OnRealFramesItBringsThePersonsPixelsWhereTheyAre) {
  const PersonDataset& d = real_person();
  const std::vector<int> train = d.indices(false);
  ASSERT_GE(train.size(), 30u);
  int better = 0, pairs = 0;
  double sum_warped = 0, sum_unwarped = 0;
  for (size_t i = 0; i + 20 < train.size(); i += 5) {
    const PersonFrame& from = d.frames[train[i]];
    const PersonFrame& to = d.frames[train[i + 20]];  // 20 frames on: another phase of the exercise
    const cv::Mat w = warp_parts(from.image, from.joints, to.joints, d.crop_size);
    std::vector<cv::Mat> planes;
    cv::split(w, planes);
    cv::Mat bgr;
    cv::merge(std::vector<cv::Mat>(planes.begin(), planes.begin() + 3), bgr);
    const cv::Mat where = (planes[3] > 0) & (to.mask > 127);
    ASSERT_GT(cv::countNonZero(where), cv::countNonZero(to.mask > 127) / 2) << "the warp misses most of the person";
    const double warped = masked_l1(bgr, to.image, where), unwarped = masked_l1(from.image, to.image, where);
    better += warped < unwarped;
    sum_warped += warped, sum_unwarped += unwarped;
    ++pairs;
  }
  // Measured: 23-36 grey levels warped vs 52-84 unwarped over 6 pairs.
  EXPECT_EQ(better, pairs);
  EXPECT_LT(sum_warped, 0.6 * sum_unwarped) << sum_warped / pairs << " vs " << sum_unwarped / pairs;
}

std::shared_ptr<AppearanceModel> tiny_warp_model(int size) {
  AppearanceOptions o;
  o.network.resolution = size;
  o.network.base_channels = 8;
  o.network.max_channels = 16;
  o.network.blocks_per_scale = 1;
  o.network.warp_appearance = true;
  o.objective.perceptual = PerceptualNet::kNone;
  torch::manual_seed(3);
  return std::make_shared<AppearanceModel>(AppearanceModel::create(o));
}

TEST(PartWarp, TrainingAndRenderingGiveTheDecoderTheSameShapeInput) {
  const PersonDataset& d = real_person();
  const std::shared_ptr<AppearanceModel> m = tiny_warp_model(d.crop_size);
  const int t = d.indices(false).front(), a = d.indices(false).back();
  const detail::PairBatch b = detail::make_pair_batch(d, {{t, a}}, {detail::Augment{}}, m->options);
  ASSERT_EQ(b.target_shape.size(1), m->options.stickman.channels + kPartWarpChannels);
  EXPECT_TRUE(torch::equal(b.target_shape.narrow(1, 0, 3), b.target_stickman));
  // The decoder refuses the stickman alone.
  m->eval();
  torch::NoGradGuard no_grad;
  const Posterior q = m->net->encode(b.appearance, b.appearance_stickman);
  EXPECT_THROW(m->net->decode(b.target_stickman, q.sample(false)), c10::Error);
  const torch::Tensor trained = m->net->decode(b.target_shape, q.sample(false));

  Renderer r(m, RenderPrecision::kFloat32);
  r.set_appearance({d.frames[a].image}, {d.frames[a].joints});
  const RenderedCrop out = r.render({d.frames[t].joints}).front();
  const cv::Mat expected = to_bgr(trained[0].narrow(0, 0, 3));
  double worst = 0;
  cv::minMaxLoc(cv::abs(out.bgr.reshape(1) - expected.reshape(1)), nullptr, &worst);
  EXPECT_LE(worst, 1);

  // The render depends on the appearance crop through the warp, with the code held fixed.
  const torch::Tensor other = decoder_shape_input(m->options, {d.frames[t].joints}, {d.frames[t].image}, {d.frames[t].joints});
  EXPECT_GT((m->net->decode(other, q.sample(false)) - trained).abs().max().item<float>(), 1e-3f);

  // The model file carries the warp: loaded, it builds the same input and renders the same.
  test::TempDir tmp;
  save_appearance_model(*m, tmp.file("warp.pt"));
  const auto back = std::make_shared<AppearanceModel>(load_appearance_model(tmp.file("warp.pt")));
  EXPECT_TRUE(back->options.network.warp_appearance);
  Renderer rb(back, RenderPrecision::kFloat32);
  rb.set_appearance({d.frames[a].image}, {d.frames[a].joints});
  const RenderedCrop again = rb.render({d.frames[t].joints}).front();
  EXPECT_EQ(cv::norm(again.bgr, out.bgr, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace reenact::appearance
