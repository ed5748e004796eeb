#include "pose/tracker.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "io/core/error.h"
#include "pose/anchors.h"

namespace reenact::pose {
namespace {

int output_index(const GraphModel& model, const std::string& name) {
  const auto names = model.output_names();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end())
    throw Error(ErrorCode::kModel, "'" + model.path() + "' has no output '" + name + "': not a BlazePose model");
  return static_cast<int>(it - names.begin());
}

float body_size_px(const Detection& d, int width, int height) {
  const Eigen::Vector2f a(d.keypoints[kHipCentre].x() * width, d.keypoints[kHipCentre].y() * height);
  const Eigen::Vector2f b(d.keypoints[kBodyScalePoint].x() * width, d.keypoints[kBodyScalePoint].y() * height);
  return (b - a).norm();
}

Eigen::Vector2f hip_px(const Detection& d, int width, int height) {
  return {d.keypoints[kHipCentre].x() * width, d.keypoints[kHipCentre].y() * height};
}

}  // namespace

void TrackerOptions::validate() const {
  auto prob = [](float v, const char* name) {
    if (!(v >= 0.0f && v <= 1.0f))
      throw Error(ErrorCode::kConfig, std::string("tracker.") + name + " = " + std::to_string(v) + ": must be in [0, 1]");
  };
  prob(min_detection_score, "min_detection_score");
  prob(min_pose_score, "min_pose_score");
  landmark_filter.validate();
  aux_filter.validate();
  world_filter.validate();
  if (person_index < 0) throw Error(ErrorCode::kConfig, "tracker.person_index must be >= 0");
  if (!(side_override_cost > 0.0f))
    throw Error(ErrorCode::kConfig, "tracker.side_override_cost = " + std::to_string(side_override_cost) + ": must be > 0");
  if (!(side_jump_margin >= 0.0f))
    throw Error(ErrorCode::kConfig, "tracker.side_jump_margin = " + std::to_string(side_jump_margin) + ": must be >= 0");
  if (tile_px != 0 && tile_px < 96) throw Error(ErrorCode::kConfig, "tracker.tile_px = " + std::to_string(tile_px) + ": use 0 (off) or >= 96");
}

PoseTracker::PoseTracker(const TrackerOptions& options, std::shared_ptr<const PoseModels> models)
    : options_(options), models_(std::move(models)), smoother_(options) {
  options_.validate();
  if (!models_) throw Error(ErrorCode::kInternal, "PoseTracker without models");
}

void PoseTracker::reset() {
  roi_.reset();
  last_hip_.reset();
  lost_at_ = -1;
  smoother_.reset();
}

std::vector<Detection> PoseTracker::detect(const cv::Mat& bgr) const {
  auto run_detector = [&](const cv::Mat& image) {
    const DetectorInput in = detector_input(image);
    const auto out = models_->detector.run({HostTensor::from_floats({1, kDetectorInputSize, kDetectorInputSize, 3}, in.nhwc)});
    std::vector<Detection> found;
    for (const Detection& d : weighted_nms(decode_detections(out.at(0).floats, options_.min_detection_score)))
      found.push_back(in.letterbox.remove(d));
    return found;
  };
  std::vector<Detection> found = run_detector(bgr);
  if (!found.empty() || options_.tile_px <= 0) return found;
  // Small people: the detector is biased to one dominant person per window, so look at tiles.
  const int side = std::min({options_.tile_px, bgr.cols, bgr.rows}), stride = std::max(1, side / 2);
  // Tile origins every half tile, plus one flush with the right / bottom edge so nothing is missed.
  auto origins = [&](int length) {
    std::vector<int> o;
    for (int p = 0; p + side <= length; p += stride) o.push_back(p);
    if (o.empty() || o.back() + side < length) o.push_back(length - side);
    return o;
  };
  for (int y : origins(bgr.rows))
    for (int x : origins(bgr.cols))
      for (Detection d : run_detector(bgr(cv::Rect(x, y, side, side)))) {
        auto to_frame = [&](Eigen::Vector2f p) {
          return Eigen::Vector2f((x + p.x() * side) / bgr.cols, (y + p.y() * side) / bgr.rows);
        };
        d.centre = to_frame(d.centre);
        for (auto& k : d.keypoints) k = to_frame(k);
        d.size = {d.size.x() * side / bgr.cols, d.size.y() * side / bgr.rows};
        found.push_back(d);
      }
  return weighted_nms(found);
}

std::optional<Detection> PoseTracker::choose(const std::vector<Detection>& found, int w, int h) const {
  if (found.empty()) return std::nullopt;
  std::vector<Detection> by_size = found;
  std::sort(by_size.begin(), by_size.end(),
            [&](const Detection& a, const Detection& b) { return body_size_px(a, w, h) > body_size_px(b, w, h); });
  auto nearest = [&](const Eigen::Vector2f& p) {
    return *std::min_element(by_size.begin(), by_size.end(), [&](const Detection& a, const Detection& b) {
      return (hip_px(a, w, h) - p).norm() < (hip_px(b, w, h) - p).norm();
    });
  };
  if (last_hip_) return nearest(*last_hip_);  // re-acquire the same person after a loss
  switch (options_.person) {
    case TrackerOptions::Person::kLargest: return by_size.front();
    case TrackerOptions::Person::kIndex:
      if (options_.person_index >= static_cast<int>(by_size.size())) return std::nullopt;
      return by_size[options_.person_index];
    case TrackerOptions::Person::kNearest: return nearest(options_.near_px);
  }
  return std::nullopt;
}

bool PoseTracker::run_landmarks(const cv::Mat& bgr, const Roi& roi, FramePose& out) const {
  const GraphModel& model = models_->landmark;
  static const char* kNames[] = {"ld_3d", "world_3d", "activation_heatmap", "activation_segmentation", "output_poseflag"};
  int idx[5];
  for (int k = 0; k < 5; ++k) idx[k] = output_index(model, kNames[k]);
  const auto outputs = model.run({HostTensor::from_floats({1, kLandmarkInputSize, kLandmarkInputSize, 3}, crop(bgr, roi))});
  out.pose_score = outputs.at(idx[4]).floats.at(0);
  if (out.pose_score < options_.min_pose_score) return false;
  static const std::vector<float> kNoHeatmap;
  out.landmarks = decode_pose_landmarks(outputs.at(idx[0]).floats, outputs.at(idx[1]).floats,
                                        options_.refine_with_heatmap ? outputs.at(idx[2]).floats : kNoHeatmap, roi);
  out.roi = roi;
  if (options_.segmentation)
    out.mask = person_mask(segmentation_to_image(outputs.at(idx[3]).floats, roi, bgr.cols, bgr.rows));
  return true;
}

FramePose PoseTracker::process(const io::Frame& frame) {
  FramePose out;
  out.index = frame.index;
  out.pts_s = frame.pts_s;
  const cv::Mat& bgr = frame.bgr;
  bool ok = roi_ && run_landmarks(bgr, *roi_, out);
  if (!ok) {
    const std::optional<Detection> d = choose(detect(bgr), bgr.cols, bgr.rows);
    out.detected = true;
    if (d) {
      out.detection_score = d->score;
      ok = run_landmarks(bgr, roi_from_detection(*d, bgr.cols, bgr.rows), out);
    }
  }
  if (!ok) {
    if (roi_ || (last_hip_ && lost_at_ < 0)) {
      spdlog::info("pose: track lost at frame {} ({:.2f} s)", frame.index, frame.pts_s);
      lost_at_ = frame.index;
    }
    roi_.reset();
    smoother_.reset();
    return out;
  }
  if (lost_at_ >= 0) {
    spdlog::info("pose: person re-acquired at frame {} after {} frames without a pose", frame.index,
                 frame.index - lost_at_);
    lost_at_ = -1;
  }
  out.found = true;
  out.raw = out.landmarks;  // the side decision and the final smoothing are made over the whole track
  if (options_.smoothing) smoother_.apply(out.raw, out.pts_s, out.landmarks);
  roi_ = tracking_roi(out.landmarks);
  last_hip_ = out.landmarks.aux[0].image_px.head<2>();
  return out;
}

}  // namespace reenact::pose
