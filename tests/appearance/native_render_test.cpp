// Rendering at the person's size (appearance/native_render.h) and judging there
// (appearance/native_evaluation.h), on real frames: the sharpness measure is calibrated, the part
// warp drawn at native size carries a frame by a known shift, a perfect low-resolution render gets
// the frame's detail back, stray alpha islands go and the body stays, and on held-out frames of a
// real clip the shipped model with the detail is sharper than scaled up, at no worse masked L1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/evaluation.h"
#include "appearance/native_evaluation.h"
#include "appearance/native_render.h"
#include "appearance/part_warp.h"
#include "appearance/person_dataset.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"
#include "io/video/video_reader.h"
#include "pose/video_track.h"
#include "tests/support/test_support.h"

namespace reenact::appearance {
namespace {

using namespace reenact::h36m;

// Frame `index` of a shared video.
cv::Mat video_frame(const std::string& relative, int64_t index) {
  io::VideoReader reader(test::data_file(relative));
  io::Frame f;
  while (reader.read(f))
    if (f.index >= index) return f.bgr.clone();
  ADD_FAILURE() << relative << " has no frame " << index;
  return {};
}

// A standing pose filling a square of side `side` px at (x0, y0): arms out, legs apart.
BodyKeypoints standing(float x0, float y0, float side) {
  const std::array<std::tuple<int, float, float>, 17> unit = {{{kPelvis, .50f, .55f}, {kRHip, .44f, .55f},
                                                               {kLHip, .56f, .55f}, {kRKnee, .42f, .72f},
                                                               {kLKnee, .58f, .72f}, {kRAnkle, .41f, .88f},
                                                               {kLAnkle, .59f, .88f}, {kSpine, .50f, .43f},
                                                               {kThorax, .50f, .30f}, {kNeckNose, .50f, .22f},
                                                               {kHeadTop, .50f, .12f}, {kRShoulder, .41f, .30f},
                                                               {kLShoulder, .59f, .30f}, {kRElbow, .30f, .36f},
                                                               {kLElbow, .70f, .36f}, {kRWrist, .20f, .40f},
                                                               {kLWrist, .80f, .40f}}};
  BodyKeypoints k;
  for (const auto& [j, x, y] : unit) k.px[j] = {x0 + x * side, y0 + y * side}, k.visibility[j] = 1;
  return k;
}

cv::Mat scaled_and_back(const cv::Mat& image, double factor) {
  cv::Mat small, back;
  cv::resize(image, small, cv::Size(), factor, factor, cv::INTER_AREA);
  cv::resize(small, back, image.size(), 0, 0, cv::INTER_LINEAR);
  return back;
}

TEST(NativeRender, SharpnessIsCalibratedOnARealFrame) {
  // The UBC-Fashion woman's dress and face (she stands in the middle of a 960 x 1254 frame).
  const cv::Mat frame = video_frame("videos/ubc_fashion/91-3003CN5S.mp4", 90);
  ASSERT_EQ(frame.cols, 960);
  cv::Mat region = cv::Mat::zeros(frame.size(), CV_8U);
  region(cv::Rect(330, 150, 300, 800)).setTo(255);
  EXPECT_NEAR(sharpness_ratio(frame, frame, region), 1.0, 1e-9);
  const double half = sharpness_ratio(scaled_and_back(frame, 0.5), frame, region);
  const double small = sharpness_ratio(scaled_and_back(frame, 1 / 6.6), frame, region);
  std::printf("sharpness of the frame scaled to 1/2 and back %.3f, to 1/6.6 and back %.3f\n", half, small);
  // The calibration of the measure: half size and back ~0.22-0.26, 1/6.6 ~0.01-0.05.
  EXPECT_GT(half, 0.15);
  EXPECT_LT(half, 0.40);
  EXPECT_LT(small, 0.08);
  EXPECT_TRUE(std::isnan(sharpness_ratio(frame, frame, cv::Mat::zeros(frame.size(), CV_8U))));
}

// Without a truth (a transfer): the rendered person against the target's own frame. Her own box
// again, at twice the size or at half, is as sharp as the reference; the same brought down to 128²
// and back up (what the transfer pasted before the detail) is not.
TEST(NativeRender, SharpnessAgainstTheTargetsOwnFrame) {
  const cv::Mat frame = video_frame("videos/ubc_fashion/91-3003CN5S.mp4", 90);
  const cv::Rect box(80, 150, 800, 800);
  NativeReference ref;
  cv::resize(frame(box), ref.frame, cv::Size(400, 400), 0, 0, cv::INTER_AREA);
  ref.mask = cv::Mat::zeros(400, 400, CV_8U);
  ref.mask(cv::Rect(130, 0, 140, 400)).setTo(255);  // her body, roughly: the middle of the box
  const cv::Mat alpha = cv::Mat::zeros(800, 800, CV_8U);
  alpha(cv::Rect(260, 0, 280, 800)).setTo(255);
  const double same = sharpness_against(frame(box).clone(), alpha, ref, 4);
  const double soft = sharpness_against(scaled_and_back(frame(box).clone(), 128.0 / 800), alpha, ref, 4);
  std::printf("sharpness against her own frame: the same pixels %.3f, through 128 px %.3f\n", same, soft);
  EXPECT_NEAR(same, 1.0, 0.05);
  EXPECT_LT(soft, 0.15);
  // Rendered far away (half the reference's size): judged against her frame brought to that size.
  cv::Mat far, far_alpha;
  cv::resize(frame(box), far, cv::Size(200, 200), 0, 0, cv::INTER_AREA);
  cv::resize(alpha, far_alpha, cv::Size(200, 200), 0, 0, cv::INTER_AREA);
  EXPECT_NEAR(sharpness_against(far, far_alpha, ref, 4), 1.0, 0.05);
  ref.mask.release();
  EXPECT_TRUE(std::isnan(sharpness_against(frame(box).clone(), alpha, ref, 4)));
}

// The face and hand boxes scored apart: where the head and the hands are, and none for a hidden hand.
TEST(NativeRender, FaceAndHandBoxesFollowThePose) {
  BodyKeypoints k;
  k.visibility.fill(0.9f);
  k.px[h36m::kNeckNose] = {200, 120}, k.px[h36m::kHeadTop] = {200, 80};
  k.px[h36m::kLElbow] = {260, 250}, k.px[h36m::kLWrist] = {260, 310};  // forearm 60 px, pointing down
  k.px[h36m::kRElbow] = {140, 250}, k.px[h36m::kRWrist] = {140, 310};
  const PartBoxes b = part_boxes(k, cv::Rect(0, 0, 400, 400));
  EXPECT_EQ(b.face, cv::Rect(160, 60, 80, 80));  // centred at (200, 100), twice the 40 px wide
  EXPECT_EQ(b.hands[0], cv::Rect(236, 306, 48, 48));  // centred 20 px beyond the wrist, 0.8 forearms
  EXPECT_EQ(b.hands[1].x, 116);
  k.visibility[h36m::kRWrist] = 0.1f;
  EXPECT_TRUE(part_boxes(k, cv::Rect(0, 0, 400, 400)).hands[1].empty()) << "a hidden hand has no box";
  EXPECT_EQ(part_boxes(k, cv::Rect(0, 0, 400, 330)).hands[0], cv::Rect(236, 306, 48, 24)) << "clipped to the picture";
}

TEST(NativeRender, TheWarpAtNativeSizeCarriesARealFrameByAKnownShift) {
  const cv::Mat frame = video_frame("videos/ubc_fashion/91-3003CN5S.mp4", 30);
  const int N = 600;
  const cv::Mat crop = frame(cv::Rect(180, 300, N, N)).clone();
  const BodyKeypoints from = standing(50, 50, 480);
  BodyKeypoints to = from;
  const Eigen::Vector2f shift(7, -5);
  for (auto& p : to.px) p += shift;
  const cv::Mat w = warp_parts(crop, from, to, N);
  int compared = 0, worst = 0;
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x) {
      const int sx = x - 7, sy = y + 5;
      if (w.at<cv::Vec4b>(y, x)[3] != 255 || sx < 0 || sy >= N) continue;
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(w.at<cv::Vec4b>(y, x)[c] - crop.at<cv::Vec3b>(sy, sx)[c]));
      ++compared;
    }
  EXPECT_GT(compared, N * N / 12);  // the body covers a good part of the square
  EXPECT_LE(worst, 1);
}

TEST(NativeRender, APerfectLowResolutionRenderGetsTheFramesDetailBack) {
  const cv::Mat frame = video_frame("videos/ubc_fashion/91-3003CN5S.mp4", 60);
  const BodyKeypoints pose = standing(230, 200, 600);
  const CropBox box = crop_box_for(pose, {});
  const NativeReference reference{frame, pose, box};
  DetailOptions options;
  const int N = native_side(box, options);
  const cv::Mat truth = crop_image(frame, box, N);
  // What a perfect 128² renderer would give: the truth at 128, its alpha everywhere.
  RenderedCrop low;
  cv::resize(truth, low.bgr, cv::Size(128, 128), 0, 0, cv::INTER_AREA);
  low.alpha = cv::Mat(128, 128, CV_8U, cv::Scalar(255));
  const RenderedCrop up = native_crop(low, box, pose, nullptr, options);
  const RenderedCrop sharp = native_crop(low, box, pose, &reference, options);
  ASSERT_EQ(up.bgr.size(), cv::Size(N, N));
  ASSERT_EQ(sharp.bgr.size(), cv::Size(N, N));
  ASSERT_EQ(sharp.alpha.size(), cv::Size(N, N));
  // Judged inside the body (the warp's coverage, eroded).
  cv::Mat region;
  cv::extractChannel(warp_parts(truth, to_crop(pose, box, N), to_crop(pose, box, N), N), region, 3);
  cv::erode(region, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(41, 41)));
  ASSERT_GT(cv::countNonZero(region), N * N / 40);
  const double up_sharpness = sharpness_ratio(up.bgr, truth, region);
  const double sharpness = sharpness_ratio(sharp.bgr, truth, region);
  std::printf("perfect 128² render at %d px: sharpness upscaled %.3f, with the detail %.3f\n", N, up_sharpness,
              sharpness);
  EXPECT_LT(up_sharpness, 0.2);
  EXPECT_GT(sharpness, 0.8);
  EXPECT_LT(sharpness, 1.2);
  EXPECT_LT(mean_abs_difference(sharp.bgr, truth, region), 0.6 * mean_abs_difference(up.bgr, truth, region));
  // A reference in a far pose (here: the same frame, its joints as if she raised both arms and
  // stepped wide) gives no detail: the scaled-up render exactly.
  NativeReference far = reference;
  far.joints.px[kRWrist] = far.joints.px[kRShoulder] + Eigen::Vector2f(-40, -250);
  far.joints.px[kLWrist] = far.joints.px[kLShoulder] + Eigen::Vector2f(40, -250);
  far.joints.px[kRAnkle] += Eigen::Vector2f(-150, 0), far.joints.px[kLAnkle] += Eigen::Vector2f(150, 0);
  ASSERT_GT(pose_distance(far.joints, pose), options.pose_far);
  EXPECT_EQ(cv::norm(native_crop(low, box, pose, &far, options).bgr, up.bgr, cv::NORM_INF), 0);
  // Strength 0 is the scaled-up render exactly.
  DetailOptions off;
  off.strength = 0;
  EXPECT_EQ(cv::norm(native_crop(low, box, pose, &reference, off).bgr, up.bgr, cv::NORM_INF), 0);
}

// Where two parts' warps meet and disagree (the reference's head turned aside from its neck: the
// face would end in a line across the neck), the output is the render on the seam's body side (the
// face keeps its own detail); away from the seam the frame's detail is there as before.
TEST(NativeRender, AWarpSeamFadesIntoTheRender) {
  const cv::Mat frame = video_frame("videos/ubc_fashion/91-3003CN5S.mp4", 60);
  const BodyKeypoints pose = standing(230, 200, 600);
  const CropBox box = crop_box_for(pose, {});
  const NativeReference reference_in_line{frame, pose, box};
  NativeReference reference = reference_in_line;
  reference.joints.px[kNeckNose] += Eigen::Vector2f(45, 0), reference.joints.px[kHeadTop] += Eigen::Vector2f(110, 10);
  DetailOptions options;
  ASSERT_LT(pose_distance(reference.joints, pose), options.pose_near);
  const int N = native_side(box, options);
  RenderedCrop low;
  cv::resize(crop_image(frame, box, N), low.bgr, cv::Size(128, 128), 0, 0, cv::INTER_AREA);
  low.alpha = cv::Mat(128, 128, CV_8U, cv::Scalar(255));
  const RenderedCrop up = native_crop(low, box, pose, nullptr, options);
  const RenderedCrop out = native_crop(low, box, pose, &reference, options);
  // The seams, as the maps have them: neighbours of two parts whose warps jump by more than 3 % of N.
  const PartWarpMaps maps = part_warp_maps(to_crop(reference.joints, box, N), to_crop(pose, box, N), N);
  cv::Mat seam = cv::Mat::zeros(N, N, CV_8U);
  for (int y = 0; y + 1 < N; ++y)
    for (int x = 0; x + 1 < N; ++x) {
      if (!maps.coverage.at<uchar>(y, x) || maps.contested.at<uchar>(y, x)) continue;
      for (const auto& [nx, ny] : {std::pair<int, int>{x + 1, y}, {x, y + 1}}) {
        const float jump = std::fabs(maps.map_x.at<float>(ny, nx) - maps.map_x.at<float>(y, x)) +
                           std::fabs(maps.map_y.at<float>(ny, nx) - maps.map_y.at<float>(y, x));
        if (maps.coverage.at<uchar>(ny, nx) && maps.part.at<uchar>(ny, nx) != maps.part.at<uchar>(y, x) &&
            jump > 0.03 * N) {
          const bool face = maps.part.at<uchar>(y, x) == kHeadPart || maps.part.at<uchar>(y, x) == kNeckPart;
          if (face) seam.at<uchar>(ny, nx) = 255;  // the side that fades: the face keeps its detail
          else seam.at<uchar>(y, x) = 255;
        }
      }
    }
  ASSERT_GT(cv::countNonZero(seam), N / 20) << "the turned head makes a seam at the neck";
  seam.setTo(0, (maps.part == kHeadPart) | (maps.part == kNeckPart));
  int on_seam = 0, same = 0;
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x)
      if (seam.at<uchar>(y, x)) ++on_seam, same += out.bgr.at<cv::Vec3b>(y, x) == up.bgr.at<cv::Vec3b>(y, x);
  EXPECT_EQ(same, on_seam) << "the render, not the warp, on the seam";
  // Away from it (the lower torso and legs) the detail is what the reference with its head in
  // line gives, and it is there.
  const RenderedCrop plain = native_crop(low, box, pose, &reference_in_line, options);
  cv::Mat far = maps.coverage.clone();
  far(cv::Rect(0, 0, N, cvRound(to_crop(pose, box, N).px[kSpine].y()))).setTo(0);
  ASSERT_GT(cv::countNonZero(far), N * N / 50);
  cv::Mat differs, detail;
  cv::cvtColor(cv::abs(out.bgr - plain.bgr) + cv::abs(plain.bgr - out.bgr), differs, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(differs & far), 0);
  cv::cvtColor(cv::abs(plain.bgr - up.bgr) + cv::abs(up.bgr - plain.bgr), detail, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(detail & far), cv::countNonZero(far) / 10);
}

TEST(NativeRender, CleanAlphaRemovesAStrayIslandAndKeepsTheBody) {
  const BodyKeypoints pose = standing(14, 10, 100);
  cv::Mat alpha = cv::Mat::zeros(128, 128, CV_8U);
  // The body: thick limbs and the torso, soft at the edges as the renderer's alpha is.
  for (const auto& [a, b] : Skeleton::h36m17().bones())
    cv::line(alpha, cv::Point(cvRound(pose.px[a].x()), cvRound(pose.px[a].y())),
             cv::Point(cvRound(pose.px[b].x()), cvRound(pose.px[b].y())), cv::Scalar(230), 9);
  cv::GaussianBlur(alpha, alpha, cv::Size(5, 5), 1.0);
  const cv::Mat body = alpha.clone();
  cv::circle(alpha, cv::Point(115, 118), 5, cv::Scalar(200), cv::FILLED);  // an island in a corner
  cv::rectangle(alpha, cv::Rect(2, 100, 6, 6), cv::Scalar(90), cv::FILLED);  // and a faint one
  clean_alpha(alpha, pose);
  EXPECT_EQ(alpha.at<uchar>(118, 115), 0);
  EXPECT_EQ(alpha.at<uchar>(103, 5), 0);
  EXPECT_EQ(cv::norm(alpha, body, cv::NORM_INF), 0);  // the body untouched
  // An alpha of one part that misses the body entirely is no person: nothing is left.
  cv::Mat stray = cv::Mat::zeros(128, 128, CV_8U);
  cv::circle(stray, cv::Point(120, 120), 4, cv::Scalar(255), cv::FILLED);
  clean_alpha(stray, pose);
  EXPECT_EQ(cv::countNonZero(stray), 0);
}

// --detail auto's rule: the band's energy goes with the square of its strength, so the strength
// for a sharpness goal is sqrt(goal / measured at 1), within [1, most]; nothing measured: 1.
TEST(NativeRender, TheAutoDetailStrengthFollowsTheSquareOfTheShortfall) {
  EXPECT_NEAR(detail_strength_for(0.191, 0.3, 1.5), std::sqrt(0.3 / 0.191), 1e-12);  // UBC B: 1.25
  EXPECT_EQ(detail_strength_for(0.657, 0.3, 1.5), 1.0);  // sharp enough: never less than the band in full
  EXPECT_EQ(detail_strength_for(0.01, 0.3, 1.5), 1.5);   // no more than `most`
  EXPECT_EQ(detail_strength_for(std::nan(""), 0.3, 1.5), 1.0);
  EXPECT_EQ(detail_strength_for(0, 0.3, 1.5), 1.0);
  EXPECT_EQ(detail_strength_for(-1, 0.3, 1.5), 1.0);
}

TEST(NativeRender, BadDetailOptionsAreConfigErrors) {
  DetailOptions o;
  o.strength = -1;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.cut_px = 3;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.agreement_grey = 0;
  EXPECT_THROW(o.validate(), Error);
}

// The last 2 s of the aerobics clip (held out when the shipped model was trained: its last 15 %).
class NativeEval : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    const std::string clip = dir_->file("aerobics_end.mp4");
    test::ffmpeg("-ss 8 -i " + test::shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
                 " -t 2 -an -c:v libx264 -crf 12 " + test::shell_quote(clip));
    pose::TrackOptions t;
    t.masks = true, t.use_cache = false;
    DatasetOptions d;
    d.crop_size = 128, d.held_out_fraction = 0.25, d.gap_s = 0.2, d.min_train_frames = 10;
    data_ = new PersonDataset(build_person_dataset({pose::track_video(clip, t)}, d));
  }
  static void TearDownTestSuite() {
    delete data_;
    delete dir_;
  }
  static test::TempDir* dir_;
  static PersonDataset* data_;
};
test::TempDir* NativeEval::dir_ = nullptr;
PersonDataset* NativeEval::data_ = nullptr;

TEST_F(NativeEval, TheDetailIsSharperThanTheUpscaleAtNoWorseMaskedL1) {
  auto model = std::make_shared<AppearanceModel>(load_appearance_model(default_appearance_model_path()));
  NativeEvalOptions o;
  o.max_frames_per_person = 4;
  o.examples_dir = dir_->path().string();
  const std::vector<NativeScores> rows = evaluate_native(model, *data_, o);
  ASSERT_EQ(rows.size(), 3u);  // one person: no "all" rows
  const NativeScores &neighbour = rows[0], &up = rows[1], &native = rows[2];
  EXPECT_EQ(neighbour.method, "nearest neighbour");
  EXPECT_EQ(up.method, "model, upscaled");
  EXPECT_EQ(native.method, "model, native");
  for (const NativeScores& r : rows) {
    EXPECT_EQ(r.frames, 4);
    EXPECT_GT(r.side_px, 700);  // the box of a 1080p dancer: judged at ~7x the model's size
    EXPECT_TRUE(std::isfinite(r.sharpness) && std::isfinite(r.psnr) && std::isfinite(r.pose_error)) << r.method;
    EXPECT_TRUE(std::isfinite(r.face_l1) && std::isfinite(r.hands_l1)) << r.method << ": she faces the camera, hands seen";
  }
  EXPECT_GT(native.face_sharpness, up.face_sharpness) << "the face's detail is the video's";
  // Consecutive held-out frames: the detail switching between references does not flicker more
  // than the video changes (measured on three people: 0.55-0.67).
  ASSERT_TRUE(std::isfinite(native.flicker));
  EXPECT_LT(native.flicker, 1.0);
  EXPECT_LT(up.sharpness, 0.25);
  EXPECT_GT(native.sharpness, 1.5 * up.sharpness);
  EXPECT_LE(native.l1_masked, up.l1_masked + 0.001);
  EXPECT_LT(native.l1_masked, neighbour.l1_masked);
  // The example: real | nearest neighbour | upscaled | native, each at the judged size.
  int pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_->path()))
    if (e.path().extension() == ".png") {
      const cv::Mat row = cv::imread(e.path().string());
      EXPECT_EQ(row.cols, 4 * row.rows);
      ++pngs;
    }
  EXPECT_EQ(pngs, 1);
}

// --detail-auto: each person's strength from the rule. A goal already met keeps 1 (the same
// scores as a fixed 1); one out of reach takes `most`, and the person comes out sharper.
TEST_F(NativeEval, TheAutoDetailStrengthIsThePersonsAndReported) {
  auto model = std::make_shared<AppearanceModel>(load_appearance_model(default_appearance_model_path()));
  NativeEvalOptions o;
  o.max_frames_per_person = 3;
  const NativeScores fixed = evaluate_native(model, *data_, o)[2];
  EXPECT_EQ(fixed.detail_strength, 1.0);
  o.detail_auto = true;
  o.detail_goal = 0;
  const NativeScores met = evaluate_native(model, *data_, o)[2];
  EXPECT_EQ(met.detail_strength, 1.0);
  EXPECT_EQ(met.psnr, fixed.psnr);
  EXPECT_EQ(met.sharpness, fixed.sharpness);
  o.detail_goal = 100;
  const NativeScores most = evaluate_native(model, *data_, o)[2];
  EXPECT_EQ(most.detail_strength, o.detail_most);
  EXPECT_GT(most.sharpness, fixed.sharpness);
}

TEST_F(NativeEval, AMissingVideoIsAnInputErrorNamingIt) {
  PersonDataset moved = *data_;
  moved.videos[0].path = dir_->file("gone.mp4");
  auto model = std::make_shared<AppearanceModel>(load_appearance_model(default_appearance_model_path()));
  NativeEvalOptions o;
  o.max_frames_per_person = 1;
  try {
    evaluate_native(model, moved, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("gone.mp4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::appearance
