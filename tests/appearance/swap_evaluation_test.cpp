// evaluate_swaps on a real two-person dataset (the two UBC-Fashion clips, their first 60 frames,
// 32 px crops) with an untrained tiny model: every ordered pair with the pose person's frame
// count, pose numbers in range, the diagonal against evaluate_appearance's own pose numbers, and
// the grid cell by cell against the crops and a direct render.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/evaluation.h"
#include "appearance/person_dataset.h"
#include "appearance/renderer.h"
#include "io/core/error.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"
#include "pose/video_track.h"
#include "tests/support/test_support.h"

namespace reenact::appearance {
namespace {

constexpr int kCrop = 32;
constexpr int kMaxFrames = 6;  // held-out frames per person (each clip has 9 in its first 60 frames)

const PersonDataset& two_persons() {
  static const PersonDataset data = [] {
    DatasetOptions o;
    o.crop_size = kCrop;
    pose::TrackOptions t;
    t.masks = true, t.max_frames = 60, t.use_cache = false;
    o.min_train_frames = 5;
    return build_person_dataset({pose::track_video(test::data_file("videos/ubc_fashion/91-3003CN5S.mp4"), t),
                                 pose::track_video(test::data_file("videos/ubc_fashion/91BjuE6irxS.mp4"), t)},
                                o);
  }();
  return data;
}

std::shared_ptr<AppearanceModel> untrained_model() {
  AppearanceOptions o;
  o.network.resolution = kCrop;
  o.network.base_channels = 8;
  o.network.max_channels = 16;
  o.network.blocks_per_scale = 1;
  o.objective.perceptual = PerceptualNet::kNone;
  return std::make_shared<AppearanceModel>(AppearanceModel::create(o));
}

// The first kMaxFrames held-out frames of a person in time order (data.frames indices).
std::vector<int> scored_held_out(const PersonDataset& d, int person) {
  std::vector<int> held = d.indices(true, person);
  std::stable_sort(held.begin(), held.end(), [&](int a, int b) { return d.frames[a].frame < d.frames[b].frame; });
  held.resize(std::min<size_t>(held.size(), kMaxFrames));
  return held;
}

cv::Mat enlarged(const cv::Mat& crop, int cell) {
  cv::Mat out;
  cv::resize(crop, out, cv::Size(cell, cell), 0, 0, cv::INTER_NEAREST);
  return out;
}

double max_abs_difference(const cv::Mat& a, const cv::Mat& b) {
  double m = 0;
  cv::minMaxLoc(cv::abs(a.reshape(1) - b.reshape(1)), nullptr, &m);
  return m;
}

TEST(EvalSwaps, ScoresEveryOrderedPairAndDrawsTheGrid) {
  const PersonDataset& data = two_persons();
  ASSERT_EQ(data.videos.size(), 2u);
  for (int p = 0; p < 2; ++p) ASSERT_GE(data.indices(true, p).size(), static_cast<size_t>(kMaxFrames)) << p;
  const auto model = untrained_model();
  AppearanceEvalOptions options;
  options.max_frames_per_person = kMaxFrames;
  cv::Mat grid;
  int64_t last_done = 0, last_total = 0;
  const std::vector<SwapScores> rows =
      evaluate_swaps(model, data, options, &grid, [&](const std::string&, int64_t done, int64_t total) {
        last_done = done, last_total = total;
      });

  // Rows: (0, 0), (0, 1), (1, 0), (1, 1), each over the pose person's scored held-out frames.
  ASSERT_EQ(rows.size(), 4u);
  const std::string names[2] = {"91-3003CN5S.mp4", "91BjuE6irxS.mp4"};
  for (int i = 0; i < 4; ++i) {
    const SwapScores& r = rows[i];
    EXPECT_EQ(r.appearance_person, i / 2);
    EXPECT_EQ(r.pose_person, i % 2);
    EXPECT_EQ(r.appearance, names[i / 2]);
    EXPECT_EQ(r.pose, names[i % 2]);
    EXPECT_EQ(r.frames, kMaxFrames);
    // An untrained renderer (seed 0) draws no person: MoveNet scores every keypoint below 0.3,
    // so nothing is detected (NaN error) and all 12 are missed.
    EXPECT_TRUE(std::isnan(r.pose_error)) << i << ": " << r.pose_error;
    EXPECT_EQ(r.pose_missed, 1.0) << i;
    EXPECT_GE(r.look_match, 0.0) << i;
    EXPECT_LE(r.look_match, 1.0) << i;
  }
  EXPECT_EQ(last_total, 4 * kMaxFrames);
  EXPECT_EQ(last_done, last_total);

  // The diagonal is self-reenactment: pooled over persons it is evaluate_appearance's model row.
  const AppearanceScores self = evaluate_appearance({{"model", model}}, data, options).at(0);
  double distance = 0, detected = 0, missed = 0;
  for (const SwapScores& r : {rows[0], rows[3]}) {
    const double m = 12.0 * r.frames * r.pose_missed;
    missed += m, detected += 12.0 * r.frames - m;
    if (std::isfinite(r.pose_error)) distance += r.pose_error * (12.0 * r.frames - m);
  }
  EXPECT_EQ(self.frames, rows[0].frames + rows[3].frames);
  EXPECT_NEAR(self.pose_missed, missed / (missed + detected), 1e-9);
  if (detected > 0) EXPECT_NEAR(self.pose_error, distance / detected, 1e-9);
  else EXPECT_TRUE(std::isnan(self.pose_error));

  // Grid: two rows of cells per appearance person, an appearance column and 6 poses.
  const int c = kSwapGridMinCell;
  ASSERT_EQ(grid.type(), CV_8UC3);
  ASSERT_EQ(grid.cols, c * (1 + kSwapGridPoses));
  ASSERT_EQ(grid.rows, 2 * 2 * c);
  const cv::Rect lower(0, c / 2, c, c / 2);  // below the frame-index label of the real crops
  Renderer renderer(model);
  for (int a = 0; a < 2; ++a) {
    const int b = 1 - a, top = 2 * c * a;
    const std::vector<int> train = data.indices(false, a), held = scored_held_out(data, b);
    const PersonFrame& look = data.frames[train[train.size() / 2]];
    EXPECT_EQ(max_abs_difference(grid(cv::Rect(0, top + c, c, c)), enlarged(look.image, c)), 0) << a;
    renderer.set_appearance({look.image}, {look.joints});
    for (int k = 0; k < kSwapGridPoses; ++k) {  // 6 of 6 frames: every one, in time order
      const PersonFrame& posed = data.frames[held[k]];
      const cv::Rect real(c * (1 + k), top, c, c), render(c * (1 + k), top + c, c, c);
      EXPECT_EQ(max_abs_difference(grid(real)(lower), enlarged(posed.image, c)(lower)), 0) << a << " " << k;
      const RenderedCrop r = renderer.render({posed.joints}).at(0);
      // A batch of one may round differently from the evaluation's batch of six.
      EXPECT_LE(max_abs_difference(grid(render), enlarged(composite_over_grey(r.bgr, r.alpha), c)), 2) << a << " " << k;
    }
  }
}

// The look-match judge on the real frames: each woman's held-out frames (mint dress, navy dress)
// wear colours nearer to her own training frames than to the other's.
TEST(EvalSwaps, ColourHistogramsTellTheTwoWomenApart) {
  const PersonDataset& data = two_persons();
  std::vector<cv::Mat> look(2);
  for (int p = 0; p < 2; ++p) {
    look[p] = cv::Mat::zeros(1, 512, CV_64F);
    for (int f : data.indices(false, p)) look[p] += colour_histogram(data.frames[f].image, data.frames[f].mask);
    look[p] /= cv::sum(look[p])[0];
  }
  EXPECT_GT(histogram_distance(look[0], look[1]), 0.3);
  for (int p = 0; p < 2; ++p)
    for (int f : data.indices(true, p)) {
      const cv::Mat h = colour_histogram(data.frames[f].image, data.frames[f].mask);
      EXPECT_LT(histogram_distance(h, look[p]), histogram_distance(h, look[1 - p])) << p << " " << f;
    }
  // The metric itself: one colour vs another is 1 apart, an image against itself 0.
  const cv::Mat red(16, 16, CV_8UC3, cv::Scalar(0, 0, 255)), blue(16, 16, CV_8UC3, cv::Scalar(255, 0, 0));
  const cv::Mat all(16, 16, CV_8U, cv::Scalar(255));
  EXPECT_DOUBLE_EQ(histogram_distance(colour_histogram(red, all), colour_histogram(blue, all)), 1.0);
  EXPECT_DOUBLE_EQ(histogram_distance(colour_histogram(red, all), colour_histogram(red, all)), 0.0);
  EXPECT_DOUBLE_EQ(cv::sum(colour_histogram(red, cv::Mat::zeros(16, 16, CV_8U)))[0], 0.0);
}

TEST(EvalSwaps, ModelOfAnotherResolutionIsModelError) {
  PersonDataset data;
  data.crop_size = 64;
  try {
    evaluate_swaps(untrained_model(), data, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("--size 32"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::appearance
