// The exemplar fill on a real room (the walk clip's first frame): a region cut across the wall's
// blocks, its dark baseboard and the carpet is rebuilt from the frame around it — nearer to what
// was there than the smooth and the frequency-selective fills, the baseboard running on through
// it, every other pixel untouched, the same result on every call.
#include <gtest/gtest.h>

#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/xphoto/inpainting.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/patch_fill.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

cv::Mat room() {
  io::VideoReader reader(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"));
  io::Frame f;
  EXPECT_TRUE(reader.read(f));
  cv::Mat small;
  cv::resize(f.bgr, small, cv::Size(480, 270), 0, 0, cv::INTER_AREA);
  return small;
}

TEST(PatchFill, RebuildsAStandingFiguresRegionFromTheRoomAroundIt) {
  const cv::Mat truth = room();
  // A figure's region over wall, baseboard (rows ~205-212) and carpet.
  cv::Mat region = cv::Mat::zeros(truth.size(), CV_8U);
  cv::rectangle(region, cv::Rect(200, 120, 36, 120), cv::Scalar(255), cv::FILLED);
  cv::circle(region, cv::Point(218, 108), 14, cv::Scalar(255), cv::FILLED);
  cv::Mat weight;
  cv::Mat(region == 0).convertTo(weight, CV_32F, 1 / 255.0);
  const cv::Mat smooth = push_pull_fill(truth, weight);  // the guess the plate holds before
  cv::Mat fsr;
  cv::xphoto::inpaint(smooth, region == 0, fsr, cv::xphoto::INPAINT_FSR_FAST);
  const cv::Mat filled = patch_fill(smooth, region, {}, {});
  const double e = region_error(filled, truth, region), e_smooth = region_error(smooth, truth, region),
               e_fsr = region_error(fsr, truth, region);
  std::printf("[ patch ] error against the room inside the region: %.2f grey levels (push-pull %.2f, FSR %.2f)\n", e,
              e_smooth, e_fsr);
  EXPECT_LT(e, 0.8 * e_smooth);
  EXPECT_LT(e, e_fsr);
  // The baseboard runs on: its rows inside the region are as dark as beside it.
  const cv::Rect board_in(204, 206, 28, 5), board_beside(150, 206, 40, 5);
  cv::Mat grey, grey_truth;
  cv::cvtColor(filled, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(truth, grey_truth, cv::COLOR_BGR2GRAY);
  EXPECT_NEAR(cv::mean(grey(board_in))[0], cv::mean(grey_truth(board_beside))[0], 15);
  EXPECT_LT(cv::mean(grey(board_in))[0], cv::mean(grey(cv::Rect(204, 170, 28, 20)))[0] - 40) << "darker than the wall above";
  // Outside the region nothing changes; the fill is deterministic.
  EXPECT_EQ(cv::norm(filled, smooth, cv::NORM_INF, region == 0), 0);
  EXPECT_EQ(cv::norm(filled, patch_fill(smooth, region, {}, {}), cv::NORM_INF), 0);
}

TEST(PatchFill, TakesNoSourceFromExcludedPixelsOrForeignColours) {
  cv::Mat img = room();
  cv::Mat region = cv::Mat::zeros(img.size(), CV_8U);
  cv::rectangle(region, cv::Rect(100, 60, 30, 60), cv::Scalar(255), cv::FILLED);
  // A red block far off on the wall: a colour the region's surroundings do not have.
  img(cv::Rect(300, 40, 40, 40)).setTo(cv::Scalar(0, 0, 255));
  const cv::Mat filled = patch_fill(img, region, {}, {});
  cv::Mat red;
  cv::inRange(filled, cv::Scalar(0, 0, 150), cv::Scalar(100, 100, 255), red);
  EXPECT_EQ(cv::countNonZero(red & region), 0);
  // Everything but a ring around the region excluded: what fills it comes from that ring.
  cv::Mat exclude(img.size(), CV_8U, cv::Scalar(255)), ring;
  cv::dilate(region, ring, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(41, 41)));
  exclude.setTo(0, ring & ~region);
  EXPECT_NO_THROW(patch_fill(img, region, exclude, {}));
  // Nothing to take from: the image comes back as it was.
  const cv::Mat all(img.size(), CV_8U, cv::Scalar(255));
  EXPECT_EQ(cv::norm(patch_fill(img, region, all, {}), img, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(patch_fill(img, cv::Mat::zeros(img.size(), CV_8U), {}, {}), img, cv::NORM_INF), 0);
}

TEST(PatchFill, RejectsBadInput) {
  const cv::Mat img(40, 40, CV_8UC3, cv::Scalar::all(100));
  EXPECT_THROW(patch_fill(img, cv::Mat(20, 20, CV_8U, cv::Scalar(0)), {}, {}), Error);
  EXPECT_THROW(patch_fill(cv::Mat(40, 40, CV_8U, cv::Scalar(0)), cv::Mat(40, 40, CV_8U, cv::Scalar(0)), {}, {}), Error);
  PatchFillOptions even;
  even.patch = 6;
  EXPECT_THROW(patch_fill(img, cv::Mat(40, 40, CV_8U, cv::Scalar(0)), {}, even), Error);
}

}  // namespace
}  // namespace reenact::pipeline
