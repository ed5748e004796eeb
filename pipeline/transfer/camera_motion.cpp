#include "pipeline/transfer/camera_motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <spdlog/spdlog.h>

#include "io/core/error.h"

namespace reenact::pipeline {
namespace {

// Lucas-Kanade's minimum eigenvalue (per window pixel) a reference corner must reach: below it the
// corner is noise on a plain wall. Frames are tracked with a tenth of it.
constexpr double kMinEigen = 1e-3;

cv::Point2d apply(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

std::array<cv::Point2d, 4> corners(cv::Size s) {
  return {cv::Point2d(0, 0), cv::Point2d(s.width, 0), cv::Point2d(s.width, s.height), cv::Point2d(0, s.height)};
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// frame ~ gain * reference + offset over one channel's background pixels, robustly (two rounds of
// least squares without the pixels beyond 3 MADs: what moved, what the mask missed). A background of
// one tone cannot tell gain from offset: the gain alone then.
std::pair<double, double> fit_exposure(const std::vector<double>& r, const std::vector<double>& w) {
  if (r.size() < 100) return {1.0, 0.0};
  std::vector<uint8_t> keep(r.size(), 1);
  double gain = 1, offset = 0;
  for (int round = 0; round < 3; ++round) {
    double n = 0, sr = 0, sw = 0, srr = 0, srw = 0;
    for (size_t i = 0; i < r.size(); ++i)
      if (keep[i]) n += 1, sr += r[i], sw += w[i], srr += r[i] * r[i], srw += r[i] * w[i];
    if (n < 50) break;
    const double var = srr / n - (sr / n) * (sr / n);
    if (var < 100) {
      gain = sw / std::max(sr, 1.0), offset = 0;
    } else {
      gain = (srw / n - sr / n * sw / n) / var;
      offset = sw / n - gain * sr / n;
    }
    std::vector<double> res;
    for (size_t i = 0; i < r.size(); ++i) res.push_back(std::abs(w[i] - gain * r[i] - offset));
    const double mad = median(res);
    for (size_t i = 0; i < r.size(); ++i) keep[i] = res[i] <= 3 * 1.4826 * mad + 1;
  }
  if (!(gain > 0.2 && gain < 5) || !std::isfinite(offset)) return {1.0, 0.0};
  return {gain, offset};
}

}  // namespace

void CameraMotionOptions::validate() const {
  if (analysis_width < 64 || analysis_width > 4096)
    throw Error(ErrorCode::kConfig, "camera motion analysis_width = " + std::to_string(analysis_width) + ": must be in [64, 4096]");
  if (max_features < 8) throw Error(ErrorCode::kConfig, "camera motion max_features must be >= 8");
  if (!(static_px > 0) || !(max_rms_px > 0)) throw Error(ErrorCode::kConfig, "camera motion thresholds must be > 0");
  if (!(min_inlier_fraction > 0 && min_inlier_fraction <= 1))
    throw Error(ErrorCode::kConfig, "camera motion min_inlier_fraction must be in (0, 1]");
  if (min_points < 4) throw Error(ErrorCode::kConfig, "camera motion min_points must be >= 4");
}

double corner_shift(const cv::Matx33d& h, cv::Size size) {
  double worst = 0;
  for (const cv::Point2d& c : corners(size)) worst = std::max(worst, cv::norm(apply(h, c) - c));
  return worst;
}

double corner_distance(const cv::Matx33d& a, const cv::Matx33d& b, cv::Size size) {
  double worst = 0;
  for (const cv::Point2d& c : corners(size)) worst = std::max(worst, cv::norm(apply(a, c) - apply(b, c)));
  return worst;
}

std::string CameraMotion::summary() const {
  std::ostringstream s;
  s.precision(3);
  if (!measurable) {
    s << "camera motion not measurable (the background has too few corners); taken as static";
  } else if (is_static) {
    s << "static camera (corners move at most " << max_corner_shift_px << " px)";
  } else {
    s << "moving camera: corners move up to " << max_corner_shift_px << " px against frame " << reference
      << "; fit residual median " << median_rms_px << " px, inliers at least " << 100 * min_inlier_fraction << " %; "
      << failed << " of " << frames.size() << " frames failed" << (aligned ? "" : " (alignment failed)");
  }
  return s.str();
}

CameraAligner::CameraAligner(const cv::Mat& reference_bgr, const cv::Mat& reference_mask,
                             const CameraMotionOptions& options, int64_t reference_index)
    : options_(options), full_size_(reference_bgr.size()) {
  options_.validate();
  if (reference_bgr.empty() || reference_bgr.type() != CV_8UC3)
    throw Error(ErrorCode::kInput, "camera motion: the reference frame must be a colour image");
  motion_.reference = reference_index;
  scale_ = std::min(1.0, static_cast<double>(options_.analysis_width) / reference_bgr.cols);
  cv::resize(reference_bgr, reference_bgr_small_, {}, scale_, scale_, cv::INTER_AREA);
  cv::cvtColor(reference_bgr_small_, reference_gray_, cv::COLOR_BGR2GRAY);
  reference_free_ = cv::Mat(reference_gray_.size(), CV_8U, cv::Scalar(255));
  exposure_scale_ = std::min(1.0, 320.0 / reference_bgr.cols);
  if (!reference_mask.empty()) {
    cv::Mat m;
    cv::resize(reference_mask, m, reference_gray_.size(), 0, 0, cv::INTER_NEAREST);
    const int d = options_.mask_dilation_px;
    cv::dilate(m > 127, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * d + 1, 2 * d + 1}));
    reference_free_ = m == 0;
  }
  const cv::Size es(std::max(1, cvRound(reference_bgr.cols * exposure_scale_)),
                    std::max(1, cvRound(reference_bgr.rows * exposure_scale_)));
  cv::resize(reference_bgr_small_, reference_bgr_exposure_, es, 0, 0, cv::INTER_AREA);
  cv::resize(reference_free_, reference_free_exposure_, es, 0, 0, cv::INTER_NEAREST);
  // Corners spread over the background (a minimum distance keeps them from crowding one poster).
  const double min_distance = std::max(4.0, reference_gray_.cols / 60.0);
  cv::goodFeaturesToTrack(reference_gray_, reference_points_, options_.max_features, 0.005, min_distance, reference_free_,
                          5);
  if (!reference_points_.empty()) {
    cv::cornerSubPix(reference_gray_, reference_points_, {5, 5}, {-1, -1},
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
    // Only corners Lucas-Kanade can follow: the quality level is relative to the strongest corner,
    // so a white wall yields hundreds of noise "corners" that no frame will find again.
    std::vector<cv::Point2f> same = reference_points_;
    std::vector<uchar> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(reference_gray_, reference_gray_, reference_points_, same, status, err, {21, 21}, 3,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                             cv::OPTFLOW_USE_INITIAL_FLOW, kMinEigen);
    std::vector<cv::Point2f> kept;
    for (size_t i = 0; i < status.size(); ++i)
      if (status[i]) kept.push_back(reference_points_[i]);
    reference_points_ = std::move(kept);
  }
}

const FrameAlignment& CameraAligner::align(const cv::Mat& bgr, const cv::Mat& person_mask) {
  const auto t0 = std::chrono::steady_clock::now();
  const FrameAlignment f = measure(bgr, person_mask, previous_);
  return record(f, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

cv::Mat CameraAligner::analysis_frame(const cv::Mat& bgr) const {
  cv::Mat small;
  cv::resize(bgr, small, reference_gray_.size(), 0, 0, cv::INTER_AREA);
  return small;
}

const FrameAlignment& CameraAligner::record(const FrameAlignment& f, double seconds) {
  if (f.ok) previous_ = f.to_reference;
  motion_.frames.push_back(f);
  motion_.seconds += seconds;
  return motion_.frames.back();
}

FrameAlignment CameraAligner::measure(const cv::Mat& bgr, const cv::Mat& person_mask, const cv::Matx33d& guess) const {
  const cv::Size analysis = reference_gray_.size();
  if (bgr.size() != full_size_ && bgr.size() != analysis)
    throw Error(ErrorCode::kInput, "camera motion: frames differ in size");
  FrameAlignment f;
  cv::Mat small, gray;
  if (bgr.size() == analysis && analysis != full_size_) small = bgr;
  else cv::resize(bgr, small, analysis, 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, gray, cv::COLOR_BGR2GRAY);
  cv::Mat person;
  if (!person_mask.empty()) {
    cv::resize(person_mask, person, gray.size(), 0, 0, cv::INTER_NEAREST);
    const int d = options_.mask_dilation_px / 2;
    cv::dilate(person > 127, person, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * d + 1, 2 * d + 1}));
  }
  // Analysis-scale homography frame -> reference from the previous frame's full-scale one.
  const cv::Matx33d S(scale_, 0, 0, 0, scale_, 0, 0, 0, 1), Si(1 / scale_, 0, 0, 0, 1 / scale_, 0, 0, 0, 1);
  const cv::Matx33d guess_ref_to_frame = S * guess.inv() * Si;
  std::vector<cv::Point2f> predicted;
  for (const cv::Point2f& p : reference_points_) {
    const cv::Point2d q = apply(guess_ref_to_frame, p);
    predicted.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  }
  std::vector<cv::Point2f> ref_pts, frame_pts;
  if (!reference_points_.empty()) {
    std::vector<cv::Point2f> fwd = predicted, back = reference_points_;
    std::vector<uchar> st1, st2;
    std::vector<float> err;
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    cv::calcOpticalFlowPyrLK(reference_gray_, gray, reference_points_, fwd, st1, err, {21, 21}, 3, term,
                             cv::OPTFLOW_USE_INITIAL_FLOW, kMinEigen / 10);
    cv::calcOpticalFlowPyrLK(gray, reference_gray_, fwd, back, st2, err, {21, 21}, 3, term, cv::OPTFLOW_USE_INITIAL_FLOW,
                             kMinEigen / 10);
    for (size_t i = 0; i < fwd.size(); ++i) {
      if (!st1[i] || !st2[i] || cv::norm(back[i] - reference_points_[i]) > 0.5) continue;
      const cv::Point p(cvRound(fwd[i].x), cvRound(fwd[i].y));
      if (p.x < 0 || p.y < 0 || p.x >= gray.cols || p.y >= gray.rows) continue;
      if (!person.empty() && person.at<uchar>(p)) continue;
      ref_pts.push_back(reference_points_[i]);
      frame_pts.push_back(fwd[i]);
    }
  }
  f.points = static_cast<int>(ref_pts.size());
  cv::Matx33d h_small = cv::Matx33d::eye();
  bool fitted = false;
  std::vector<uchar> inliers;
  if (f.points >= std::max(options_.min_points, 4)) {
    const double threshold = std::max(0.5, 1.5 * scale_);  // 1.5 full-resolution px
    cv::Mat h = cv::findHomography(frame_pts, ref_pts, cv::RANSAC, threshold, inliers, 2000, 0.999);
    if (!h.empty()) {
      // Least squares on the inliers (RANSAC's model is fitted on 4 points only), and the simplest
      // model that fits them: a hand-held camera's few degrees of turn are nearly a similarity,
      // and a homography's perspective terms, free where the points do not reach, would bend the
      // corners (seen: 6 px at a corner with 0.4 px residuals on the points).
      std::vector<cv::Point2f> a, b;
      for (size_t i = 0; i < inliers.size(); ++i)
        if (inliers[i]) a.push_back(frame_pts[i]), b.push_back(ref_pts[i]);
      auto rms_of = [&](const cv::Matx33d& m) {
        double sq = 0;
        for (size_t i = 0; i < a.size(); ++i) sq += std::pow(cv::norm(apply(m, a[i]) - cv::Point2d(b[i])), 2);
        return std::sqrt(sq / std::max<size_t>(a.size(), 1));
      };
      auto affine3 = [](const cv::Mat& m) {
        return cv::Matx33d(m.at<double>(0, 0), m.at<double>(0, 1), m.at<double>(0, 2), m.at<double>(1, 0),
                           m.at<double>(1, 1), m.at<double>(1, 2), 0, 0, 1);
      };
      // Candidates from the simplest up; the simplest whose residual variance per degree of
      // freedom left is within 25 % of the best one's wins (a tripod's frames come out as the
      // identity, not as a homography fitted to the noise).
      std::vector<cv::Matx33d> models = {cv::Matx33d::eye()};
      {
        cv::Point2d d(0, 0);
        for (size_t i = 0; i < a.size(); ++i) d += cv::Point2d(b[i] - a[i]) / static_cast<double>(a.size());
        models.push_back(cv::Matx33d(1, 0, d.x, 0, 1, d.y, 0, 0, 1));
      }
      // Every point is an inlier here (threshold 1e4): the refinement is least squares.
      const cv::Mat sim = cv::estimateAffinePartial2D(a, b, cv::noArray(), cv::RANSAC, 1e4, 2000, 0.99, 20);
      models.push_back(sim.empty() ? models.back() : affine3(sim));
      if (a.size() >= 6) {
        const cv::Mat aff = cv::estimateAffine2D(a, b, cv::noArray(), cv::RANSAC, 1e4, 2000, 0.99, 20);
        models.push_back(aff.empty() ? models.back() : affine3(aff));
      }
      if (a.size() >= 8) {
        const cv::Mat refined = cv::findHomography(a, b, 0);
        models.push_back(refined.empty() ? cv::Matx33d(h) : cv::Matx33d(refined));
      }
      const int dof[] = {0, 2, 4, 6, 8};
      std::vector<double> variance;
      for (size_t k = 0; k < models.size(); ++k) {
        const double r = rms_of(models[k]);
        variance.push_back(r * r * 2 * a.size() / std::max<double>(1, 2.0 * a.size() - dof[k]));
      }
      const double lowest = *std::min_element(variance.begin(), variance.end());
      cv::Matx33d best = models.back();
      for (size_t k = 0; k < models.size(); ++k)
        if (variance[k] <= 1.25 * lowest + 1e-6) {
          best = models[k];
          break;
        }
      h = cv::Mat(best);
      h_small = best;
      fitted = true;
    }
  }
  if (fitted) {
    double sq = 0;
    int n = 0;
    for (size_t i = 0; i < inliers.size(); ++i) {
      if (!inliers[i]) continue;
      sq += std::pow(cv::norm(apply(h_small, frame_pts[i]) - cv::Point2d(ref_pts[i])), 2), ++n;
    }
    f.inlier_fraction = f.points > 0 ? static_cast<double>(n) / f.points : 0;
    f.rms_px = n > 0 ? std::sqrt(sq / n) / scale_ : 0;
    f.to_reference = Si * h_small * S;
    f.to_reference = f.to_reference * (1 / f.to_reference(2, 2));
  } else {
    f.inlier_fraction = 0;
    f.to_reference = guess;
  }
  f.ok = fitted && f.points >= options_.min_points && f.inlier_fraction >= options_.min_inlier_fraction &&
         f.rms_px <= options_.max_rms_px;
  f.corner_shift_px = corner_shift(f.to_reference, full_size_);
  spdlog::trace("camera motion: {} of {} reference corners tracked, inliers {:.2f}, rms {:.3f} px, corners "
                "moved {:.2f} px{}", f.points, reference_points_.size(), f.inlier_fraction,
                f.rms_px, f.corner_shift_px, f.ok ? "" : " (failed)");
  if (f.ok) {
    // Exposure: the frame warped onto the reference (at 320 px: exposure is smooth), per channel
    // the median ratio over background pixels both see (mid-tones only: clipped ones carry none).
    const double e = exposure_scale_;
    const cv::Matx33d E(e, 0, 0, 0, e, 0, 0, 0, 1), Ei(1 / e, 0, 0, 0, 1 / e, 0, 0, 0, 1);
    const cv::Matx33d he = E * f.to_reference * Ei;
    const cv::Size es = reference_bgr_exposure_.size();
    cv::Mat frame_e, warped, valid, free = reference_free_exposure_.clone();
    cv::resize(small, frame_e, es, 0, 0, cv::INTER_AREA);
    cv::warpPerspective(frame_e, warped, he, es, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::warpPerspective(cv::Mat(es, CV_8U, cv::Scalar(255)), valid, he, es, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    if (!person.empty()) {
      cv::Mat p, pw;
      cv::resize(person, p, es, 0, 0, cv::INTER_NEAREST);
      cv::warpPerspective(p, pw, he, es, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
      free.setTo(0, pw);
    }
    free &= valid;
    std::vector<double> ref[3], cur[3];
    for (int y = 0; y < es.height; ++y) {
      const cv::Vec3b* w = warped.ptr<cv::Vec3b>(y);
      const cv::Vec3b* r = reference_bgr_exposure_.ptr<cv::Vec3b>(y);
      const uchar* ok = free.ptr<uchar>(y);
      for (int x = 0; x < es.width; ++x) {
        if (!ok[x]) continue;
        for (int c = 0; c < 3; ++c)
          if (w[x][c] > 16 && w[x][c] < 240 && r[x][c] > 16 && r[x][c] < 240) ref[c].push_back(r[x][c]), cur[c].push_back(w[x][c]);
      }
    }
    for (int c = 0; c < 3; ++c) std::tie(f.gain[c], f.offset[c]) = fit_exposure(ref[c], cur[c]);
  }
  return f;
}

CameraMotion CameraAligner::finish() {
  CameraMotion m = motion_;
  std::vector<double> rms;
  m.failed = 0;
  m.max_corner_shift_px = 0;
  m.min_inlier_fraction = 1;
  for (const FrameAlignment& f : m.frames) {
    if (!f.ok) {
      ++m.failed;
      continue;
    }
    rms.push_back(f.rms_px);
    m.max_corner_shift_px = std::max(m.max_corner_shift_px, f.corner_shift_px);
    m.min_inlier_fraction = std::min(m.min_inlier_fraction, f.inlier_fraction);
  }
  m.median_rms_px = median(rms);
  m.measurable = static_cast<int>(reference_points_.size()) >= options_.min_points;
  m.aligned = !m.frames.empty() && m.failed <= options_.max_failed_fraction * m.frames.size();
  // A background without texture (a white studio) shows no camera motion, and a plate of it does
  // not mind any: it counts as static. So does a camera whose measurable frames (at least half;
  // the others: the person hid too much of a plain wall) all stay within static_px.
  const int64_t good = static_cast<int64_t>(m.frames.size()) - m.failed;
  m.is_static = !m.measurable || (2 * good >= static_cast<int64_t>(m.frames.size()) && good > 0 &&
                                  m.max_corner_shift_px < options_.static_px);
  if (m.is_static) m.aligned = true;
  if (m.is_static)
    for (FrameAlignment& f : m.frames) f.to_reference = cv::Matx33d::eye(), f.gain = {1, 1, 1};
  return m;
}

}  // namespace reenact::pipeline
