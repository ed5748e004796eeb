#include "pose/lifting.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "io/error.h"

namespace reenact::pose {
namespace {

constexpr int kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24;

// Rotation taking unit vector `from` onto +y, with no twist about y beyond what is needed.
Eigen::Matrix3d rotation_to_up(const Eigen::Vector3d& from) {
  return Eigen::Quaterniond::FromTwoVectors(from.normalized(), Eigen::Vector3d::UnitY()).toRotationMatrix();
}

}  // namespace

void LiftOptions::validate() const {
  if (focal_px < 0 || !std::isfinite(focal_px))
    throw Error(ErrorCode::kConfig, "lift.focal_px = " + std::to_string(focal_px) + ": must be >= 0 (0 = from the field of view)");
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

// The floor from still feet, in camera axes; `trunk` fills a direction the vectors leave open.
FloorFit fit_floor(const std::vector<LiftInput>& frames, double focal, const Eigen::Vector2d& c,
                   const Eigen::Vector3d& trunk) {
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
  std::vector<std::pair<Eigen::Vector3d, double>> vectors;  // unit vector, weight (its length)
  auto add = [&](const Eigen::Vector3d& v) {
    const double n = v.norm();
    if (n > kMinFloorVector_m && std::isfinite(n)) vectors.push_back({v / n, std::min(n, 2.0)});
  };
  // Footprints: runs of stillness of one foot, at their mean lifted heel/toe position.
  struct Footprint {
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    int frames = 0;
  };
  std::vector<Footprint> prints;
  Footprint open[2];
  for (size_t t = 0; t < T; ++t) {
    const bool s0 = still(t, 0), s1 = still(t, 1);
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    if (s0 || s1) translation = solve_translation(frames[t], focal, c);
    const auto& w = frames[t].world_m;
    for (int s = 0; s < 2; ++s) {
      const bool is_still = s == 0 ? s0 : s1;
      if (is_still) {
        open[s].at += 0.5 * (w[kToe[s]] + w[kHeel[s]]).cast<double>() + translation;
        ++open[s].frames;
      } else if (open[s].frames > 0) {
        open[s].at /= open[s].frames;
        prints.push_back(open[s]);
        open[s] = {};
      }
    }
    if (s0 && s1) {  // both feet down: heel to heel, toe to toe
      add((w[kHeel[0]] - w[kHeel[1]]).cast<double>());
      add((w[kToe[0]] - w[kToe[1]]).cast<double>());
    }
  }
  for (auto& o : open)
    if (o.frames > 0) o.at /= o.frames, prints.push_back(o);
  for (size_t a = 0; a < prints.size(); ++a)
    for (size_t b = a + 1; b < prints.size(); ++b) add(prints[b].at - prints[a].at);  // the path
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

}  // namespace

LiftedCamera estimate_camera(const std::vector<LiftInput>& frames, int width, int height, const LiftOptions& options) {
  options.validate();
  LiftedCamera cam;
  cam.width = width;
  cam.height = height;
  cam.principal_px = {0.5 * width, 0.5 * height};
  cam.focal_px = options.focal_px > 0 ? options.focal_px
                                      : 0.5 * width / std::tan(0.5 * options.horizontal_fov_deg * M_PI / 180.0);
  // Up in camera axes (camera y points down): the floor's normal where still feet are seen.
  const Eigen::Vector3d trunk = trunk_up(frames);
  Eigen::Vector3d up = trunk;
  const FloorFit floor = fit_floor(frames, cam.focal_px, cam.principal_px, trunk);
  cam.floor_vectors = floor.vectors;
  cam.up_residual_deg = floor.residual_deg;
  // Floor vectors that disagree (a moving camera makes feet look still or moving at random): the trunk.
  if (floor.vectors >= kMinFloorVectors && floor.residual_deg <= kMaxFloorResidual_deg) {
    up = floor.normal;
    cam.up_source = floor.spans_floor ? "feet" : "feet+trunk";
    cam.lean_deg = std::acos(std::clamp(up.dot(trunk), -1.0, 1.0)) * 180.0 / M_PI;
  }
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
