#include "pipeline/render/pose_overlay.h"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

namespace reenact::pipeline {
namespace {

// BlazePose's 33-landmark connections (MediaPipe POSE_CONNECTIONS), body part only.
const std::pair<int, int> kConnections[] = {
    {11, 12}, {11, 13}, {13, 15}, {15, 17}, {15, 19}, {15, 21}, {17, 19}, {12, 14}, {14, 16}, {16, 18},
    {16, 20}, {16, 22}, {18, 20}, {11, 23}, {12, 24}, {23, 24}, {23, 25}, {24, 26}, {25, 27}, {26, 28},
    {27, 29}, {28, 30}, {29, 31}, {30, 32}, {27, 31}, {28, 32}, {0, 1},   {1, 2},   {2, 3},   {3, 7},
    {0, 4},   {4, 5},   {5, 6},   {6, 8},   {9, 10}};

// BlazePose numbering: odd indices from 1 are the left side, even from 2 the right (0 = nose).
cv::Scalar side_colour(int a, int b) {
  auto side = [](int j) { return j == 0 ? 0 : (j % 2 == 1 ? 1 : 2); };
  const int s = side(a) == side(b) ? side(a) : 0;
  return s == 1 ? cv::Scalar(200, 110, 30) : s == 2 ? cv::Scalar(40, 50, 210) : cv::Scalar(150, 150, 150);
}

cv::Point px(const Eigen::Vector3f& p) { return {static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))}; }

}  // namespace

cv::Mat draw_pose_overlay(const cv::Mat& bgr, const pose::FramePose& pose) {
  cv::Mat out = bgr.clone();
  const int thickness = std::max(2, bgr.cols / 400);
  if (pose.found) {
    if (!pose.mask.empty()) {  // tint the person green
      cv::Mat tint(out.size(), out.type(), cv::Scalar(60, 200, 60));
      cv::Mat blended;
      cv::addWeighted(out, 0.65, tint, 0.35, 0, blended);
      blended.copyTo(out, pose.mask);
    }
    // ROI: the rotated square the landmark model saw.
    const cv::RotatedRect rect(cv::Point2f(pose.roi.centre_px.x(), pose.roi.centre_px.y()),
                               cv::Size2f(pose.roi.side_px, pose.roi.side_px), pose.roi.rotation_rad * 180.0f / CV_PI);
    cv::Point2f corners[4];
    rect.points(corners);
    for (int k = 0; k < 4; ++k) cv::line(out, corners[k], corners[(k + 1) % 4], cv::Scalar(0, 200, 255), thickness, cv::LINE_AA);
    const auto& body = pose.landmarks.body;
    for (const auto& [a, b] : kConnections)
      if (body[a].visibility > 0.3f && body[b].visibility > 0.3f)
        cv::line(out, px(body[a].image_px), px(body[b].image_px), side_colour(a, b), thickness + 1, cv::LINE_AA);
    for (int j = 0; j < 33; ++j)
      if (body[j].visibility > 0.3f) cv::circle(out, px(body[j].image_px), thickness + 1, side_colour(j, j), cv::FILLED, cv::LINE_AA);
  }
  const std::string status = pose.found ? fmt::format("frame {}  {:.2f} s  pose {:.2f}{}", pose.index, pose.pts_s, pose.pose_score,
                                                      pose.detected ? "  (detected)" : "")
                                        : fmt::format("frame {}  {:.2f} s  no person", pose.index, pose.pts_s);
  const double scale = std::max(0.5, bgr.cols / 1400.0);
  cv::putText(out, status, {12, static_cast<int>(30 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 4, cv::LINE_AA);
  cv::putText(out, status, {12, static_cast<int>(30 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

}  // namespace reenact::pipeline
