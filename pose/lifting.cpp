#include "pose/lifting.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "io/core/error.h"

namespace reenact::pose {
namespace {

constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24, kLeftAnkle = 27, kRightAnkle = 28;

// Rotation taking unit vector `from` onto +y, with no twist about y beyond what is needed.
Eigen::Matrix3d rotation_to_up(const Eigen::Vector3d& from) {
  return Eigen::Quaterniond::FromTwoVectors(from.normalized(), Eigen::Vector3d::UnitY()).toRotationMatrix();
}

}  // namespace

void LiftOptions::validate() const {
  if (focal_px < 0 || !std::isfinite(focal_px))
    throw Error(ErrorCode::kConfig, "lift.focal_px = " + std::to_string(focal_px) + ": must be >= 0 (0 = from the field of view)");
  if (metadata_focal_px < 0 || !std::isfinite(metadata_focal_px))
    throw Error(ErrorCode::kInternal, "lifting: metadata focal length " + std::to_string(metadata_focal_px));
  if (!(horizontal_fov_deg > 1 && horizontal_fov_deg < 179))
    throw Error(ErrorCode::kConfig, "lift.horizontal_fov_deg = " + std::to_string(horizontal_fov_deg) + ": must be in (1, 179)");
}

Eigen::Vector2d LiftedCamera::project(const Eigen::Vector3d& output_point) const {
  // Output frame -> camera frame: y up back to y down, z toward the camera back to z away.
  const Eigen::Vector3d p = up_from_camera.transpose() * output_point;
  return {principal_px.x() + focal_px * p.x() / p.z(), principal_px.y() + focal_px * p.y() / p.z()};
}

Eigen::Vector3d solve_translation(const LiftInput& f, double focal, const Eigen::Vector2d& c) {
  const size_t n = f.world_m.size();
  if (f.image_px.size() != n || f.visibility.size() != n)
    throw Error(ErrorCode::kInternal, "lifting: world, image and visibility sizes differ");
  Eigen::MatrixXd A(2 * n, 3);
  Eigen::VectorXd b(2 * n);
  int used = 0;
  for (size_t j = 0; j < n; ++j) {
    const double w = std::max(0.0f, f.visibility[j]);
    if (w > 0) ++used;
    const double du = f.image_px[j].x() - c.x(), dv = f.image_px[j].y() - c.y();
    const Eigen::Vector3d W = f.world_m[j].cast<double>();
    A.row(2 * j) << w * focal, 0.0, -w * du;
    b(2 * j) = w * (du * W.z() - focal * W.x());
    A.row(2 * j + 1) << 0.0, w * focal, -w * dv;
    b(2 * j + 1) = w * (dv * W.z() - focal * W.y());
  }
  if (used < 2) throw Error(ErrorCode::kInput, "lifting: fewer than 2 visible landmarks in a frame");
  return A.colPivHouseholderQr().solve(b);
}

namespace {

// Heel and toe landmarks are not at one height (BlazePose's heel sits a few cm up: its heel→toe
// vector dips about 20° on a flat floor), so only vectors between like landmarks are used.
constexpr int kHeel[2] = {29, 30}, kToe[2] = {31, 32};  // left, right
constexpr float kFootVisible = 0.5f;
constexpr double kStillFraction = 0.03;
// Shorter vectors tilt with the landmarks' height noise (about 2 cm: 6° over feet side by side, so
// feet together say nothing about up; measured on the dumbbell clip, whose 0.2 m heel-to-heel vector
// rolled the floor by 7° against a level camera).
constexpr double kMinFloorVector_m = 0.35;
// Above this RMS angle the floor vectors do not describe one plane (measured: 13° on the panning
// street clip, 1.3° on the static walk, 6.7° on the aerobics clip's side steps).
constexpr double kMaxFloorResidual_deg = 8.0;  // a still foot moves less than this share of the torso per frame

Eigen::Vector3d trunk_up(const std::vector<LiftInput>& frames) {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const LiftInput& f : frames) {
    if (f.world_m.size() < 33) continue;
    const Eigen::Vector3f hips = 0.5f * (f.world_m[kLeftHip] + f.world_m[kRightHip]);
    const Eigen::Vector3f shoulders = 0.5f * (f.world_m[kLeftShoulder] + f.world_m[kRightShoulder]);
    const Eigen::Vector3d d = (shoulders - hips).cast<double>();
    if (d.norm() > 1e-6) up += d.normalized();
  }
  if (up.norm() < 1e-6) return -Eigen::Vector3d::UnitY();  // no body seen: assume a level camera
  return up.normalized();
}

struct FloorFit {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  int vectors = 0;
  bool spans_floor = false;  // the vectors span two directions of the floor, not one line
  double residual_deg = 0.0;
};
constexpr double kMinSpread = 0.05;  // middle eigenvalue of the unit vectors' scatter (of 1)

// What the floor is fitted to at one focal length: vectors between like landmarks of both feet
// while both are still (within a frame: the focal length does not change them) and footprints
// (a still foot's lifted position: their differences, the path, scale in depth with the focal
// length). Which frames are still is decided in the image, so the footprints are the same ones,
// in the same order, at every focal length.
struct FloorSamples {
  std::vector<Eigen::Vector3d> pair_vectors;
  std::vector<Eigen::Vector3d> prints;
};

FloorSamples floor_samples(const std::vector<LiftInput>& frames, double focal, const Eigen::Vector2d& c) {
  const size_t T = frames.size();
  auto has = [&](size_t t) { return t < T && frames[t].world_m.size() >= 33; };
  auto foot_seen = [&](size_t t, int s) {
    return has(t) && frames[t].visibility[kHeel[s]] > kFootVisible && frames[t].visibility[kToe[s]] > kFootVisible;
  };
  auto torso_px = [&](size_t t) {
    const auto& p = frames[t].image_px;
    return (0.5f * (p[kLeftShoulder] + p[kRightShoulder]) - 0.5f * (p[kLeftHip] + p[kRightHip])).norm();
  };
  auto still = [&](size_t t, int s) {
    if (t == 0 || !foot_seen(t - 1, s) || !foot_seen(t, s) || !foot_seen(t + 1, s)) return false;
    const double limit = 2 * kStillFraction * torso_px(t);
    for (int j : {kHeel[s], kToe[s]})
      if ((frames[t + 1].image_px[j] - frames[t - 1].image_px[j]).norm() > limit) return false;
    return true;
  };
  FloorSamples out;
  Eigen::Vector3d open_at[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  int open_frames[2] = {0, 0};
  auto close = [&](int s) {
    if (open_frames[s] > 0) out.prints.push_back(open_at[s] / open_frames[s]);
    open_at[s].setZero();
    open_frames[s] = 0;
  };
  for (size_t t = 0; t < T; ++t) {
    const bool s0 = still(t, 0), s1 = still(t, 1);
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    if (s0 || s1) translation = solve_translation(frames[t], focal, c);
    const auto& w = frames[t].world_m;
    for (int s = 0; s < 2; ++s) {
      if (s == 0 ? s0 : s1) {
        open_at[s] += 0.5 * (w[kToe[s]] + w[kHeel[s]]).cast<double>() + translation;
        ++open_frames[s];
      } else {
        close(s);
      }
    }
    if (s0 && s1) {  // both feet down: heel to heel, toe to toe
      out.pair_vectors.push_back((w[kHeel[0]] - w[kHeel[1]]).cast<double>());
      out.pair_vectors.push_back((w[kToe[0]] - w[kToe[1]]).cast<double>());
    }
  }
  close(0), close(1);
  return out;
}

// The floor from the samples, in camera axes; `trunk` fills a direction the vectors leave open.
// `pairs` and `prints` pick (with repeats: a bootstrap) which samples count; null = all.
FloorFit fit_floor(const FloorSamples& samples, const Eigen::Vector3d& trunk, const std::vector<int>* pairs = nullptr,
                   const std::vector<int>* prints = nullptr) {
  std::vector<std::pair<Eigen::Vector3d, double>> vectors;  // unit vector, weight (its length)
  auto add = [&](const Eigen::Vector3d& v) {
    const double n = v.norm();
    if (n > kMinFloorVector_m && std::isfinite(n)) vectors.push_back({v / n, std::min(n, 2.0)});
  };
  if (!pairs) {
    for (const Eigen::Vector3d& v : samples.pair_vectors) add(v);
  } else {
    for (int i : *pairs) add(samples.pair_vectors[i]);
  }
  std::vector<const Eigen::Vector3d*> at;
  if (!prints) {
    for (const Eigen::Vector3d& p : samples.prints) at.push_back(&p);
  } else {
    for (int i : *prints) at.push_back(&samples.prints[i]);
  }
  for (size_t a = 0; a < at.size(); ++a)
    for (size_t b = a + 1; b < at.size(); ++b) add(*at[b] - *at[a]);  // the path (a repeat: too short, dropped)
  FloorFit fit;
  fit.vectors = static_cast<int>(vectors.size());
  if (fit.vectors < kMinFloorVectors) return fit;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  double total = 0;
  for (const auto& [v, w] : vectors) scatter += w * v * v.transpose(), total += w;
  scatter /= total;
  // A small pull towards the trunk decides only what the floor vectors leave open.
  const Eigen::Matrix3d a = scatter + 0.02 * (Eigen::Matrix3d::Identity() - trunk * trunk.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
  fit.normal = eig.eigenvectors().col(0);
  // Vectors along one line only (feet side by side, never a step): the trunk decided the rest.
  fit.spans_floor = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues()(1) > kMinSpread;
  if (fit.normal.dot(trunk) < 0) fit.normal = -fit.normal;
  double sq = 0;
  for (const auto& [v, w] : vectors) sq += w * std::pow(v.dot(fit.normal), 2);
  fit.residual_deg = std::asin(std::min(1.0, std::sqrt(sq / total))) * 180.0 / M_PI;
  return fit;
}

bool usable(const FloorFit& fit) {
  return fit.vectors >= kMinFloorVectors && fit.residual_deg <= kMaxFloorResidual_deg;
}

// The standing axis: mid-ankle to mid-shoulder, averaged over the frames (`pick`: which frames, with
// repeats; null = all). Unlike the trunk alone it stays near vertical through a walk's forward
// lean (measured on the PETS 2009 clip below: trunk 3° further from the floor's normal).
Eigen::Vector3d standing_axis(const std::vector<LiftInput>& frames, const std::vector<int>* pick = nullptr) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  auto add = [&](const LiftInput& f) {
    if (f.world_m.size() < 33) return;
    const Eigen::Vector3f d = 0.5f * (f.world_m[kLeftShoulder] + f.world_m[kRightShoulder]) -
                              0.5f * (f.world_m[kLeftAnkle] + f.world_m[kRightAnkle]);
    if (d.norm() > 1e-6) sum += d.cast<double>().normalized();
  };
  if (!pick) {
    for (const LiftInput& f : frames) add(f);
  } else {
    for (int i : *pick) add(frames[i]);
  }
  return sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d(-Eigen::Vector3d::UnitY());
}


}  // namespace

FocalEstimate estimate_focal_from_floor(const std::vector<LiftInput>& frames, int width, int height) {
  FocalEstimate est;
  const Eigen::Vector2d c(0.5 * width, 0.5 * height);
  auto focal_of = [&](double fov_deg) { return 0.5 * width / std::tan(0.5 * fov_deg * M_PI / 180.0); };
  const double f_lo = focal_of(kMaxFov_deg), f_hi = focal_of(kMinFov_deg);
  std::vector<double> log_f(kFocalSteps);
  std::vector<std::vector<Eigen::Vector3d>> prints(kFocalSteps);  // the same footprints at every f
  for (int k = 0; k < kFocalSteps; ++k) {
    log_f[k] = std::log(f_lo) + (std::log(f_hi) - std::log(f_lo)) * k / (kFocalSteps - 1);
    prints[k] = floor_samples(frames, std::exp(log_f[k]), c).prints;
  }
  // The path's cost grows with the square of the footprints (and 41 times, with the bootstrap): a
  // long video keeps kMaxFocalPrints of them, evenly spread over its length.
  if (prints[0].size() > static_cast<size_t>(kMaxFocalPrints)) {
    const size_t n = prints[0].size();
    for (auto& p : prints) {
      std::vector<Eigen::Vector3d> kept;
      for (int i = 0; i < kMaxFocalPrints; ++i) kept.push_back(p[i * n / kMaxFocalPrints]);
      p = std::move(kept);
    }
  }
  const int n_prints = static_cast<int>(prints[0].size());
  std::vector<int> posed;  // frames with a pose, for resampling the standing axis
  for (size_t t = 0; t < frames.size(); ++t)
    if (frames[t].world_m.size() >= 33) posed.push_back(static_cast<int>(t));
  if (n_prints < 3 || posed.empty()) {
    est.note = "too few footprints (" + std::to_string(n_prints) + "): feet hidden or never still";
    return est;
  }
  // Tilt (deg) of the path between footprints out of the plane square to the standing axis, at every
  // f: each step weighted by how much of it goes away from the camera (only that part changes with f),
  // signed (> 0: the path rises as it goes away). `pick`: which footprints (with repeats), null = all.
  // Fewer than kMinPathVectors steps: NaN.
  auto path_tilt = [&](const std::vector<int>* pick, const Eigen::Vector3d& axis) {
    std::vector<double> tilt(kFocalSteps, std::nan(""));
    std::vector<int> all;
    if (!pick) {
      all.resize(n_prints);
      for (int i = 0; i < n_prints; ++i) all[i] = i;
      pick = &all;
    }
    for (int k = 0; k < kFocalSteps; ++k) {
      double rise = 0, total = 0;
      int used = 0;
      for (size_t a = 0; a < pick->size(); ++a)
        for (size_t b = a + 1; b < pick->size(); ++b) {
          const Eigen::Vector3d v = prints[k][(*pick)[b]] - prints[k][(*pick)[a]];
          const double n = v.norm();
          if (!(n > kMinFloorVector_m) || !std::isfinite(n)) continue;
          const Eigen::Vector3d u = v / n;
          const double w = std::min(n, 2.0);
          rise += w * u.z() * u.dot(axis), total += w * std::abs(u.z()), ++used;
        }
      if (used >= kMinPathVectors && total > 1e-9)
        tilt[k] = std::asin(std::clamp(rise / total, -1.0, 1.0)) * 180.0 / M_PI;
    }
    return tilt;
  };
  // The f where the path is level: the first sign change (from short to long focal lengths), in log f.
  auto level_at = [&](const std::vector<double>& tilt) {
    for (int k = 1; k < kFocalSteps; ++k) {
      const double a = tilt[k - 1], b = tilt[k];
      if (!std::isnan(a) && !std::isnan(b) && (a <= 0) != (b <= 0)) return log_f[k - 1] + (log_f[k] - log_f[k - 1]) * a / (a - b);
    }
    return std::nan("");
  };
  const std::vector<double> tilt = path_tilt(nullptr, standing_axis(frames));
  double lo = 1e9, hi = -1e9;
  for (double t : tilt)
    if (!std::isnan(t)) lo = std::min(lo, t), hi = std::max(hi, t);
  est.path_tilt_range_deg = hi >= lo ? hi - lo : 0.0;
  const double root = level_at(tilt);
  if (std::isnan(root) || est.path_tilt_range_deg < kMinTiltRange_deg) {
    est.note = hi < lo ? "too few steps between footprints"
               : std::isnan(root)
                   ? "the path is level at no field of view between " + std::to_string(int(kMinFov_deg)) + " and " +
                         std::to_string(int(kMaxFov_deg)) + " deg"
                   : "the path's tilt hardly depends on the focal length (a level camera, or no walk towards or away from it)";
    return est;
  }
  est.focal_px = std::exp(root);
  // Uncertainty: bootstrap over footprints and frames (fixed seed: the same video, the same answer).
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> pick_print(0, n_prints - 1), pick_frame(0, static_cast<int>(posed.size()) - 1);
  std::vector<double> roots;
  for (int r = 0; r < kBootstrapRounds; ++r) {
    std::vector<int> pick(n_prints), axis_frames(posed.size());
    for (int& i : pick) i = pick_print(rng);
    for (int& i : axis_frames) i = posed[pick_frame(rng)];
    const double x = level_at(path_tilt(&pick, standing_axis(frames, &axis_frames)));
    if (!std::isnan(x)) roots.push_back(x);
  }
  const double lost = 1.0 - static_cast<double>(roots.size()) / kBootstrapRounds;
  if (roots.size() < 5) {
    est.note = "the level path does not survive resampling the footprints";
    return est;
  }
  std::sort(roots.begin(), roots.end());
  auto quantile = [&](double q) { return std::exp(roots[std::min(roots.size() - 1, static_cast<size_t>(q * roots.size()))]); };
  est.low_px = quantile(0.16), est.high_px = quantile(0.84);
  est.determined = lost <= kMaxLostRounds && est.high_px / est.low_px <= kMaxFocalSpread;
  char buf[160];
  std::snprintf(buf, sizeof buf, "68%% interval %.0f-%.0f px, %.0f%% of resamplings without a level path", est.low_px,
                est.high_px, 100 * lost);
  est.note = buf;
  return est;
}

LiftedCamera estimate_camera(const std::vector<LiftInput>& frames, int width, int height, const LiftOptions& options,
                             const std::vector<SceneSegment>& scene) {
  options.validate();
  LiftedCamera cam;
  cam.width = width;
  cam.height = height;
  cam.principal_px = {0.5 * width, 0.5 * height};
  // Focal length: given > the container's metadata > the floor's estimate > the assumed field of view.
  if (options.focal_px > 0) {
    cam.focal_px = options.focal_px, cam.focal_source = "given";
  } else if (options.estimate_focal && options.metadata_focal_px > 0) {
    cam.focal_px = options.metadata_focal_px, cam.focal_source = "metadata";
  } else {
    cam.focal_px = 0.5 * width / std::tan(0.5 * options.horizontal_fov_deg * M_PI / 180.0);
    cam.focal_source = options.estimate_focal ? "assumed" : "given fov";
    if (options.estimate_focal) {
      cam.focal_estimate = estimate_focal_from_floor(frames, width, height);
      if (cam.focal_estimate.determined) cam.focal_px = cam.focal_estimate.focal_px, cam.focal_source = "floor";
    }
  }
  // Up in camera axes (camera y points down): the floor's normal where still feet are seen; else
  // the scene's verticals; else the trunk. The verticals (or the trunk) also decide what feet side
  // by side leave open.
  const Eigen::Vector3d trunk = trunk_up(frames);
  if (options.scene_verticals)
    cam.verticals = vertical_direction(scene, cam.focal_px, cam.principal_px, width);
  else
    cam.verticals.note = "switched off (lifting.scene_verticals)";
  const Eigen::Vector3d prior = cam.verticals.found ? cam.verticals.up : trunk;
  Eigen::Vector3d up = prior;
  cam.up_source = cam.verticals.found ? "verticals" : "trunk";
  const FloorFit floor = fit_floor(floor_samples(frames, cam.focal_px, cam.principal_px), prior);
  cam.floor_vectors = floor.vectors;
  cam.up_residual_deg = floor.residual_deg;
  // Floor vectors that disagree (a moving camera makes feet look still or moving at random): not used.
  if (usable(floor)) {
    up = floor.normal;
    cam.up_source = floor.spans_floor ? "feet" : cam.verticals.found ? "feet+verticals" : "feet+trunk";
  }
  auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI;
  };
  if (cam.up_source != "trunk") cam.lean_deg = angle(up, trunk);
  if (cam.verticals.found) cam.up_to_verticals_deg = angle(up, cam.verticals.up);
  // Camera axes (x right, y down, z away) -> output (x right, y up, z toward the camera) is a flip
  // of y and z; then tilt so that the measured up becomes +y.
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  cam.up_from_camera = rotation_to_up(flip * up) * flip;
  return cam;
}

std::vector<Eigen::Vector3f> lift_frame(const LiftInput& f, const LiftedCamera& cam) {
  const Eigen::Vector3d t = solve_translation(f, cam.focal_px, cam.principal_px);
  std::vector<Eigen::Vector3f> out;
  out.reserve(f.world_m.size());
  for (const Eigen::Vector3f& w : f.world_m) out.push_back((cam.up_from_camera * (w.cast<double>() + t)).cast<float>());
  return out;
}

}  // namespace reenact::pose
