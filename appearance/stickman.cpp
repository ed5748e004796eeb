#include "appearance/stickman.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/core/skeleton.h"

namespace reenact::appearance {
namespace {

using namespace reenact::h36m;

constexpr std::array<std::pair<int, int>, 5> kRightLimbs = {
    {{kRAnkle, kRKnee}, {kRKnee, kRHip}, {kRHip, kRShoulder}, {kRShoulder, kRElbow}, {kRElbow, kRWrist}}};
constexpr std::array<std::pair<int, int>, 5> kLeftLimbs = {
    {{kLAnkle, kLKnee}, {kLKnee, kLHip}, {kLHip, kLShoulder}, {kLShoulder, kLElbow}, {kLElbow, kLWrist}}};
constexpr std::array<std::pair<int, int>, 2> kHead = {{{kThorax, kNeckNose}, {kNeckNose, kHeadTop}}};

// Sub-pixel lines: OpenCV's shift argument takes fixed-point coordinates.
constexpr int kShift = 4;
cv::Point fixed(const Eigen::Vector2f& p) {
  return {static_cast<int>(std::lround(p.x() * (1 << kShift))), static_cast<int>(std::lround(p.y() * (1 << kShift)))};
}

}  // namespace

BodyKeypoints BodyKeypoints::mirrored(int width) const {
  // The joint that takes a joint's place when the picture is mirrored: its other-side twin.
  static constexpr std::array<int, 17> kTwin = {kPelvis, kLHip,   kLKnee,     kLAnkle,    kRHip,      kRKnee,
                                                kRAnkle, kSpine,  kThorax,    kNeckNose,  kHeadTop,   kRShoulder,
                                                kRElbow, kRWrist, kLShoulder, kLElbow,    kLWrist};
  BodyKeypoints out;
  for (int j = 0; j < 17; ++j) {
    const int t = kTwin[j];
    out.px[j] = {static_cast<float>(width - 1) - px[t].x(), px[t].y()};
    out.visibility[j] = visibility[t];
  }
  return out;
}

cv::Mat draw_stickman(const BodyKeypoints& kp, int size, const StickmanOptions& options) {
  std::vector<cv::Mat> planes(options.channels);
  for (cv::Mat& p : planes) p = cv::Mat::zeros(size, size, CV_8U);
  const int width = std::max(1, static_cast<int>(std::lround(options.line_width_px * size / 128.0)));
  auto line = [&](cv::Mat& plane, int a, int b, int value) {
    cv::line(plane, fixed(kp.px[a]), fixed(kp.px[b]), cv::Scalar(value), width, cv::LINE_AA, kShift);
  };
  const std::array<cv::Point, 4> torso = {fixed(kp.px[kLHip]), fixed(kp.px[kLShoulder]), fixed(kp.px[kRShoulder]),
                                          fixed(kp.px[kRHip])};
  cv::fillConvexPoly(planes[2], torso.data(), 4, cv::Scalar(255), cv::LINE_AA, kShift);
  for (const auto& [a, b] : kRightLimbs) line(planes[0], a, b, 255);
  for (const auto& [a, b] : kLeftLimbs) line(planes[1], a, b, 255);
  for (const auto& [a, b] : kHead) {
    if (options.channels == 4) {
      line(planes[3], a, b, 255);
    } else {
      line(planes[0], a, b, 127);
      line(planes[1], a, b, 127);
    }
  }
  cv::Mat out;
  cv::merge(planes, out);
  return out;
}

}  // namespace reenact::appearance
