// The pure metrics of appearance/evaluation.h: composites, PSNR, SSIM, L1, flicker, pose retrieval
// and keypoint agreement.
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "appearance/evaluation.h"
#include "io/core/error.h"

namespace reenact::appearance {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require_same_size(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.empty() || a.size() != b.size() || a.type() != b.type())
    throw Error(ErrorCode::kInternal, std::string(what) + ": images must be non-empty and of the same size and type, got " +
                                          std::to_string(a.cols) + "x" + std::to_string(a.rows) + " and " +
                                          std::to_string(b.cols) + "x" + std::to_string(b.rows));
}

// SSIM of one 8-bit channel: the map of Wang et al. (2004), eq. 13, averaged over the window
// positions that lie inside the image (their ssim_index.m filters 'valid').
double ssim_channel(const cv::Mat& a8, const cv::Mat& b8) {
  constexpr double kC1 = (0.01 * 255) * (0.01 * 255), kC2 = (0.03 * 255) * (0.03 * 255);
  cv::Mat x, y;
  a8.convertTo(x, CV_64F);
  b8.convertTo(y, CV_64F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REPLICATE);
    return out;
  };
  const cv::Mat mx = blur(x), my = blur(y);
  const cv::Mat mxx = mx.mul(mx), myy = my.mul(my), mxy = mx.mul(my);
  const cv::Mat sxx = blur(x.mul(x)) - mxx, syy = blur(y.mul(y)) - myy, sxy = blur(x.mul(y)) - mxy;
  const cv::Mat num = (2 * mxy + kC1).mul(2 * sxy + kC2);
  const cv::Mat den = (mxx + myy + kC1).mul(sxx + syy + kC2);
  cv::Mat map;
  cv::divide(num, den, map);
  return cv::mean(map(cv::Rect(5, 5, map.cols - 10, map.rows - 10)))[0];
}

}  // namespace

cv::Mat composite_over_grey(const cv::Mat& bgr, const cv::Mat& alpha) {
  if (bgr.type() != CV_8UC3 || alpha.type() != CV_8U || bgr.size() != alpha.size())
    throw Error(ErrorCode::kInternal, "composite_over_grey: needs CV_8UC3 colour and CV_8U alpha of one size");
  cv::Mat colour, a, a3;
  bgr.convertTo(colour, CV_32FC3);
  alpha.convertTo(a, CV_32F, 1.0 / 255);
  cv::merge(std::vector<cv::Mat>{a, a, a}, a3);
  const cv::Mat mixed = colour.mul(a3) + (cv::Scalar::all(1.0) - a3) * 128.0;
  cv::Mat out;
  mixed.convertTo(out, CV_8UC3);  // rounds to nearest
  return out;
}

double psnr(const cv::Mat& a, const cv::Mat& b) {
  require_same_size(a, b, "psnr");
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) / (static_cast<double>(a.total()) * a.channels());
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10 * std::log10(255.0 * 255.0 / mse);
}

double ssim(const cv::Mat& a, const cv::Mat& b) {
  require_same_size(a, b, "ssim");
  if (a.depth() != CV_8U || a.cols < 11 || a.rows < 11)
    throw Error(ErrorCode::kInternal, "ssim: needs 8-bit images of at least 11x11 pixels");
  std::vector<cv::Mat> ca, cb;
  cv::split(a, ca);
  cv::split(b, cb);
  double sum = 0;
  for (size_t c = 0; c < ca.size(); ++c) sum += ssim_channel(ca[c], cb[c]);
  return sum / ca.size();
}

double mean_abs_difference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region) {
  require_same_size(a, b, "mean_abs_difference");
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  if (region.empty()) return cv::sum(diff).dot(cv::Scalar::all(1)) / (255.0 * a.total() * a.channels());
  if (region.type() != CV_8U || region.size() != a.size())
    throw Error(ErrorCode::kInternal, "mean_abs_difference: the region must be CV_8U of the images' size");
  const int n = cv::countNonZero(region);
  if (n == 0) return kNaN;
  const cv::Scalar s = cv::sum(diff.setTo(cv::Scalar::all(0), region == 0));
  return s.dot(cv::Scalar::all(1)) / (255.0 * n * a.channels());
}

cv::Mat colour_histogram(const cv::Mat& bgr, const cv::Mat& mask) {
  if (bgr.type() != CV_8UC3 || mask.type() != CV_8U || bgr.size() != mask.size())
    throw Error(ErrorCode::kInternal, "colour_histogram: needs a BGR image and a mask of its size");
  cv::Mat inner;
  cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  cv::Mat h = cv::Mat::zeros(1, 512, CV_64F);
  double n = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
    const uchar* m = inner.ptr<uchar>(y);
    for (int x = 0; x < bgr.cols; ++x)
      if (m[x]) h.at<double>(0, (p[x][0] >> 5) * 64 + (p[x][1] >> 5) * 8 + (p[x][2] >> 5)) += 1, n += 1;
  }
  if (n > 0) h /= n;
  return h;
}

double histogram_distance(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1) / 2; }

double masked_l1(const cv::Mat& pred, const cv::Mat& truth, const cv::Mat& mask, int dilation_px) {
  cv::Mat region = mask > 0;
  if (dilation_px > 0)
    cv::dilate(region, region,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * dilation_px + 1, 2 * dilation_px + 1)));
  return mean_abs_difference(pred, truth, region);
}

std::pair<double, double> flicker_terms(const cv::Mat& pred_prev, const cv::Mat& pred, const cv::Mat& truth_prev,
                                        const cv::Mat& truth, const cv::Mat& mask_prev, const cv::Mat& mask) {
  const cv::Mat region = (mask_prev > 0) | (mask > 0);
  return {mean_abs_difference(pred, pred_prev, region), mean_abs_difference(truth, truth_prev, region)};
}

double flicker_ratio(const std::vector<cv::Mat>& pred, const std::vector<cv::Mat>& truth,
                     const std::vector<cv::Mat>& masks, const std::vector<int64_t>& frame) {
  if (pred.size() != truth.size() || pred.size() != masks.size() || pred.size() != frame.size())
    throw Error(ErrorCode::kInternal, "flicker_ratio: give one truth, mask and frame index per prediction");
  double sum_pred = 0, sum_truth = 0;
  int pairs = 0;
  for (size_t i = 1; i < pred.size(); ++i) {
    if (frame[i] != frame[i - 1] + 1) continue;
    const auto [p, t] = flicker_terms(pred[i - 1], pred[i], truth[i - 1], truth[i], masks[i - 1], masks[i]);
    if (std::isnan(p)) continue;
    sum_pred += p, sum_truth += t, ++pairs;
  }
  return pairs ? sum_pred / sum_truth : kNaN;
}

double torso_length_px(const BodyKeypoints& j) {
  const Eigen::Vector2f shoulders = 0.5f * (j.px[11] + j.px[14]), hips = 0.5f * (j.px[4] + j.px[1]);
  return (shoulders - hips).norm();
}

std::array<Eigen::Vector2f, 17> aligned_pose(const BodyKeypoints& joints) {
  const double torso = torso_length_px(joints);
  const float scale = torso > 1e-6 ? static_cast<float>(1 / torso) : 1.0f;  // a degenerate pose keeps its px
  std::array<Eigen::Vector2f, 17> out;
  for (int k = 0; k < 17; ++k) out[k] = (joints.px[k] - joints.px[0]) * scale;
  return out;
}

int nearest_pose(const BodyKeypoints& query, const std::vector<BodyKeypoints>& candidates) {
  const std::array<Eigen::Vector2f, 17> q = aligned_pose(query);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < candidates.size(); ++i) {
    const std::array<Eigen::Vector2f, 17> c = aligned_pose(candidates[i]);
    double d = 0;
    for (int k = 0; k < 17; ++k) d += (q[k] - c[k]).norm();
    if (d < best_d) best_d = d, best = static_cast<int>(i);
  }
  return best;
}

PoseAgreement pose_agreement(const std::array<Eigen::Vector3f, 17>& coco, const BodyKeypoints& conditioning,
                             double min_score) {
  const double torso = std::max(torso_length_px(conditioning), 1e-6);
  PoseAgreement a;
  for (int k = 0; k < 17; ++k) {
    const int j = kH36mFromCoco[k];
    if (j < 0) continue;
    const int part = body_part_of_coco(k);
    if (coco[k].z() < min_score) {
      ++a.missed, ++a.part_missed[part];
      continue;
    }
    const double d = (coco[k].head<2>() - conditioning.px[j]).norm() / torso;
    a.distance_sum += d, a.part_distance_sum[part] += d;
    ++a.detected, ++a.part_detected[part];
  }
  return a;
}

PoseAgreement judge_agreement(const std::array<Eigen::Vector3f, 17>& render, const std::array<Eigen::Vector3f, 17>& real,
                              const BodyKeypoints& conditioning, double min_score) {
  const double torso = std::max(torso_length_px(conditioning), 1e-6);
  PoseAgreement a;
  for (int k = 0; k < 17; ++k) {
    if (kH36mFromCoco[k] < 0 || real[k].z() < min_score) continue;
    const int part = body_part_of_coco(k);
    if (render[k].z() < min_score) {
      ++a.missed, ++a.part_missed[part];
      continue;
    }
    const double d = (render[k].head<2>() - real[k].head<2>()).norm() / torso;
    a.distance_sum += d, a.part_distance_sum[part] += d;
    ++a.detected, ++a.part_detected[part];
  }
  return a;
}

}  // namespace reenact::appearance
