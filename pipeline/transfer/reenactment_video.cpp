#include "pipeline/transfer/reenactment_video.h"

#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "appearance/native_evaluation.h"
#include "io/core/error.h"
#include "io/core/motion.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/process/interrupt.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"
#include "io/video/video_reader.h"
#include "pose/video_track.h"

namespace reenact::pipeline {
namespace {

using appearance::BodyKeypoints;

double torso_px(const BodyKeypoints& k) { return (k.px[h36m::kThorax] - k.px[h36m::kPelvis]).norm(); }

double mean_distance(const BodyKeypoints& a, const BodyKeypoints& b, double unit) {
  double s = 0;
  for (int j = 0; j < 17; ++j) s += (a.px[j] - b.px[j]).norm();
  return s / 17 / std::max(unit, 1.0);
}

// The same points with left and right labels exchanged (a body read facing the other way).
BodyKeypoints sides_swapped(const BodyKeypoints& k) {
  BodyKeypoints s = k.mirrored(0);  // labels swapped, x mirrored about -0.5 ...
  for (Eigen::Vector2f& p : s.px) p.x() = -1 - p.x();  // ... and back
  return s;
}

}  // namespace

namespace {

// The lifted posture at `at` projected (through float, as the projected joints are kept), and its
// tracked joints. Error(kInput) without a pose there.
std::array<Eigen::Vector2d, 17> projected_start(const TrackedVideo& target, int64_t at) {
  if (at < 0 || at >= target.body.frames || !target.joints[at])
    throw Error(ErrorCode::kInput, "frame " + std::to_string(at) + " of the target '" + target.video + "' has no pose");
  std::array<Eigen::Vector2d, 17> lifted;
  for (int j = 0; j < 17; ++j)
    lifted[j] = target.camera.project(target.body.at(at, j).cast<double>()).cast<float>().cast<double>();
  return lifted;
}

// The visibility-weighted 2D similarity taking `from` onto the tracked joints.
ImageAlignment fit_alignment(const std::array<Eigen::Vector2d, 17>& from, const BodyKeypoints& tracked) {
  Eigen::Vector2d mp = Eigen::Vector2d::Zero(), mq = Eigen::Vector2d::Zero();
  double w = 0;
  for (int j = 0; j < 17; ++j) {
    const double v = std::max(tracked.visibility[j], 0.05f);
    mp += v * from[j], mq += v * tracked.px[j].cast<double>(), w += v;
  }
  mp /= w, mq /= w;
  double num = 0, den = 0;
  for (int j = 0; j < 17; ++j) {
    const double v = std::max(tracked.visibility[j], 0.05f);
    const Eigen::Vector2d p = from[j] - mp, q = tracked.px[j].cast<double>() - mq;
    num += v * p.dot(q), den += v * p.squaredNorm();
  }
  ImageAlignment a;
  a.scale = den > 0 ? std::clamp(num / den, 0.5, 2.0) : 1.0;
  a.offset = mq - a.scale * mp;
  return a;
}

// Points' bones scaled by `ratio`, rebuilt from the pelvis outwards (parents precede children).
void scale_bones(std::array<Eigen::Vector2d, 17>& px, const std::array<float, 17>& ratio, const Skeleton& sk) {
  const std::array<Eigen::Vector2d, 17> in = px;
  for (int j = 1; j < 17; ++j) {
    const int p = sk.parent(j);
    px[j] = px[p] + ratio[j] * (in[j] - in[p]);
  }
}

}  // namespace

ImageAlignment start_alignment(const TrackedVideo& target, int64_t at) {
  return fit_alignment(projected_start(target, at), *target.joints[at]);
}

std::array<float, 17> image_bone_ratios(const TrackedVideo& target, int64_t at) {
  const std::array<Eigen::Vector2d, 17> q = projected_start(target, at);
  const BodyKeypoints& tracked = *target.joints[at];
  const double scale = fit_alignment(q, tracked).scale;  // the body's size is the similarity's to set
  const Skeleton& sk = target.body.skeleton;
  std::array<float, 17> ratio;
  ratio.fill(1.0f);
  for (int j = 1; j < 17; ++j) {
    const int p = sk.parent(j);
    const double projected = scale * (q[j] - q[p]).norm(), seen = (tracked.px[j] - tracked.px[p]).norm();
    if (tracked.visibility[j] >= 0.5f && tracked.visibility[p] >= 0.5f && projected > 1)
      ratio[j] = static_cast<float>(std::clamp(seen / projected, 0.7, 1.4));
  }
  return ratio;
}

ImageAlignment corrected_start_alignment(const TrackedVideo& target, int64_t at, const std::array<float, 17>& ratio) {
  std::array<Eigen::Vector2d, 17> q = projected_start(target, at);
  scale_bones(q, ratio, target.body.skeleton);
  return fit_alignment(q, *target.joints[at]);
}

std::array<Eigen::Vector2d, 17> image_joints(const TrackedVideo& target, const std::array<Eigen::Vector3f, 17>& joints,
                                             const std::array<float, 17>& ratio, const ImageAlignment& align) {
  std::array<Eigen::Vector2d, 17> q;
  for (int j = 0; j < 17; ++j) q[j] = target.camera.project(joints[j].cast<double>()).cast<float>().cast<double>();
  scale_bones(q, ratio, target.body.skeleton);
  for (Eigen::Vector2d& p : q) p = align.scale * p + align.offset;
  return q;
}

double start_image_residual_px(const TrackedVideo& target, int64_t at, bool corrected) {
  std::array<Eigen::Vector2d, 17> q = projected_start(target, at);
  if (corrected) scale_bones(q, image_bone_ratios(target, at), target.body.skeleton);
  const ImageAlignment a = fit_alignment(q, *target.joints[at]);
  const BodyKeypoints& tracked = *target.joints[at];
  double sum = 0, w = 0;
  for (int j = 0; j < 17; ++j) {
    const double v = std::max(tracked.visibility[j], 0.05f);
    sum += v * (a.scale * q[j] + a.offset - tracked.px[j].cast<double>()).norm(), w += v;
  }
  return sum / w;
}

ProjectedMotion project_into(const PoseSequence& motion, const TrackedVideo& target, int64_t at, double fps_out,
                             const Backdrop* backdrop) {
  const std::array<float, 17> ratio = image_bone_ratios(target, at);
  const ImageAlignment align = corrected_start_alignment(target, at, ratio);
  ProjectedMotion out;
  out.poses = std::abs(motion.fps - fps_out) > 1e-6 ? resample(motion, fps_out) : motion;
  out.scale = align.scale;
  out.offset = align.offset;
  if (std::abs(out.scale - 1) > 0.15)
    spdlog::warn("the target's lifted pose projects {:.0f} % off its tracked size; corrected in 2D (is the camera's "
                 "field of view far from the assumed one? see 'reenact pose --fov')", 100 * std::abs(out.scale - 1));
  const int W = target.width, H = target.height;
  for (int64_t t = 0; t < out.poses.frames; ++t) {
    std::array<Eigen::Vector3f, 17> joints;
    for (int j = 0; j < 17; ++j) joints[j] = out.poses.at(t, j);
    const std::array<Eigen::Vector2d, 17> q = image_joints(target, joints, ratio, align);
    BodyKeypoints k;
    for (int j = 0; j < 17; ++j) k.px[j] = q[j].cast<float>(), k.visibility[j] = 1;
    if (backdrop) k = backdrop->place(t, k);
    bool outside = false;
    for (const auto& p : k.px) outside |= p.x() < 0 || p.y() < 0 || p.x() >= W || p.y() >= H;
    out.frames_leaving += outside;
    out.joints.push_back(k);
  }
  if (out.frames_leaving > 0)
    spdlog::info("the re-enacted person leaves the picture on {} of {} frames", out.frames_leaving, out.poses.frames);
  return out;
}

Compositor::Compositor(std::shared_ptr<appearance::Renderer> renderer, std::shared_ptr<Backdrop> backdrop,
                       std::vector<BodyKeypoints> joints, double fps,
                       std::shared_ptr<const std::vector<appearance::NativeReference>> references,
                       appearance::DetailOptions detail)
    : renderer_(std::move(renderer)), backdrop_(std::move(backdrop)), references_(std::move(references)),
      detail_(detail), joints_(std::move(joints)) {
  detail_.validate();
  std::vector<std::optional<appearance::CropBox>> raw;
  for (const auto& k : joints_) raw.emplace_back(appearance::crop_box_for(k, {}));
  if (!raw.empty()) boxes_ = appearance::smooth_boxes(raw, fps, {});
  // Smoothed, a box may lag the body and cut it; never within 10 % of its extent (the nominal
  // margin is 15 %, CropOptions::margin 1.3).
  std::vector<size_t> moved;
  for (size_t t = 0; t < boxes_.size(); ++t) {
    const appearance::CropBox b = appearance::enclose(boxes_[t], joints_[t], 0.1);
    if (b.cx != boxes_[t].cx || b.cy != boxes_[t].cy || b.side_px != boxes_[t].side_px) moved.push_back(t);
    boxes_[t] = b;
  }
  spdlog::debug("{} of {} crop boxes moved or grown to keep the body inside (frames {})", moved.size(), boxes_.size(),
                fmt::join(moved, " "));
}

namespace {

// The alpha's faint tail (a few /255 far from the body) would tint the plate, and its islands away
// from the body would paste blotches: cut both.
void tidy_alpha(cv::Mat& alpha, const BodyKeypoints& crop_joints) {
  cv::threshold(alpha, alpha, 6, 255, cv::THRESH_TOZERO);
  appearance::clean_alpha(alpha, crop_joints);
}

}  // namespace

std::vector<ComposedFrame> Compositor::compose(int64_t first, int64_t count) {
  const int S = renderer_->resolution();
  const int64_t end = std::min(first + count, frames());
  std::vector<BodyKeypoints> crops;
  for (int64_t t = first; t < end; ++t) crops.push_back(appearance::to_crop(joints_[t], boxes_[t], S));
  // The backdrop reads the video in order, one frame after another, on a thread of its own while
  // the network renders: decoding is serial, and the network leaves part of the cores idle.
  std::future<std::vector<cv::Mat>> backgrounds = std::async(std::launch::async, [&] {
    std::vector<cv::Mat> b;
    for (int64_t t = first; t < end; ++t) b.push_back(backdrop_->frame(t));
    return b;
  });
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<appearance::RenderedCrop> rendered(crops.size());
  try {
    // Frames calibrate_detail rendered already are not rendered again.
    std::vector<BodyKeypoints> todo;
    std::vector<size_t> where;
    for (size_t i = 0; i < crops.size(); ++i) {
      const auto it = calibration_renders_.find(first + static_cast<int64_t>(i));
      if (it != calibration_renders_.end()) {
        rendered[i] = std::move(it->second);
        calibration_renders_.erase(it);
      } else {
        todo.push_back(crops[i]), where.push_back(i);
      }
    }
    std::vector<appearance::RenderedCrop> made = renderer_->render(todo, static_cast<int>(std::max<size_t>(1, todo.size())));
    for (size_t k = 0; k < where.size(); ++k) rendered[where[k]] = std::move(made[k]);
  } catch (...) {
    backgrounds.wait();  // it reads the backdrop: done before the backdrop may go
    throw;
  }
  const auto t1 = std::chrono::steady_clock::now();
  network_s_ += std::chrono::duration<double>(t1 - t0).count();
  std::vector<cv::Mat> b = backgrounds.get();
  std::vector<ComposedFrame> out(static_cast<size_t>(end - first));
  for (int64_t t = first; t < end; ++t) {
    ComposedFrame& f = out[t - first];
    f.box = boxes_[t];
    f.crop = std::move(rendered[t - first]);
    f.background = std::move(b[t - first]);
  }
  // The rest of each frame depends on that frame alone: over the cores (the network is idle
  // meanwhile; OpenCV runs nested loops serially), the same pixels as one after another.
  const appearance::StickmanOptions stick = renderer_->stickman_options();
  cv::parallel_for_(cv::Range(0, static_cast<int>(out.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      ComposedFrame& f = out[i];
      const int64_t t = first + i;
      tidy_alpha(f.crop.alpha, crops[i]);
      f.frame = f.background.clone();
      const appearance::NativeReference* ref =
          references_ ? appearance::nearest_reference(*references_, joints_[t]) : nullptr;
      const appearance::RenderedCrop big = appearance::native_crop(f.crop, f.box, joints_[t], ref, detail_);
      appearance::paste_crop(f.frame, big.bgr, big.alpha, f.box);
      // The two measures below are means over the video, read on every kMeasureEvery-th frame: in
      // full they were half of the compositing's time (10 s of 720p: 5.4 of 9.8 CPU seconds).
      const bool measured = t % kMeasureEvery == 0;
      if (ref && measured) {  // the outline is the compositor's, not texture: eroded as evaluate_native does
        const double s = appearance::sharpness_against(big.bgr, big.alpha, *ref, 2.0 * ref->frame.cols / S);
        if (std::isfinite(s)) f.sharpness = s;
      }
      if (const cv::Mat holes = measured ? backdrop_->holes(t) : cv::Mat(); !holes.empty()) {
        // Inside the holes' box and its ring only (a person-sized part of the frame): where the
        // body is not, i.e. the pixels the paste left as the backdrop (a little grown).
        const cv::Rect box = (cv::boundingRect(holes) + cv::Size(28, 28) - cv::Point(14, 14)) & cv::Rect({}, holes.size());
        cv::Mat diff, body;
        cv::absdiff(f.frame(box), f.background(box), diff);
        cv::transform(diff, body, cv::Matx13f(1, 1, 1));
        cv::dilate(body > 0, body, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
        const cv::Mat free = body == 0, shown = holes(box) & free;
        if (cv::countNonZero(shown) >= kShownHolePx) f.shown_hole_contrast = region_contrast(f.frame(box), shown, 10, free);
      }
      const cv::Mat s = appearance::draw_stickman(crops[i], S, stick);
      std::vector<cv::Mat> ch;
      cv::split(s, ch);
      while (ch.size() < 3) ch.push_back(cv::Mat::zeros(S, S, CV_8U));
      if (ch.size() > 3) cv::max(ch[0], ch[3], ch[0]), ch.resize(3);  // 4-channel layout: head into ch0
      cv::merge(ch, f.stickman);
    }
  });
  for (const ComposedFrame& f : out)
    if (f.shown_hole_contrast >= 0) shown_contrast_sum_ += f.shown_hole_contrast, ++shown_frames_;
  for (const ComposedFrame& f : out)
    if (f.sharpness >= 0) sharp_sum_ += f.sharpness, ++sharp_frames_;
  composite_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  return out;
}

double Compositor::calibrate_detail(double goal, double most, int samples) {
  const int S = renderer_->resolution();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!references_ || references_->empty() || frames() == 0 || samples < 1) return nan;
  std::vector<int64_t> ts;
  for (int i = 0; i < samples; ++i) ts.push_back((2 * i + 1) * frames() / (2 * samples));
  ts.erase(std::unique(ts.begin(), ts.end()), ts.end());
  std::vector<BodyKeypoints> crops;
  for (int64_t t : ts) crops.push_back(appearance::to_crop(joints_[t], boxes_[t], S));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<appearance::RenderedCrop> rendered = renderer_->render(crops, static_cast<int>(crops.size()));
  network_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (size_t i = 0; i < ts.size(); ++i)  // compose() takes them instead of rendering these frames again
    calibration_renders_[ts[i]] = {rendered[i].bgr.clone(), rendered[i].alpha.clone()};
  appearance::DetailOptions at_one = detail_;
  at_one.strength = 1;
  std::vector<double> measures(ts.size(), std::numeric_limits<double>::quiet_NaN());
  cv::parallel_for_(cv::Range(0, static_cast<int>(ts.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {  // as compose() measures its frames
      appearance::RenderedCrop& r = rendered[i];
      tidy_alpha(r.alpha, crops[i]);
      const appearance::NativeReference* ref = appearance::nearest_reference(*references_, joints_[ts[i]]);
      if (!ref) continue;
      const appearance::RenderedCrop big = appearance::native_crop(r, boxes_[ts[i]], joints_[ts[i]], ref, at_one);
      measures[i] = appearance::sharpness_against(big.bgr, big.alpha, *ref, 2.0 * ref->frame.cols / S);
    }
  });
  double sum = 0;
  int n = 0;
  for (double m : measures)
    if (std::isfinite(m)) sum += m, ++n;
  const double measured = n > 0 ? sum / n : nan;
  detail_.strength = appearance::detail_strength_for(measured, goal, most);
  return measured;
}

AppearanceReference reference_crop(const TrackedVideo& video, int64_t frame, int size) {
  if (frame < 0 || frame >= static_cast<int64_t>(video.joints.size()) || !video.joints[frame])
    throw Error(ErrorCode::kInput, "frame " + std::to_string(frame) + " of '" + video.video + "' has no pose");
  FrameCursor cursor(video.video, frame);
  const cv::Mat& image = cursor.at(frame);
  const appearance::CropBox box = appearance::crop_box_for(*video.joints[frame], {});
  return {appearance::crop_image(image, box, size), appearance::to_crop(*video.joints[frame], box, size)};
}

std::vector<appearance::NativeReference> native_references(const TrackedVideo& video, int64_t at, int count,
                                                           int max_side) {
  std::vector<int64_t> posed;
  for (int64_t t = 0; t < static_cast<int64_t>(video.joints.size()); ++t)
    if (video.joints[t] && t != at) posed.push_back(t);
  std::vector<int64_t> chosen{at};
  const int more = std::min<int>(std::max(0, count - 1), static_cast<int>(posed.size()));
  for (int i = 0; i < more; ++i) chosen.push_back(posed[(2 * i + 1) * posed.size() / (2 * more)]);
  std::sort(chosen.begin(), chosen.end());
  std::vector<appearance::NativeReference> out;
  FrameCursor cursor(video.video, chosen.front());
  for (int64_t t : chosen) {
    if (t < 0 || t >= static_cast<int64_t>(video.joints.size()) || !video.joints[t]) continue;
    const appearance::CropBox box = appearance::crop_box_for(*video.joints[t], {});
    const int side = static_cast<int>(std::clamp<long>(std::lround(box.side_px), 16, max_side));
    // Only the box is kept, as a frame of its own: the box's square at `side` px.
    const appearance::CropBox local{side / 2.0, side / 2.0, static_cast<double>(side)};
    const cv::Mat mask = video.pose.full_mask(t);
    out.push_back({appearance::crop_image(cursor.at(t), box, side), appearance::to_crop(*video.joints[t], box, side),
                   local, mask.empty() ? cv::Mat() : appearance::crop_image(mask, box, side, true),
                   (1 / video.pose.mask_scale) * side / box.side_px});
  }
  return out;
}

FrameCursor::FrameCursor(const std::string& video, int64_t first) : reader_(video) {
  if (first > 0) reader_.seek_frame(first);
}

const cv::Mat& FrameCursor::at(int64_t index) {
  while (!ended_ && (!started_ || current_.index < index)) {
    io::Frame next;
    if (!reader_.read(next)) {
      ended_ = true;
      break;
    }
    current_ = std::move(next);
    started_ = true;
  }
  if (!started_) throw Error(ErrorCode::kInput, "no frame could be read");
  return current_.bgr;
}

cv::Mat side_by_side(const std::vector<std::pair<std::string, cv::Mat>>& panels, int height) {
  std::vector<cv::Mat> scaled;
  for (const auto& [label, image] : panels) {
    cv::Mat s;
    const int w = std::max(2, static_cast<int>(std::lround(image.cols * double(height) / image.rows)) / 2 * 2);
    cv::resize(image, s, {w, height}, 0, 0, cv::INTER_AREA);
    const double font = std::max(0.4, height / 720.0);
    const int thick = std::max(1, height / 360);
    int base = 0;
    const cv::Size ts = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, font, thick, &base);
    cv::rectangle(s, {0, 0}, {ts.width + 12, ts.height + base + 10}, cv::Scalar::all(0), cv::FILLED);
    cv::putText(s, label, {6, ts.height + 5}, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar::all(255), thick, cv::LINE_AA);
    scaled.push_back(s);
  }
  cv::Mat out;
  cv::hconcat(scaled, out);
  return out;
}

cv::Mat draw_skeleton(const cv::Mat& image, const BodyKeypoints& joints, const cv::Scalar& colour, int thickness) {
  cv::Mat out = image.clone();
  for (const auto& [p, c] : Skeleton::h36m17().bones()) {
    if (joints.visibility[p] <= 0 || joints.visibility[c] <= 0) continue;
    cv::line(out, cv::Point2f(joints.px[p].x(), joints.px[p].y()), cv::Point2f(joints.px[c].x(), joints.px[c].y()),
             colour, thickness, cv::LINE_AA);
  }
  for (int j = 0; j < 17; ++j)
    if (joints.visibility[j] > 0)
      cv::circle(out, cv::Point2f(joints.px[j].x(), joints.px[j].y()), thickness + 1, colour, cv::FILLED, cv::LINE_AA);
  return out;
}

PoseConsistency pose_consistency(const std::string& video, const std::vector<BodyKeypoints>& expected,
                                 const std::string& models_dir, const FrameProgress& progress) {
  // The output is new: tracked as any video is (the sides decided over the whole track), not cached.
  pose::TrackOptions options;
  options.models_dir = models_dir;
  options.use_cache = false;
  options.max_frames = static_cast<int64_t>(expected.size());
  options.what = "output";
  pose::TrackCallbacks cb;
  cb.progress = [&progress](int64_t done, int64_t total) {
    throw_if_interrupted();
    if (progress) progress(done, total);
  };
  PoseConsistency c;
  pose::VideoTrack v;
  try {
    v = pose::track_video(video, options, cb);
  } catch (const Error& e) {  // nobody found on any frame: a result, not an error
    if (e.code() != ErrorCode::kNoPerson) throw;
  }
  double err = 0, either = 0, frozen = 0;
  int64_t found = 0;
  c.frames = v.frames() > 0 ? v.frames() : io::probe_video(video).frame_count;
  c.frames = std::min<int64_t>(c.frames, static_cast<int64_t>(expected.size()));
  for (int64_t t = 0; t < c.frames; ++t) {
    const BodyKeypoints& e = expected[t];
    const double unit = torso_px(e);
    frozen += mean_distance(expected.front(), e, unit);
    if (t < v.frames() && v.track.frames[t].found) {
      std::array<Eigen::Vector2f, 33> px;
      for (int j = 0; j < 33; ++j) px[j] = v.track.frames[t].landmarks.body[j].image_px.head<2>();
      BodyKeypoints got;
      got.px = pose::h36m_from_blazepose(px);
      const double d = mean_distance(got, e, unit);
      err += d;
      either += std::min(d, mean_distance(sides_swapped(got), e, unit));
      ++found;
    }
  }
  c.error = found > 0 ? err / found : std::nan("");
  c.error_either_side = found > 0 ? either / found : std::nan("");
  c.frozen = c.frames > 0 ? frozen / c.frames : std::nan("");
  c.found_fraction = c.frames > 0 ? double(found) / c.frames : 0;
  return c;
}

}  // namespace reenact::pipeline
