#include "pose/scene_verticals.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <opencv2/imgproc.hpp>

#include "pose/tracker.h"

namespace reenact::pose {
namespace {

constexpr int kWorkSide = 960;            // edges are found at this longer side (and scaled back)
constexpr double kMinLength = 0.05;       // of the frame's height
constexpr double kExcludeGrow = 0.02;     // the excluded region grows by this share of the longer side
constexpr int kMaxPairs = 4000;           // RANSAC hypotheses when there are more pairs than this
constexpr int kBootstrapRounds = 40;
constexpr double kMaxTiltFromImageUp_deg = 50;  // a camera pitched further than this is not assumed

double deg(double rad) { return rad * 180.0 / M_PI; }

struct Plane {
  Eigen::Vector3d n;  // unit normal of the plane through the camera centre and the segment
  double w;           // the segment's length (pixels)
  double x;           // its midpoint's column
  double tol;         // sine of the angle it may be off: kVerticalInlier_deg, or a pixel over its length
};

// Smallest eigenvector of the weighted scatter of the normals `pick` (indices into planes).
Eigen::Vector3d refit(const std::vector<Plane>& planes, const std::vector<int>& pick) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (int i : pick) s += planes[i].w * planes[i].n * planes[i].n.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  Eigen::Vector3d d = eig.eigenvectors().col(0);
  return d.y() > 0 ? Eigen::Vector3d(-d) : d;
}

}  // namespace

cv::Mat person_exclusion(const FramePose& p, cv::Size size) {
  cv::Mat region(size, CV_8U, cv::Scalar(0));
  if (!p.found) return region;
  if (!p.mask.empty()) cv::resize(p.mask, region, size, 0, 0, cv::INTER_LINEAR);
  float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
  for (const Landmark& l : p.landmarks.body)
    x0 = std::min(x0, l.image_px.x()), y0 = std::min(y0, l.image_px.y()), x1 = std::max(x1, l.image_px.x()),
    y1 = std::max(y1, l.image_px.y());
  const float g = 0.2f * (y1 - y0);
  cv::rectangle(region, cv::Point(cvRound(x0 - g), cvRound(y0 - g)), cv::Point(cvRound(x1 + g), cvRound(y1 + g)),
                cv::Scalar(255), cv::FILLED);
  return region;
}

std::vector<SceneSegment> scene_segments(const cv::Mat& bgr, const cv::Mat& exclude) {
  std::vector<SceneSegment> out;
  if (bgr.empty()) return out;
  const double scale = std::min(1.0, double(kWorkSide) / std::max(bgr.cols, bgr.rows));
  cv::Mat grey, small;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  if (scale < 1) cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  else small = grey;
  cv::Mat ex;  // the excluded region at the working size, grown
  if (!exclude.empty()) {
    cv::resize(exclude, ex, small.size(), 0, 0, cv::INTER_NEAREST);
    const int grow = std::max(1, static_cast<int>(std::lround(kExcludeGrow * std::max(small.cols, small.rows))));
    cv::dilate(ex > 0, ex, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow + 1, 2 * grow + 1)));
  }
  // LSD: sub-pixel segments, no thresholds to tune per video (a Hough transform's are a pixel
  // coarse: a 40-px vertical was 1.5 deg off the calibrated direction on vtest.avi).
  std::vector<cv::Vec4f> lines;
  cv::createLineSegmentDetector()->detect(small, lines);
  for (const cv::Vec4f& l : lines) {
    const double dx = l[2] - l[0], dy = l[3] - l[1];
    if (std::hypot(dx, dy) < kMinLength * small.rows) continue;
    if (deg(std::atan2(std::abs(dx), std::abs(dy))) > kVerticalCandidate_deg) continue;
    bool touches = false;  // a segment on or beside the person is theirs, not the scene's
    for (int k = 0; k <= 8 && !ex.empty() && !touches; ++k) {
      const int x = std::clamp(cvRound(l[0] + dx * k / 8), 0, ex.cols - 1), y = std::clamp(cvRound(l[1] + dy * k / 8), 0, ex.rows - 1);
      touches = ex.at<uint8_t>(y, x) != 0;
    }
    if (touches) continue;
    SceneSegment s;
    s.a = Eigen::Vector2d(l[0], l[1]) / scale, s.b = Eigen::Vector2d(l[2], l[3]) / scale;
    out.push_back(s);
  }
  return out;
}

SceneVerticals vertical_direction(const std::vector<SceneSegment>& segments, double focal, const Eigen::Vector2d& c,
                                  int width) {
  SceneVerticals v;
  v.segments = static_cast<int>(segments.size());
  std::vector<Plane> planes;
  for (const SceneSegment& s : segments) {
    const Eigen::Vector3d a((s.a.x() - c.x()) / focal, (s.a.y() - c.y()) / focal, 1.0);
    const Eigen::Vector3d b((s.b.x() - c.x()) / focal, (s.b.y() - c.y()) / focal, 1.0);
    const Eigen::Vector3d n = a.cross(b);
    if (n.norm() < 1e-12) continue;
    const double length = (s.b - s.a).norm();
    const double tol = std::max(std::sin(kVerticalInlier_deg * M_PI / 180.0), 1.0 / std::max(1.0, length));
    planes.push_back({n.normalized(), length, 0.5 * (s.a.x() + s.b.x()), tol});
  }
  const int n = static_cast<int>(planes.size());
  if (n < kMinVerticalSegments) {
    v.note = std::to_string(n) + " near-vertical scene edges (" + std::to_string(kMinVerticalSegments) + " needed)";
    return v;
  }
  auto inliers_of = [&](const Eigen::Vector3d& d, double* score) {
    std::vector<int> in;
    double s = 0;
    for (int i = 0; i < n; ++i)
      if (std::abs(planes[i].n.dot(d)) <= planes[i].tol) in.push_back(i), s += planes[i].w;
    if (score) *score = s;
    return in;
  };
  // Hypotheses: every pair, or a fixed-seed sample of them (the same video, the same answer).
  std::vector<std::pair<int, int>> pairs;
  if (static_cast<int64_t>(n) * (n - 1) / 2 <= kMaxPairs) {
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) pairs.push_back({i, j});
  } else {
    std::mt19937 rng(4242);
    std::uniform_int_distribution<int> pick(0, n - 1);
    while (static_cast<int>(pairs.size()) < kMaxPairs) {
      const int i = pick(rng), j = pick(rng);
      if (i != j) pairs.push_back({i, j});
    }
  }
  double best_score = -1;
  Eigen::Vector3d best = -Eigen::Vector3d::UnitY();
  for (const auto& [i, j] : pairs) {
    Eigen::Vector3d d = planes[i].n.cross(planes[j].n);
    if (d.norm() < std::sin(0.5 * M_PI / 180.0)) continue;  // (nearly) the same line: no direction
    d.normalize();
    if (d.y() > 0) d = -d;
    if (deg(std::acos(std::clamp(-d.y(), -1.0, 1.0))) > kMaxTiltFromImageUp_deg) continue;
    double score = 0;
    inliers_of(d, &score);
    if (score > best_score) best_score = score, best = d;
  }
  std::vector<int> in = inliers_of(best, nullptr);
  if (in.size() >= 2) {
    best = refit(planes, in);
    in = inliers_of(best, nullptr);
  }
  v.up = best;
  v.inliers = static_cast<int>(in.size());
  if (v.inliers < kMinVerticalSegments) {
    v.note = std::to_string(v.inliers) + " of " + std::to_string(n) + " near-vertical scene edges meet in one point (" +
             std::to_string(kMinVerticalSegments) + " needed)";
    return v;
  }
  double lo = 1e18, hi = -1e18, sq = 0, total = 0;
  for (int i : in) {
    lo = std::min(lo, planes[i].x), hi = std::max(hi, planes[i].x);
    sq += planes[i].w * std::pow(planes[i].n.dot(best), 2), total += planes[i].w;
  }
  v.spread = (hi - lo) / std::max(1, width);
  v.residual_deg = deg(std::asin(std::min(1.0, std::sqrt(sq / total))));
  std::mt19937 rng(777);
  std::uniform_int_distribution<int> pick(0, v.inliers - 1);
  std::vector<double> angles;
  for (int r = 0; r < kBootstrapRounds; ++r) {
    std::vector<int> sample(in.size());
    for (int& i : sample) i = in[pick(rng)];
    angles.push_back(deg(std::acos(std::clamp(refit(planes, sample).dot(best), -1.0, 1.0))));
  }
  std::sort(angles.begin(), angles.end());
  v.uncertainty_deg = angles[static_cast<size_t>(0.84 * (angles.size() - 1))];
  char buf[200];
  if (v.spread < kMinVerticalSpread) {
    std::snprintf(buf, sizeof buf, "the %d agreeing scene edges span %.0f %% of the width (%.0f %% needed)", v.inliers,
                  100 * v.spread, 100 * kMinVerticalSpread);
    v.note = buf;
    return v;
  }
  if (v.uncertainty_deg > kMaxVerticalUncertainty_deg) {
    std::snprintf(buf, sizeof buf, "the scene edges' direction is uncertain by %.1f deg (%.1f allowed)", v.uncertainty_deg,
                  kMaxVerticalUncertainty_deg);
    v.note = buf;
    return v;
  }
  v.found = true;
  std::snprintf(buf, sizeof buf, "%d of %d near-vertical scene edges, across %.0f %% of the width, within %.1f deg", v.inliers,
                n, 100 * v.spread, v.uncertainty_deg);
  v.note = buf;
  return v;
}

}  // namespace reenact::pose
