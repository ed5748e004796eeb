#include "pipeline/transfer/backdrop.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "io/core/skeleton.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/reenactment_video.h"

namespace reenact::pipeline {
namespace {

using appearance::BodyKeypoints;

Eigen::Vector2f apply(const cv::Matx33d& h, const Eigen::Vector2f& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x(), p.y(), 1);
  return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

// Frame f's alignment, or where its own fit failed the nearest good frame's camera.
FrameAlignment nearest_good(const CameraMotion& m, int64_t f) {
  const int64_t n = static_cast<int64_t>(m.frames.size());
  for (int64_t d = 0; d < n; ++d) {
    if (f - d >= 0 && f - d < n && m.frames[f - d].ok) return m.frames[f - d];
    if (f + d >= 0 && f + d < n && m.frames[f + d].ok) return m.frames[f + d];
  }
  return {};
}

}  // namespace

std::optional<FrameAlignment> alignment_at(const CameraMotion& m, int64_t f, int64_t max_gap) {
  const int64_t n = static_cast<int64_t>(m.frames.size());
  if (f < 0 || f >= n) return std::nullopt;
  if (m.frames[f].ok) return m.frames[f];
  int64_t before = -1, after = -1;
  for (int64_t d = 1; d <= max_gap; ++d) {
    if (before < 0 && f - d >= 0 && m.frames[f - d].ok) before = f - d;
    if (after < 0 && f + d < n && m.frames[f + d].ok) after = f + d;
  }
  if (before < 0 && after < 0) return std::nullopt;
  if (before < 0 || after < 0) {  // an end of the video: the nearest aligned frame
    FrameAlignment a = m.frames[before < 0 ? after : before];
    return a;
  }
  const FrameAlignment &p = m.frames[before], &q = m.frames[after];
  const double w = static_cast<double>(f - before) / (after - before);
  FrameAlignment a = p;
  cv::Matx33d hp = p.to_reference * (1 / p.to_reference(2, 2)), hq = q.to_reference * (1 / q.to_reference(2, 2));
  a.to_reference = hp * (1 - w) + hq * w;
  a.gain = p.gain * (1 - w) + q.gain * w;
  a.offset = p.offset * (1 - w) + q.offset * w;
  a.rms_px = std::max(p.rms_px, q.rms_px);
  a.ok = true;
  return a;
}

std::string to_string(Backdrop::Mode mode) {
  switch (mode) {
    case Backdrop::Mode::kStatic: return "static";
    case Backdrop::Mode::kAligned: return "aligned";
    case Backdrop::Mode::kInpainted: return "inpainted";
  }
  return "?";
}

Backdrop::Mode Backdrop::mode_for(const TrackedVideo& target) {
  const CameraMotion& m = target.camera_motion;
  const bool known = static_cast<int64_t>(m.frames.size()) == target.body.frames;
  if (!known || m.is_static) return Mode::kStatic;
  return m.aligned ? Mode::kAligned : Mode::kInpainted;
}

Backdrop::Backdrop(const TrackedVideo& target, int64_t at, double fps_out)
    : target_(target), at_(at), step_(fps_out > 0 ? target.fps / fps_out : 1), mode_(mode_for(target)) {}

Backdrop::~Backdrop() = default;

int64_t Backdrop::target_frame(int64_t t) const {
  const int64_t last = std::max<int64_t>(0, target_.body.frames - 1);
  return std::clamp<int64_t>(at_ + static_cast<int64_t>(std::floor(t * step_ + 1e-9)), 0, last);
}

BodyKeypoints Backdrop::place(int64_t t, const BodyKeypoints& k) const {
  if (mode_ != Mode::kAligned) return k;
  // Frame at -> reference -> the output frame's target frame.
  auto camera = [this](int64_t f) {  // bridged, else (a frame made without a plate) the nearest
    const std::optional<FrameAlignment> a = alignment_at(target_.camera_motion, f);
    return a ? *a : nearest_good(target_.camera_motion, f);
  };
  const cv::Matx33d h = camera(target_frame(t)).to_reference.inv() * camera(at_).to_reference;
  BodyKeypoints out = k;
  for (auto& p : out.px) p = apply(h, p);
  return out;
}

cv::Mat Backdrop::frame(int64_t t) {
  const int64_t f = target_frame(t);
  pixels_ += static_cast<int64_t>(target_.width) * target_.height;
  if (mode_ == Mode::kStatic) return target_.plate.clone();
  if (mode_ == Mode::kAligned)
    if (const std::optional<FrameAlignment> a = alignment_at(target_.camera_motion, f))
      return plate_in_frame(target_.plate, *a);
  return inpainted_frame(f);
}

cv::Mat Backdrop::holes(int64_t t) const {
  if (target_.plate_holes.empty() || mode_ == Mode::kInpainted || target_.plate_hole_fraction <= 0) return {};
  if (mode_ == Mode::kStatic) return target_.plate_holes;
  const std::optional<FrameAlignment> a = alignment_at(target_.camera_motion, target_frame(t));
  if (!a) return {};
  cv::Mat out;
  cv::warpPerspective(target_.plate_holes, out, a->to_reference, target_.plate_holes.size(),
                      cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

cv::Mat Backdrop::inpainted_frame(int64_t f) {
  if (!cursor_) cursor_ = std::make_unique<FrameCursor>(target_.video, at_);
  const cv::Mat region = inpainted_region(f);
  inpainted_pixels_ += cv::countNonZero(region), ++inpainted_frames_;
  if (auto it = recent_.find(f); it != recent_.end()) return it->second.clone();
  cv::Mat image = cursor_->at(f).clone();
  // The tracked person's region on this frame and its neighbours (the joints jitter and lag on fast
  // motion; else the nearest tracked frame's), inpainted at 480 px (Telea's cost grows with the
  // region) and pasted back into the region only.
  if (cv::countNonZero(region) > 0) {
    cv::Mat small, small_mask, filled, up;
    const double s = std::min(1.0, 480.0 / std::max(image.cols, image.rows));
    cv::resize(image, small, {}, s, s, cv::INTER_AREA);
    cv::resize(region, small_mask, small.size(), 0, 0, cv::INTER_NEAREST);
    cv::inpaint(small, small_mask, filled, 5, cv::INPAINT_TELEA);
    cv::resize(filled, up, image.size(), 0, 0, cv::INTER_LINEAR);
    up.copyTo(image, region);
  }
  recent_[f] = image;
  while (recent_.size() > 32) recent_.erase(recent_.begin());
  return image.clone();
}

cv::Mat Backdrop::inpainted_region(int64_t f) const {
  const cv::Size size(target_.width, target_.height);
  cv::Mat region(size, CV_8U, cv::Scalar(0));
  const int64_t n = static_cast<int64_t>(target_.joints.size());
  for (int64_t g = std::max<int64_t>(0, f - 3); g <= std::min(n - 1, f + 3); ++g)
    if (target_.joints[g]) region |= person_region(*target_.joints[g], size);
  for (int64_t d = 4; d < n && cv::countNonZero(region) == 0; ++d) {
    if (f - d >= 0 && target_.joints[f - d]) region |= person_region(*target_.joints[f - d], size);
    else if (f + d < n && target_.joints[f + d]) region |= person_region(*target_.joints[f + d], size);
  }
  return region;
}

cv::Mat person_region(const BodyKeypoints& k, cv::Size size) {
  cv::Mat m(size, CV_8U, cv::Scalar(0));
  const float torso = (k.px[h36m::kThorax] - k.px[h36m::kPelvis]).norm();
  const int width = std::max(6, static_cast<int>(std::lround(torso * 0.45)));
  auto pt = [&](int j) { return cv::Point(cvRound(k.px[j].x()), cvRound(k.px[j].y())); };
  for (const auto& [p, c] : Skeleton::h36m17().bones()) cv::line(m, pt(p), pt(c), cv::Scalar(255), width, cv::LINE_8);
  const std::vector<cv::Point> body = {pt(h36m::kLShoulder), pt(h36m::kRShoulder), pt(h36m::kRHip), pt(h36m::kLHip)};
  cv::fillConvexPoly(m, body, cv::Scalar(255));
  const float head = std::max(8.0f, (k.px[h36m::kHeadTop] - k.px[h36m::kNeckNose]).norm());
  cv::circle(m, pt(h36m::kHeadTop), cvRound(head * 1.2), cv::Scalar(255), cv::FILLED);
  // Hands and feet reach beyond the wrist and ankle joints.
  for (const auto& [a, b] : {std::pair{h36m::kLElbow, h36m::kLWrist}, std::pair{h36m::kRElbow, h36m::kRWrist},
                             std::pair{h36m::kLKnee, h36m::kLAnkle}, std::pair{h36m::kRKnee, h36m::kRAnkle}}) {
    const Eigen::Vector2f tip = k.px[b] + 0.35f * (k.px[b] - k.px[a]);
    cv::line(m, pt(b), cv::Point(cvRound(tip.x()), cvRound(tip.y())), cv::Scalar(255), width, cv::LINE_8);
  }
  // Dilated where it can change only: the drawing's box and the kernel's reach (the whole frame
  // took most of a hand-held target's alignment pass; the same pixels).
  const int reach = width / 2 + 1;
  const cv::Rect box = (cv::boundingRect(m) + cv::Size(2 * reach, 2 * reach) - cv::Point(reach, reach)) & cv::Rect({}, size);
  if (box.empty()) return m;
  cv::Mat grown;
  cv::dilate(m(box), grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, {width + 1, width + 1}));
  grown.copyTo(m(box));
  return m;
}

}  // namespace reenact::pipeline
