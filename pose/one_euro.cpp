#include "pose/one_euro.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "io/config_reader.h"
#include "io/core/error.h"

namespace reenact::pose {
namespace {

constexpr double kPi = 3.14159265358979323846;
// MediaPipe's min_allowed_object_scale: below it the points are passed through unfiltered.
constexpr double kMinObjectScale = 1e-6;

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void check(const OneEuroOptions& o, const std::string& where) {
  auto fail = [&](const char* field, double value, const char* rule) {
    throw Error(ErrorCode::kConfig, where + "." + field + " = " + number(value) + ": " + rule);
  };
  // A cutoff of 0 makes alpha 0: the filter would never move from its first value.
  if (!(o.min_cutoff_hz > 0) || !std::isfinite(o.min_cutoff_hz))
    fail("min_cutoff_hz", o.min_cutoff_hz, "must be a finite frequency > 0 (MediaPipe's landmarks: 0.05)");
  if (!(o.beta >= 0) || !std::isfinite(o.beta)) fail("beta", o.beta, "must be >= 0 (0 = a fixed low-pass)");
  if (!(o.derivative_cutoff_hz > 0) || !std::isfinite(o.derivative_cutoff_hz))
    fail("derivative_cutoff_hz", o.derivative_cutoff_hz, "must be a finite frequency > 0 (MediaPipe: 1.0)");
}

// (bbox width + bbox height) / 2 of the points' x, y (MediaPipe GetObjectScale).
double object_scale(const std::vector<Eigen::Vector3f>& points) {
  if (points.empty()) return 0.0;
  Eigen::Vector2f lo = points[0].head<2>(), hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  return 0.5 * (static_cast<double>(hi.x() - lo.x()) + (hi.y() - lo.y()));
}

}  // namespace

void OneEuroOptions::validate() const { check(*this, "one_euro"); }

OneEuroOptions landmark_one_euro() { return {0.05, 80.0, 1.0}; }
OneEuroOptions aux_one_euro() { return {0.01, 10.0, 1.0}; }
OneEuroOptions world_one_euro() { return {0.1, 40.0, 1.0}; }

OneEuroOptions read_one_euro(const YAML::Node& node, const std::string& where) {
  OneEuroOptions o;
  io::ConfigReader in(node, where);  // remembers which keys it read
  in.read("min_cutoff_hz", o.min_cutoff_hz);
  in.read("beta", o.beta);
  in.read("derivative_cutoff_hz", o.derivative_cutoff_hz);
  in.reject_unknown();
  check(o, where);
  return o;
}

double LowPassFilter::apply(double value, double alpha) {
  stored_ = initialized_ ? alpha * value + (1.0 - alpha) * stored_ : value;
  initialized_ = true;
  raw_ = value;
  return stored_;
}

OneEuroFilter::OneEuroFilter(const OneEuroOptions& options) : options_(options) { options_.validate(); }

double OneEuroFilter::alpha(double cutoff_hz) const {
  const double te = 1.0 / frequency_hz_;
  const double tau = 1.0 / (2.0 * kPi * cutoff_hz);
  return 1.0 / (1.0 + tau / te);
}

double OneEuroFilter::apply(double value, double timestamp_s, double value_scale) {
  if (has_time_ && timestamp_s <= last_time_s_) return value;
  if (has_time_) frequency_hz_ = 1.0 / (timestamp_s - last_time_s_);
  has_time_ = true;
  last_time_s_ = timestamp_s;
  // MediaPipe differentiates against the previous raw value, not the filtered one.
  const double speed = x_.initialized() ? (value - x_.last_raw()) * value_scale * frequency_hz_ : 0.0;
  const double smoothed_speed = dx_.apply(speed, alpha(options_.derivative_cutoff_hz));
  const double cutoff = options_.min_cutoff_hz + options_.beta * std::fabs(smoothed_speed);
  return x_.apply(value, alpha(cutoff));
}

void OneEuroFilter::reset() {
  x_.reset();
  dx_.reset();
  has_time_ = false;
  frequency_hz_ = 30.0;
}

LandmarkSmoother::LandmarkSmoother(const OneEuroOptions& options, ValueScaling scaling)
    : options_(options), scaling_(scaling) {
  options_.validate();
}

std::vector<Eigen::Vector3f> LandmarkSmoother::apply(const std::vector<Eigen::Vector3f>& points, double timestamp_s) {
  if (filters_.empty()) filters_.assign(points.size() * 3, OneEuroFilter(options_));
  if (filters_.size() != points.size() * 3)
    throw Error(ErrorCode::kInternal, "landmark smoother: " + std::to_string(points.size()) + " points, expected " +
                                          std::to_string(filters_.size() / 3) + " (call reset() to change)");
  double value_scale = 1.0;
  if (scaling_ == ValueScaling::kObjectSize) {
    const double scale = object_scale(points);
    if (scale < kMinObjectScale) return points;  // MediaPipe: too small to scale, pass through
    value_scale = 1.0 / scale;
  }
  std::vector<Eigen::Vector3f> out(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    for (int c = 0; c < 3; ++c)
      out[i][c] = static_cast<float>(filters_[3 * i + c].apply(points[i][c], timestamp_s, value_scale));
  return out;
}

void LandmarkSmoother::reset() { filters_.clear(); }

VisibilitySmoother::VisibilitySmoother(double alpha) : alpha_(alpha) {
  if (!(alpha > 0 && alpha <= 1))
    throw Error(ErrorCode::kConfig, "visibility smoothing alpha = " + number(alpha) + ": must be in (0, 1]");
}

std::vector<float> VisibilitySmoother::apply(const std::vector<float>& visibility) {
  if (filters_.size() != visibility.size()) filters_.assign(visibility.size(), LowPassFilter());
  std::vector<float> out(visibility.size());
  for (size_t i = 0; i < visibility.size(); ++i) out[i] = static_cast<float>(filters_[i].apply(visibility[i], alpha_));
  return out;
}

}  // namespace reenact::pose
