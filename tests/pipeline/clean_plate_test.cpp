// The clean plate on a real frame: a "person" (a noise patch with its mask) moving across the
// walk clip's background is removed where any frame shows the background, and a spot it covers
// in every frame is reported as a hole and inpainted.
#include <gtest/gtest.h>

#include <cstdio>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/tracked_video.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

TEST(CleanPlate, RemovesAMovingPersonAndInpaintsWhatIsNeverSeen) {
  io::VideoReader reader(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"));
  io::Frame f;
  ASSERT_TRUE(reader.read(f));  // frame 0: the walker has not come in yet
  cv::Mat background;
  cv::resize(f.bgr, background, cv::Size(320, 180), 0, 0, cv::INTER_AREA);
  std::vector<cv::Mat> frames, masks;
  cv::RNG rng(7);
  for (int i = 0; i < 8; ++i) {
    cv::Mat frame = background.clone(), mask = cv::Mat::zeros(background.size(), CV_8U);
    const cv::Rect person(20 + 30 * i, 40, 40, 100);
    cv::Mat patch = frame(person);
    rng.fill(patch, cv::RNG::UNIFORM, 0, 255);
    mask(person).setTo(255);
    cv::rectangle(frame, cv::Rect(150, 150, 10, 10), cv::Scalar(0, 0, 255), cv::FILLED);  // always covered
    cv::rectangle(mask, cv::Rect(150, 150, 10, 10), cv::Scalar(255), cv::FILLED);
    frames.push_back(frame), masks.push_back(mask);
  }
  CleanPlateOptions o;
  o.mask_dilation_px = 2;
  const CleanPlate plate = build_clean_plate(frames, masks, o);
  // Where the person came by, the background is back exactly (the median of untouched samples).
  const cv::Rect walked(30, 50, 200, 80);
  EXPECT_EQ(cv::norm(plate.bgr(walked), background(walked), cv::NORM_INF), 0);
  // The always-covered spot (with its dilation) is a hole: inpainted from its surroundings, not red.
  // (10 x 10, grown by a 5 x 5 disk: 14 x 14 less the disk's 8 missing corner pixels)
  EXPECT_NEAR(plate.hole_fraction, (14.0 * 14 - 8) / (320 * 180), 1e-9);
  EXPECT_EQ(cv::countNonZero(plate.holes(cv::Rect(148, 148, 14, 14))), 14 * 14 - 8);
  const cv::Vec3b centre = plate.bgr.at<cv::Vec3b>(155, 155);
  EXPECT_LT(centre[2], 200);
  EXPECT_LT(cv::norm(cv::mean(plate.bgr(cv::Rect(150, 150, 10, 10))) - cv::mean(background(cv::Rect(140, 140, 30, 30)))), 40);
  // A small hole on a textured floor: the fill is nearer the real floor than a diffusion
  // inpainting's (OpenCV's Telea) and stands out from its ring about as much as the floor does.
  cv::Mat telea;
  cv::inpaint(plate.bgr, plate.holes, telea, 5, cv::INPAINT_TELEA);
  EXPECT_LT(region_error(plate.bgr, background, plate.holes), region_error(telea, background, plate.holes));
  EXPECT_LT(plate.hole_contrast, region_contrast(background, plate.holes) + 2.0);
  EXPECT_NEAR(plate.hole_contrast, region_contrast(plate.bgr, plate.holes), 1e-9);
  // Bad input: masks that do not match.
  masks[3] = cv::Mat::zeros(10, 10, CV_8U);
  EXPECT_THROW(build_clean_plate(frames, masks, o), Error);
}

}  // namespace
}  // namespace reenact::pipeline

namespace reenact::pipeline {
namespace {

// A person who never moves away (the aerobics woman's mask, her place in the studio covered in
// every frame): the never-seen region is filled so that it does not show as a silhouette, and
// pixels free on a single frame (where her shadow or blurred edge may be) no longer draw one.
// The plate brought into a frame of a moving camera takes that frame's exposure (gain, offset per
// channel): through a table of the 256 values now, the same bytes as the float arithmetic over the
// whole frame it replaced.
TEST(CleanPlate, APlateInAFrameTakesItsExposureExactlyAsTheFloatArithmetic) {
  io::VideoReader reader(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"));
  io::Frame f;
  ASSERT_TRUE(reader.read(f));
  FrameAlignment a;
  a.to_reference = cv::Matx33d(1.01, 0.004, -7.5, -0.003, 0.995, 4.25, 1e-6, -2e-6, 1);
  for (const auto& [gain, offset] : {std::pair{cv::Vec3d(1.07, 0.93, 1.21), cv::Vec3d(-3.5, 4.25, 10.6)},
                                     std::pair{cv::Vec3d(0.8, 1, 1.4), cv::Vec3d(0.5, -0.5, -20)}}) {
    a.gain = gain, a.offset = offset;
    cv::Mat warped, fl, expected;
    cv::warpPerspective(f.bgr, warped, a.to_reference, f.bgr.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                        cv::BORDER_REPLICATE);
    warped.convertTo(fl, CV_32FC3);
    cv::multiply(fl, cv::Scalar(gain[0], gain[1], gain[2]), fl);
    cv::add(fl, cv::Scalar(offset[0], offset[1], offset[2]), fl);
    fl.convertTo(expected, CV_8UC3);
    const cv::Mat got = plate_in_frame(f.bgr, a);
    ASSERT_EQ(got.size(), expected.size());
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0);
    EXPECT_GT(cv::norm(got, warped, cv::NORM_INF), 10);  // the exposure was applied
  }
}

TEST(CleanPlate, APersonWhoNeverMovesLeavesNoSilhouette) {
  io::VideoReader reader(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"));
  io::Frame f;
  ASSERT_TRUE(reader.read(f));  // frame 0: nobody in the room yet
  cv::Mat background;
  cv::resize(f.bgr, background, cv::Size(480, 270), 0, 0, cv::INTER_AREA);
  // A standing figure at the same place on every frame (body and head), swaying a few pixels.
  std::vector<cv::Mat> frames, masks;
  for (int i = 0; i < 8; ++i) {
    cv::Mat frame = background.clone(), mask = cv::Mat::zeros(background.size(), CV_8U);
    const int dx = (i % 3) * 3;
    cv::rectangle(mask, cv::Rect(220 + dx, 80, 40, 150), cv::Scalar(255), cv::FILLED);
    cv::circle(mask, cv::Point(240 + dx, 65), 15, cv::Scalar(255), cv::FILLED);
    frame.setTo(cv::Scalar(40, 30, 200), mask);
    frames.push_back(frame), masks.push_back(mask);
  }
  const CleanPlate plate = build_clean_plate(frames, masks, {});
  ASSERT_GT(plate.hole_fraction, 0.02);
  // The real background there, and what OpenCV's Telea inpainting (the fill before) made of it.
  cv::Mat telea;
  cv::inpaint(plate.bgr, plate.holes, telea, 5, cv::INPAINT_TELEA);
  const double truth = region_contrast(background, plate.holes), before = region_contrast(telea, plate.holes);
  std::printf("[ plate ] never-seen region vs the ring around it: %.2f grey levels (the real background there "
              "%.2f, Telea's fill %.2f)\n", plate.hole_contrast, truth, before);
  // The wall's baseboard runs through the figure: the patch fill continues it, where
  // the smooth push-pull (the fill before) fades it into a pale figure — error against the real
  // background inside the region, and the region's contrast to its ring near the real one's
  // (a fill that stands out less than the real background would is a smooth blur, not a better one).
  CleanPlateOptions smooth, fsr;
  smooth.fill = PlateFill::kPushPull;
  fsr.fill = PlateFill::kFrequencySelective;
  const CleanPlate pushed = build_clean_plate(frames, masks, smooth), fourier = build_clean_plate(frames, masks, fsr);
  const double error = region_error(plate.bgr, background, plate.holes);
  std::printf("[ plate ] error against the real background in the region: %.2f grey levels (push-pull %.2f, FSR %.2f, "
              "Telea %.2f); detail %.2f of the ring's (push-pull %.2f)\n", error,
              region_error(pushed.bgr, background, plate.holes), region_error(fourier.bgr, background, plate.holes),
              region_error(telea, background, plate.holes), plate.hole_texture_ratio, pushed.hole_texture_ratio);
  EXPECT_LT(error, 0.5 * region_error(pushed.bgr, background, plate.holes));
  // The patch fill (the default) nearer than the frequency-selective one and Telea's (3.3 vs 5.2 and 4.6).
  EXPECT_LT(error, 0.8 * region_error(fourier.bgr, background, plate.holes));
  EXPECT_LT(error, region_error(telea, background, plate.holes));
  EXPECT_LT(std::abs(plate.hole_contrast - truth), 3.0);
  EXPECT_GT(plate.hole_texture_ratio, 2 * pushed.hole_texture_ratio);
  // Nothing of the red figure is left anywhere.
  cv::Mat red;
  cv::inRange(plate.bgr, cv::Scalar(0, 0, 150), cv::Scalar(90, 90, 255), red);
  EXPECT_EQ(cv::countNonZero(red), 0);
  // Away from the figure the background is untouched.
  EXPECT_EQ(cv::norm(plate.bgr(cv::Rect(0, 0, 150, 270)), background(cv::Rect(0, 0, 150, 270)), cv::NORM_INF), 0);
}

}  // namespace
}  // namespace reenact::pipeline

namespace reenact::pipeline {
namespace {

// Around a plain surface the smooth fill is kept: FSR is for regions that edges run up to.
TEST(CleanPlate, APlainWallKeepsTheSmoothFill) {
  cv::Mat wall(180, 320, CV_8UC3, cv::Scalar(200, 190, 215));
  cv::Mat noise(wall.size(), CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(1));
  wall += noise;
  std::vector<cv::Mat> frames, masks;
  for (int i = 0; i < 6; ++i) {
    cv::Mat frame = wall.clone(), mask = cv::Mat::zeros(wall.size(), CV_8U);
    cv::rectangle(mask, cv::Rect(140 + i, 40, 40, 120), cv::Scalar(255), cv::FILLED);
    frame.setTo(cv::Scalar(30, 30, 30), mask);
    frames.push_back(frame), masks.push_back(mask);
  }
  CleanPlateOptions smooth;
  smooth.fill = PlateFill::kPushPull;
  const CleanPlate chosen = build_clean_plate(frames, masks, {}), pushed = build_clean_plate(frames, masks, smooth);
  ASSERT_GT(chosen.hole_fraction, 0.05);
  EXPECT_EQ(cv::norm(chosen.bgr, pushed.bgr, cv::NORM_INF), 0);
  EXPECT_LT(chosen.hole_contrast, 1.0);
}

// A person who stays in front of a plain wall casts a shadow beside them on every frame: the plate
// loses most of it (within 5 grey levels of the wall, from 12 below), the wall's foot (a step of 40 grey
// levels to the floor) stays as sharp as it is away from the person, and a wall with edges is left
// as it is.
TEST(CleanPlate, APlainWallLosesThePersonsShadowAndKeepsItsFloorLine) {
  auto scene = [](bool boards) {
    cv::Mat wall(240, 320, CV_8UC3, cv::Scalar(200, 195, 210));
    wall(cv::Rect(0, 170, 320, 70)).setTo(cv::Scalar(240, 238, 245));  // the floor, brighter
    if (boards)
      for (int x = 0; x < 320; x += 16) cv::line(wall, {x, 0}, {x, 169}, cv::Scalar(90, 90, 90), 2);
    cv::Mat noise(wall.size(), CV_8UC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(1));
    return cv::Mat(wall + noise);
  };
  auto soft_shadow = [](const cv::Size& size, const cv::Rect& where) {  // 12 grey levels, soft edges
    cv::Mat m = cv::Mat::zeros(size, CV_32F);
    m(where).setTo(12.0);
    cv::GaussianBlur(m, m, cv::Size(), 4.0);
    cv::Mat m3, out;
    cv::merge(std::vector<cv::Mat>{m, m, m}, m3);
    m3.convertTo(out, CV_8UC3);
    return out;
  };
  std::vector<cv::Mat> frames, masks;
  const cv::Mat wall = scene(false);
  for (int i = 0; i < 8; ++i) {
    cv::Mat frame = wall.clone(), mask = cv::Mat::zeros(wall.size(), CV_8U);
    const cv::Rect body(140 + i, 40, 30, 150);
    mask(body).setTo(255);
    frame -= soft_shadow(wall.size(), cv::Rect(body.x + 30, 60, 28, 120));  // on the wall beside her
    frame.setTo(cv::Scalar(40, 30, 60), mask);
    frames.push_back(frame), masks.push_back(mask);
  }
  CleanPlateOptions off;
  off.shadow_close_fraction = 0;
  const CleanPlate before = build_clean_plate(frames, masks, off), after = build_clean_plate(frames, masks, {});
  const cv::Rect shadow(190, 80, 12, 80);  // free on every frame, and always in the shadow
  const double wall_grey = cv::mean(wall(shadow))[0];
  EXPECT_LT(cv::mean(before.bgr(shadow))[0], wall_grey - 9) << "without the lift the shadow stays";
  EXPECT_GT(cv::mean(after.bgr(shadow))[0], wall_grey - 5.0);
  EXPECT_LT(cv::mean(after.bgr(shadow))[0], wall_grey + 1.0) << "no paler than the wall";
  EXPECT_GT(after.shadow_lift, 0);
  // The floor line: the step across it under the person as away from them.
  auto step = [](const cv::Mat& plate, int x) { return cv::mean(plate(cv::Rect(x, 174, 8, 6)))[0] - cv::mean(plate(cv::Rect(x, 160, 8, 6)))[0]; };
  EXPECT_NEAR(step(after.bgr, 200), step(after.bgr, 20), 4.0);
  EXPECT_GT(step(after.bgr, 200), 30);
  // A wall with edges is not a plain backdrop: nothing is lifted.
  const cv::Mat boards = scene(true);
  for (size_t i = 0; i < frames.size(); ++i) {
    cv::Mat f = boards.clone();
    f -= soft_shadow(boards.size(), cv::Rect(140 + static_cast<int>(i) + 30, 60, 28, 120));
    f.setTo(cv::Scalar(40, 30, 60), masks[i]);
    frames[i] = f;
  }
  ASSERT_GT(edge_share(boards), 0.01);
  const CleanPlate room = build_clean_plate(frames, masks, {}), room_off = build_clean_plate(frames, masks, off);
  EXPECT_EQ(room.shadow_lift, 0);
  EXPECT_EQ(cv::norm(room.bgr, room_off.bgr, cv::NORM_INF), 0);
}

// The plate leaves out the feet's region as well as the mask: the hull of both feet's ankle, heel
// and toe landmarks, grown by half a foot's length (white shoes the segmentation misses).
TEST(CleanPlate, ThePlatesPersonMaskCoversTheFeet) {
  const cv::Size size(320, 240);
  pose::FramePose p;
  p.found = true;
  const float pts[6][2] = {{100, 200}, {140, 202}, {95, 210}, {145, 212}, {115, 215}, {160, 214}};  // ankles, heels, toes
  for (int i = 0; i < 6; ++i) {
    p.landmarks.body[27 + i].image_px = {pts[i][0], pts[i][1], 0};
    p.landmarks.body[27 + i].presence = 0.9f;
  }
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  cv::rectangle(mask, cv::Rect(100, 40, 50, 150), cv::Scalar(255), cv::FILLED);  // the body, feet missed
  const cv::Mat out = plate_person_mask(p, mask, size);
  EXPECT_EQ(cv::countNonZero(out & mask), cv::countNonZero(mask)) << "the mask is kept";
  EXPECT_EQ(out.at<uint8_t>(210, 130), 255) << "between the feet";
  EXPECT_EQ(out.at<uint8_t>(214, 160), 255) << "a toe";
  EXPECT_EQ(out.at<uint8_t>(214, 168), 255) << "grown by half the longer foot (21 px heel to toe)";
  EXPECT_EQ(out.at<uint8_t>(214, 175), 0);
  EXPECT_EQ(out.at<uint8_t>(233, 130), 255) << "a foot's length below them: the shadow, a glossy floor's reflection";
  EXPECT_EQ(out.at<uint8_t>(233, 60), 0);
  EXPECT_EQ(cv::countNonZero(out.rowRange(0, 30)), 0) << "nothing above the body";
  // Seen from the front (heel and toe 3 px apart), a tenth of the body's height (nose to toe,
  // 175 px) below the feet instead: the floor's reflection of the shins.
  pose::FramePose front = p;
  const float toes[6][2] = {{110, 200}, {140, 200}, {110, 212}, {140, 212}, {111, 215}, {141, 215}};
  for (int i = 0; i < 6; ++i) front.landmarks.body[27 + i].image_px = {toes[i][0], toes[i][1], 0};
  front.landmarks.body[0].image_px = {125, 40, 0};  // the nose
  front.landmarks.body[0].presence = 0.9f;
  const cv::Mat frontal = plate_person_mask(front, mask, size);
  EXPECT_EQ(frontal.at<uint8_t>(230, 125), 255) << "17 px below the toes";
  EXPECT_EQ(frontal.at<uint8_t>(239, 60), 0);
  EXPECT_EQ(cv::countNonZero(frontal.rowRange(0, 30)), 0);
  p.found = false;
  EXPECT_EQ(cv::countNonZero(plate_person_mask(p, mask, size) != mask), 0) << "no pose: the mask alone";
}

}  // namespace
}  // namespace reenact::pipeline
