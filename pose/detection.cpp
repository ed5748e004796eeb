#include "pose/detection.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "pose/anchors.h"

namespace reenact::pose {
namespace {

constexpr float kScoreClip = 100.0f;  // TensorsToDetections score_clipping_thresh
constexpr float kScale = static_cast<float>(kDetectorInputSize);  // x/y/w/h_scale

float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

}  // namespace

Letterbox Letterbox::for_image(int width_px, int height_px) {
  if (width_px <= 0 || height_px <= 0)
    throw Error(ErrorCode::kInput, "letterbox of a " + std::to_string(width_px) + "x" + std::to_string(height_px) +
                                       " image: the image is empty");
  const float side = static_cast<float>(std::max(width_px, height_px));
  Letterbox lb;
  lb.pad_left = lb.pad_right = (side - width_px) / (2.0f * side);
  lb.pad_top = lb.pad_bottom = (side - height_px) / (2.0f * side);
  return lb;
}

Eigen::Vector2f Letterbox::remove(const Eigen::Vector2f& square) const {
  return {(square.x() - pad_left) / (1.0f - pad_left - pad_right),
          (square.y() - pad_top) / (1.0f - pad_top - pad_bottom)};
}

Eigen::Vector2f Letterbox::apply(const Eigen::Vector2f& image) const {
  return {image.x() * (1.0f - pad_left - pad_right) + pad_left, image.y() * (1.0f - pad_top - pad_bottom) + pad_top};
}

Detection Letterbox::remove(const Detection& square) const {
  Detection out = square;
  out.centre = remove(square.centre);
  out.size = {square.size.x() / (1.0f - pad_left - pad_right), square.size.y() / (1.0f - pad_top - pad_bottom)};
  for (size_t k = 0; k < out.keypoints.size(); ++k) out.keypoints[k] = remove(square.keypoints[k]);
  return out;
}

DetectorInput detector_input(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw Error(ErrorCode::kInput, "detector input: expected a non-empty CV_8UC3 BGR image, got type " +
                                       std::to_string(bgr.type()) + " of " + std::to_string(bgr.cols) + "x" +
                                       std::to_string(bgr.rows));
  DetectorInput in;
  in.letterbox = Letterbox::for_image(bgr.cols, bgr.rows);
  // Square of side max(W, H) centred on the image; output pixel u samples the image at
  // u·side/224 + W/2 − side/2 (rect corners → output corners, as MediaPipe's warp does).
  const double side = std::max(bgr.cols, bgr.rows);
  const double s = side / kDetectorInputSize;
  const cv::Matx23d out_to_image(s, 0, bgr.cols / 2.0 - side / 2.0, 0, s, bgr.rows / 2.0 - side / 2.0);
  cv::Mat square, rgb, f32;
  cv::warpAffine(bgr, square, out_to_image, cv::Size(kDetectorInputSize, kDetectorInputSize),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::cvtColor(square, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(f32, CV_32FC3, 1.0 / 127.5, -1.0);
  in.nhwc.assign(f32.ptr<float>(), f32.ptr<float>() + f32.total() * 3);
  return in;
}

std::vector<Detection> decode_detections(const std::vector<float>& raw, float min_score) {
  const size_t expected = static_cast<size_t>(kDetectorAnchorCount) * kDetectorValuesPerAnchor;
  if (raw.size() != expected)
    throw Error(ErrorCode::kModel, "detector output has " + std::to_string(raw.size()) + " values, expected 2254 x 13 = " +
                                       std::to_string(expected) + ": not the blazepose-detector model?");
  const auto& anchors = detector_anchors();
  std::vector<Detection> out;
  for (int i = 0; i < kDetectorAnchorCount; ++i) {
    const float* r = raw.data() + static_cast<size_t>(i) * kDetectorValuesPerAnchor;
    const float score = sigmoid(std::clamp(r[0], -kScoreClip, kScoreClip));
    if (score < min_score) continue;
    const Eigen::Vector2f& a = anchors[i];
    Detection d;
    d.score = score;
    d.centre = {r[1] / kScale + a.x(), r[2] / kScale + a.y()};
    d.size = {r[3] / kScale, r[4] / kScale};
    for (int k = 0; k < 4; ++k) d.keypoints[k] = {r[5 + 2 * k] / kScale + a.x(), r[6 + 2 * k] / kScale + a.y()};
    out.push_back(d);
  }
  return out;
}

float box_iou(const Detection& a, const Detection& b) {
  const Eigen::Vector2f a0 = a.centre - a.size / 2.0f, a1 = a.centre + a.size / 2.0f;
  const Eigen::Vector2f b0 = b.centre - b.size / 2.0f, b1 = b.centre + b.size / 2.0f;
  const float iw = std::min(a1.x(), b1.x()) - std::max(a0.x(), b0.x());
  const float ih = std::min(a1.y(), b1.y()) - std::max(a0.y(), b0.y());
  if (iw <= 0 || ih <= 0) return 0.0f;
  const float inter = iw * ih;
  const float uni = a.size.prod() + b.size.prod() - inter;
  return uni > 0 ? inter / uni : 0.0f;
}

std::vector<Detection> weighted_nms(std::vector<Detection> detections, float iou_threshold) {
  // stable: equal scores keep anchor order, like MediaPipe's sort of indexed scores.
  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  std::vector<Detection> out;
  std::vector<Detection> remaining = std::move(detections);
  while (!remaining.empty()) {
    const Detection best = remaining.front();
    std::vector<Detection> rest;
    Detection merged = best;  // keeps the best score
    merged.centre.setZero();
    merged.size.setZero();
    for (auto& kp : merged.keypoints) kp.setZero();
    float total = 0.0f;
    size_t clustered = 0;
    for (const Detection& d : remaining) {  // includes best itself (IoU 1)
      if (box_iou(d, best) <= iou_threshold) {
        rest.push_back(d);
        continue;
      }
      ++clustered;
      total += d.score;
      // Averaging the corners, as MediaPipe does, equals averaging centre and size.
      merged.centre += d.score * d.centre;
      merged.size += d.score * d.size;
      for (size_t k = 0; k < merged.keypoints.size(); ++k) merged.keypoints[k] += d.score * d.keypoints[k];
    }
    if (total > 0) {
      merged.centre /= total;
      merged.size /= total;
      for (auto& kp : merged.keypoints) kp /= total;
    } else {
      merged = best;  // zero scores or a zero-size box (IoU with itself 0): keep it as it is
      if (clustered == 0) rest.erase(rest.begin());  // best was not clustered; drop it so the loop ends
    }
    out.push_back(merged);
    remaining = std::move(rest);
  }
  return out;
}

}  // namespace reenact::pose
