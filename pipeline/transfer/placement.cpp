#include "pipeline/transfer/placement.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <cstdio>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/reenactment_video.h"

namespace reenact::pipeline {
namespace {

constexpr int kFeet[2] = {h36m::kLAnkle, h36m::kRAnkle};

Eigen::Vector2d ground(const Eigen::Vector3f& p) { return {p.x(), p.z()}; }

// Rotation about the up axis (y) by `a` radians, acting on (x, z).
Eigen::Vector2d turn(const Eigen::Vector2d& v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.x() + s * v.y(), -s * v.x() + c * v.y()};
}

// What the target's camera sees of a body: every joint inside the picture (with the margin, or
// no less than the start posture keeps), not nearer than the limit, and (footprint) the pelvis
// inside the floor box.
struct Scene {
  const TrackedVideo& target;
  std::array<float, 17> ratio;  // the picture's proportions (image_bone_ratios), as the output is drawn
  ImageAlignment align;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // allowed pixel bounds
  double min_depth = 0;
  bool footprint = false;
  Eigen::Vector2d box_lo{0, 0}, box_hi{0, 0};

  double depth(const Eigen::Vector3f& p) const {
    return (target.camera.up_from_camera.transpose() * p.cast<double>()).z();
  }
  // How far (px) the body's farthest joint lies outside the picture's bounds: 0 = inside; infinite
  // where it comes nearer than the limit or (footprint) its pelvis leaves the floor box.
  double overflow(const std::array<Eigen::Vector3f, 17>& joints) const {
    constexpr double kNever = std::numeric_limits<double>::infinity();
    if (depth(joints[h36m::kPelvis]) < min_depth) return kNever;
    if (footprint) {
      const Eigen::Vector2d g = ground(joints[h36m::kPelvis]);
      if ((g.array() < box_lo.array()).any() || (g.array() > box_hi.array()).any()) return kNever;
    }
    double out = 0;
    for (const Eigen::Vector2d& q : image_joints(target, joints, ratio, align))
      out = std::max({out, x0 - q.x(), q.x() - x1, y0 - q.y(), q.y() - y1});
    return out;
  }
  bool sees(const std::array<Eigen::Vector3f, 17>& joints) const { return overflow(joints) == 0; }
};

std::array<Eigen::Vector3f, 17> frame_joints(const PoseSequence& s, int64_t t) {
  std::array<Eigen::Vector3f, 17> j;
  for (int k = 0; k < 17; ++k) j[k] = s.at(t, k);
  return j;
}

// Frame t of `m` with its pelvis on the floor at `pos`, the body turned by `heading` about its pelvis.
std::array<Eigen::Vector3f, 17> placed(const PoseSequence& m, int64_t t, const Eigen::Vector2d& pos, double heading) {
  std::array<Eigen::Vector3f, 17> j = frame_joints(m, t);
  const Eigen::Vector3f p = j[h36m::kPelvis];
  for (Eigen::Vector3f& q : j) {
    const Eigen::Vector2d r = turn(ground(q) - ground(p), heading);
    q = {static_cast<float>(pos.x() + r.x()), q.y(), static_cast<float>(pos.y() + r.y())};
  }
  return j;
}

void set_frame(PoseSequence& s, int64_t t, const std::array<Eigen::Vector3f, 17>& j) {
  for (int k = 0; k < 17; ++k) s.set(t, k, j[k]);
}

// The foot-contact correction: the root shifted so that a contact foot stays where it touched
// down (and with lift_feet, raised or lowered so contact feet rest on the floor).
void plant(PoseSequence& m, double floor_y, const PlacementOptions& o) {
  const int64_t T = m.frames;
  if (T < 2) return;
  std::vector<Eigen::Vector2d> shift(T, Eigen::Vector2d::Zero());
  std::vector<double> lift(T, 0.0);
  Eigen::Vector2d anchor[2];
  bool down[2] = {false, false};
  int64_t since[2] = {0, 0};
  for (int64_t t = 0; t < T; ++t) {
    const Eigen::Vector2d prev = t > 0 ? shift[t - 1] : Eigen::Vector2d::Zero();
    int stance = -1;  // the foot that has stood longest holds the body
    double lowest = 1e9;
    for (int f = 0; f < 2; ++f) {
      const Eigen::Vector3f p = m.at(t, kFeet[f]);
      const double h = p.y() - floor_y;
      const double v = t > 0 ? (ground(p) - ground(m.at(t - 1, kFeet[f]))).norm() * m.fps : 0;
      const bool contact = h < o.contact_height_m && v < o.contact_speed_m_s;
      if (contact && !down[f]) anchor[f] = ground(p) + prev, since[f] = t;  // where it touched down, as corrected
      down[f] = contact;
      if (contact) {
        lowest = std::min(lowest, h);
        if (stance < 0 || since[f] < since[stance]) stance = f;
      }
    }
    shift[t] = stance >= 0 ? Eigen::Vector2d(anchor[stance] - ground(m.at(t, kFeet[stance]))) : prev;
    lift[t] = stance >= 0 ? -lowest : (t > 0 ? lift[t - 1] : 0.0);
    lift[t] = o.lift_feet ? std::clamp(lift[t], -0.15, 0.15) : 0.0;
  }
  // A short moving average: a foot lifting off changes the demand by a step.
  std::vector<Eigen::Vector2d> s2(T);
  std::vector<double> l2(T);
  for (int64_t t = 0; t < T; ++t) {
    Eigen::Vector2d a = Eigen::Vector2d::Zero();
    double b = 0;
    int n = 0;
    for (int64_t k = std::max<int64_t>(0, t - 1); k <= std::min(T - 1, t + 1); ++k) a += shift[k], b += lift[k], ++n;
    s2[t] = a / n, l2[t] = b / n;
  }
  // Frame 0 is the target's own posture: the correction starts from zero there.
  const Eigen::Vector2d s0 = s2[0];
  const double l0 = l2[0];
  for (int64_t t = 0; t < T; ++t)
    for (int j = 0; j < m.joints(); ++j) {
      const Eigen::Vector3f p = m.at(t, j);
      m.set(t, j, {static_cast<float>(p.x() + s2[t].x() - s0.x()), static_cast<float>(p.y() + l2[t] - l0),
                   static_cast<float>(p.z() + s2[t].y() - s0.y())});
    }
}

// A unit vector's angle to the up axis (y), degrees.
double angle_to_up_deg(const Eigen::Vector3f& unit) {
  return std::acos(std::clamp(double(unit.y()), -1.0, 1.0)) * 180 / M_PI;
}

// The trunk's angle to the up axis on frame t (degrees; 0 for a degenerate trunk).
double tilt_at(const PoseSequence& m, int64_t t) {
  const Eigen::Vector3f d = m.at(t, h36m::kThorax) - m.at(t, h36m::kPelvis);
  return d.norm() > 1e-6 ? angle_to_up_deg(d.normalized()) : 0;
}

// Per frame the lean's slow part: the unit trunk direction's per-axis median over the second
// around it (a bow of a few frames does not move it); zero where the trunk is degenerate.
std::vector<Eigen::Vector3f> slow_lean(const PoseSequence& m) {
  const int64_t T = m.frames;
  std::vector<Eigen::Vector3f> trunk(T), slow(T, Eigen::Vector3f::Zero());
  for (int64_t t = 0; t < T; ++t) {
    const Eigen::Vector3f d = m.at(t, h36m::kThorax) - m.at(t, h36m::kPelvis);
    trunk[t] = d.norm() > 1e-6 ? Eigen::Vector3f(d.normalized()) : Eigen::Vector3f::UnitY();
  }
  const int64_t half = std::max<int64_t>(1, std::lround(0.5 * m.fps));
  std::vector<float> v;
  for (int64_t t = 0; t < T; ++t) {
    for (int c = 0; c < 3; ++c) {
      v.clear();
      for (int64_t k = std::max<int64_t>(0, t - half); k <= std::min(T - 1, t + half); ++k) v.push_back(trunk[k][c]);
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      slow[t][c] = v[v.size() / 2];
    }
    if (slow[t].norm() > 1e-6) slow[t].normalize();
  }
  return slow;
}

// The upright correction (placement.h): frame t >= 1 rotated about its lower ankle, towards the
// up axis in the plane of its lean, by min(1, t / ease) of the excess over allowed_deg of the
// lean's slow part (slow_lean: a bow or a quick sway is the behavior's and stays). Returns the
// largest rotation made (degrees; 0 if none).
double straighten(PoseSequence& m, double allowed_deg, double ease_s) {
  const int64_t T = m.frames;
  if (T < 2) return 0;
  const std::vector<Eigen::Vector3f> lean = slow_lean(m);
  const double ease = std::max(1.0, ease_s * m.fps);
  double most = 0;
  for (int64_t t = 1; t < T; ++t) {
    const Eigen::Vector3f slow = lean[t];
    if (slow.norm() < 1e-6) continue;
    const double excess = angle_to_up_deg(slow) - allowed_deg;
    const Eigen::Vector3f axis = slow.cross(Eigen::Vector3f::UnitY());
    if (excess <= 0 || axis.norm() < 1e-6) continue;
    const double angle = excess * std::min(1.0, t / ease);
    const Eigen::Matrix3f r = Eigen::AngleAxisf(static_cast<float>(angle * M_PI / 180), axis.normalized()).toRotationMatrix();
    // About the lower ankle, so the foot that carries the body stays where it stands; blended
    // smoothly (2 cm scale) where both are down, so the pivot does not jump between the feet.
    const Eigen::Vector3f l = m.at(t, h36m::kLAnkle), rr = m.at(t, h36m::kRAnkle);
    const float w = 1.0f / (1.0f + std::exp((l.y() - rr.y()) / 0.02f));
    const Eigen::Vector3f pivot = w * l + (1 - w) * rr;
    for (int j = 0; j < m.joints(); ++j) m.set(t, j, pivot + r * (m.at(t, j) - pivot));
    most = std::max(most, angle);
  }
  return most;
}

}  // namespace

RootMode parse_root_mode(const std::string& name) {
  if (name == "scene") return RootMode::kScene;
  if (name == "source") return RootMode::kSource;
  if (name == "in-place") return RootMode::kInPlace;
  throw Error(ErrorCode::kUsage, "--root '" + name + "': use scene, source or in-place");
}

const char* to_string(RootMode mode) {
  return mode == RootMode::kScene ? "scene" : mode == RootMode::kSource ? "source" : "in-place";
}

void PlacementOptions::validate() const {
  auto bad = [](const std::string& what) { throw Error(ErrorCode::kUsage, "placement: " + what); };
  if (!(margin >= 0 && margin < 0.4)) bad("margin must be in [0, 0.4)");
  if (!(nearest_factor > 0 && nearest_factor <= 2)) bad("nearest_factor must be in (0, 2]");
  if (!(max_turn_deg_s > 0)) bad("max_turn_deg_s must be > 0");
  if (!(lookahead_s > 0)) bad("lookahead_s must be > 0");
  if (!(contact_height_m > 0) || !(contact_speed_m_s > 0)) bad("contact thresholds must be > 0");
  if (!(allowed_tilt_deg >= 0 && allowed_tilt_deg <= 90)) bad("allowed_tilt_deg must be in [0, 90]");
  if (!(upright_ease_s >= 0)) bad("upright_ease_s must be >= 0");
  if (!(plain_edge_share >= 0 && plain_edge_share <= 1)) bad("plain_edge_share must be in [0, 1]");
}

double floor_height(const PoseSequence& body) {
  std::vector<double> lows;
  for (int64_t t = 0; t < body.frames; ++t)
    if (body.is_valid(t)) lows.push_back(std::min(body.at(t, h36m::kLAnkle).y(), body.at(t, h36m::kRAnkle).y()));
  if (lows.empty()) return 0;
  std::sort(lows.begin(), lows.end());
  return lows[lows.size() / 10];  // the 10th percentile: a foot on the floor, not a mis-tracked one
}

FootStats foot_stats(const PoseSequence& seq, double floor_y, const PlacementOptions& o) {
  FootStats s;
  int64_t contacts = 0, pairs = 0;
  double skate = 0, up = 0;
  // The feet averaged over 5 frames: a tracked video's jitter (1 cm a frame is 0.3 m/s) would
  // otherwise hide every contact; a smooth motion is left as it is.
  auto foot = [&](int64_t t, int f) {
    Eigen::Vector3f a = Eigen::Vector3f::Zero();
    int n = 0;
    for (int64_t k = std::max<int64_t>(0, t - 2); k <= std::min(seq.frames - 1, t + 2); ++k)
      if (seq.is_valid(k)) a += seq.at(k, f), ++n;
    return Eigen::Vector3f(a / std::max(n, 1));
  };
  for (int64_t t = 1; t < seq.frames; ++t) {
    if (!seq.is_valid(t) || !seq.is_valid(t - 1)) continue;
    for (int f : kFeet) {
      const Eigen::Vector3f p = foot(t, f), q = foot(t - 1, f);
      const double step = (ground(p) - ground(q)).norm(), h = p.y() - floor_y;
      ++pairs;
      if (h < o.contact_height_m && step * seq.fps < o.contact_speed_m_s) skate += step, up += std::max(h, 0.0), ++contacts;
    }
  }
  if (contacts > 0) s.skate_mm = 1000 * skate / contacts, s.float_mm = 1000 * up / contacts;
  s.contact_fraction = pairs > 0 ? double(contacts) / pairs : 0;
  return s;
}

double lean_deg(const PoseSequence& seq) {
  double sum = 0;
  int64_t n = 0;
  for (const Eigen::Vector3f& l : slow_lean(seq))
    if (l.norm() > 1e-6) sum += angle_to_up_deg(l), ++n;
  return n > 0 ? sum / n : 0;
}

double trunk_tilt_deg(const PoseSequence& seq) {
  double sum = 0;
  int64_t n = 0;
  for (int64_t t = 0; t < seq.frames; ++t) {
    if (!seq.is_valid(t)) continue;
    const Eigen::Vector3f d = seq.at(t, h36m::kThorax) - seq.at(t, h36m::kPelvis);
    if (d.norm() < 1e-6) continue;
    sum += angle_to_up_deg(d.normalized()), ++n;
  }
  return n > 0 ? sum / n : 0;
}

Placement place_motion(const PoseSequence& result, const TrackedVideo& target, int64_t at, RootMode mode,
                       const PlacementOptions& o) {
  o.validate();
  Placement out;
  out.mode = mode;
  out.motion = result;
  out.floor_y = floor_height(target.body);
  const int64_t T = result.frames;
  if (T == 0) return out;
  out.start_tilt_deg = tilt_at(result, 0);
  // Upright first (not for `source`: the model's motion as it is); the placement below then steers
  // the straightened body, whose pelvis path is the one placed.
  PoseSequence straight = result;
  if (o.upright && mode != RootMode::kSource)
    out.straightened_deg = straighten(straight, o.allowed_tilt_deg, o.upright_ease_s);
  for (int64_t t = 0; t < T; ++t) out.source_path.push_back(ground(straight.at(t, h36m::kPelvis)));
  const Eigen::Vector2d start = out.source_path.front();
  if (mode == RootMode::kSource) {
    out.placed_path = out.source_path;
    out.feet_before = out.feet_after = foot_stats(out.motion, out.floor_y, o);
    return out;
  }
  if (mode == RootMode::kInPlace) {
    for (int64_t t = 0; t < T; ++t) set_frame(out.motion, t, placed(straight, t, start, 0));
    for (int64_t t = 0; t < T; ++t) out.placed_path.push_back(start);
    out.feet_before = out.feet_after = foot_stats(out.motion, out.floor_y, o);
    return out;
  }

  // Scene. The decoded feet may stand above or below the target's floor (the model's own stature
  // and floor): the body is lowered or raised onto it, eased in over half a second from frame 0
  // (the target's posture, which stands on it already).
  PoseSequence snapped = straight;
  {
    const double dy = out.floor_y - floor_height(straight);
    const int64_t ease = std::max<int64_t>(1, std::lround(0.5 * result.fps));
    for (int64_t t = 1; t < T; ++t) {
      const float d = static_cast<float>(dy * std::min<double>(1.0, double(t) / ease));
      for (int j = 0; j < 17; ++j) snapped.set(t, j, straight.at(t, j) + Eigen::Vector3f(0, d, 0));
    }
    out.floor_shift_m = dy;
  }
  // The picture the target's camera sees, the start posture's own extent included.
  const std::array<float, 17> ratio = image_bone_ratios(target, at);
  Scene scene{target, ratio, corrected_start_alignment(target, at, ratio)};
  const int W = target.width, H = target.height;
  double lx = 1e9, hx = -1e9, ly = 1e9, hy = -1e9;
  for (const Eigen::Vector2d& q : image_joints(target, frame_joints(snapped, 0), ratio, scene.align)) {
    lx = std::min(lx, q.x()), hx = std::max(hx, q.x()), ly = std::min(ly, q.y()), hy = std::max(hy, q.y());
  }
  // Where the start posture itself is beyond the margin (a tight frame), its extent is the bound,
  // with a little slack towards the frame's edge: at the bound exactly, the posture turned to face
  // the plan moves a foot by a px and no plan would be allowed.
  const double slack = 0.02 * std::min(W, H);
  scene.x0 = std::min(o.margin * W, std::max(std::min(lx, 0.0), lx - slack));
  scene.x1 = std::max(W - o.margin * W, std::min(std::max(hx, double(W)), hx + slack));
  scene.y0 = std::min(o.margin * H, std::max(std::min(ly, 0.0), ly - slack));
  scene.y1 = std::max(H - o.margin * H, std::min(std::max(hy, double(H)), hy + slack));
  double nearest = 1e9;
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (int64_t t = 0; t < target.body.frames; ++t) {
    if (!target.body.is_valid(t)) continue;
    nearest = std::min(nearest, scene.depth(target.body.at(t, h36m::kPelvis)));
    const Eigen::Vector2d g = ground(target.body.at(t, h36m::kPelvis));
    lo = lo.cwiseMin(g), hi = hi.cwiseMax(g);
  }
  scene.min_depth = std::min(o.nearest_factor * nearest, scene.depth(snapped.at(0, h36m::kPelvis)));
  out.nearest_depth_m = scene.min_depth;
  out.region = "picture";
  const double edges = target.camera.up_source == "trunk" ? edge_share(target.plate) : 1;
  if (target.camera.up_source == "trunk" && edges < o.plain_edge_share) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "the floor is not measurable in the target, but its backdrop is plain (%.2f %% of "
                  "its pixels on an edge): nothing in the picture shows the floor a walk would contradict", 100 * edges);
    out.note = buf;
  } else if (target.camera.up_source == "trunk") {
    // No floor measured from the feet: where the target person went (±0.25 m) is the floor we trust.
    scene.footprint = true;
    scene.box_lo = lo - Eigen::Vector2d(0.25, 0.25), scene.box_hi = hi + Eigen::Vector2d(0.25, 0.25);
    scene.box_lo = scene.box_lo.cwiseMin(start), scene.box_hi = scene.box_hi.cwiseMax(start);
    out.region = "footprint";
    out.note = "the floor is not measurable in the target (its up axis comes from the trunk, and the scene shows "
               "a floor): the body stays within 0.25 m of where the target person went";
  }
  // The allowed floor region, sampled on a grid around the start, for the debug viewer's plot.
  {
    const std::array<Eigen::Vector3f, 17> j0 = frame_joints(snapped, 0);
    std::vector<Eigen::Vector2d> cells;
    for (double dz = -6; dz <= 6; dz += 0.25)
      for (double dx = -6; dx <= 6; dx += 0.25) {
        std::array<Eigen::Vector3f, 17> j = j0;
        for (Eigen::Vector3f& q : j) q.x() += static_cast<float>(dx), q.z() += static_cast<float>(dz);
        if (scene.sees(j)) cells.push_back(start + Eigen::Vector2d(dx, dz));
      }
    out.region_outline = std::move(cells);
  }

  const double dt = 1 / result.fps, max_turn = o.max_turn_deg_s * M_PI / 180 * dt;
  const int64_t ahead = std::max<int64_t>(1, std::lround(o.lookahead_s * result.fps));
  Eigen::Vector2d pos = start;
  double heading = 0, scale = 1;
  out.placed_path.push_back(pos);
  // Frame t at p leaves the picture no farther than its posture does where the target stood: a
  // posture that does not fit even there (arms raised wide in a tight frame) is not the path's
  // fault, and no turn or shortened stride would be the answer — a lateral raise onto a woman
  // filling a portrait frame was turned 120° away.
  auto fits = [&](int64_t t, const Eigen::Vector2d& p, double h) {
    const double here = scene.overflow(placed(snapped, t, p, h));
    return here == 0 || here <= scene.overflow(placed(snapped, t, start, h)) + 1;
  };
  // Frames the path stays seen for, from frame t on, with this heading and stride scale.
  auto seen_for = [&](int64_t t, const Eigen::Vector2d& from, double h, double s) {
    Eigen::Vector2d p = from;
    for (int64_t k = 1; k <= ahead && t + k < T; ++k) {
      p += s * turn(out.source_path[t + k] - out.source_path[t + k - 1], h);
      if (!fits(t + k, p, h)) return k - 1;
    }
    return ahead;
  };
  // A plan first: the one turn (made at the start, at most max_turn per frame) after which the
  // whole path, at full stride, stays seen longest — a walk across a narrow frame turns into the
  // depth the camera sees, and keeps its stride (and so its behavior) where a late swerve or a
  // shortened stride would not. Ties go to the smallest turn.
  // With face_the_plan the turn is made before the first frame: the body starts facing the way the
  // plan goes (a turn about the vertical is no change of posture, and the behavior encoder reads
  // each window in its own heading), so the first window is walked as the source walked it.
  auto plan_at = [&](double goal, int64_t t) {
    return o.face_the_plan ? goal : std::copysign(std::min(std::abs(goal), max_turn * t), goal);
  };
  double goal = 0;
  {
    int64_t best = -1;
    for (int k = 0; k <= 24; ++k) {
      const double g = (k % 2 ? 1 : -1) * ((k + 1) / 2) * M_PI / 12;  // 0, ±15°, ±30°, ... ±180°
      if (o.face_the_plan && !scene.sees(placed(snapped, 0, start, g))) continue;
      Eigen::Vector2d p = start;
      int64_t seen = 0;
      for (int64_t t = 0; t + 1 < T; ++t, ++seen) {
        const double h = plan_at(g, t + 1);
        p += turn(out.source_path[t + 1] - out.source_path[t], h);
        if (!fits(t + 1, p, h)) break;
      }
      if (seen > best) best = seen, goal = g;
    }
  }
  out.planned_turn_deg = goal * 180 / M_PI;
  if (o.face_the_plan) {
    heading = goal;
    set_frame(out.motion, 0, placed(snapped, 0, start, heading));
    out.max_turn_deg = std::abs(heading) * 180 / M_PI;
  }
  for (int64_t t = 0; t + 1 < T; ++t) {
    // Follow the plan while the path ahead stays seen; else turn the way that keeps it longer.
    const double wanted = plan_at(goal, t + 1);
    double best_h = heading + std::clamp(wanted - heading, -max_turn, max_turn);
    int64_t best = seen_for(t, pos, best_h, scale);
    if (best < std::min(ahead, T - 1 - t))
      for (double h : {heading + max_turn, heading - max_turn}) {
        const int64_t n = seen_for(t, pos, h, scale);
        if (n > best) best = n, best_h = h;
      }
    heading = best_h;
    // The next step itself leaves the picture: shorten the stride (down to stepping in place).
    const Eigen::Vector2d v = turn(out.source_path[t + 1] - out.source_path[t], heading);
    double s = std::min(1.0, scale + 0.05);  // a shortened stride recovers slowly
    while (s > 0 && !fits(t + 1, pos + s * v, heading)) s = std::max(0.0, s - 0.25);
    scale = s;
    pos += s * v;
    out.scale = std::min(out.scale, s);
    out.max_turn_deg = std::max(out.max_turn_deg, std::abs(heading) * 180 / M_PI);
    out.steered_frames += std::abs(heading - plan_at(goal, t + 1)) > 1e-9;
    set_frame(out.motion, t + 1, placed(snapped, t + 1, pos, heading));
    out.placed_path.push_back(pos);
  }
  out.feet_before = foot_stats(out.motion, out.floor_y, o);
  if (o.plant_feet) {
    PoseSequence planted = out.motion;
    plant(planted, out.floor_y, o);
    // The correction must not carry the body out of the picture: frames it would are left as placed.
    for (int64_t t = 1; t < T; ++t)
      if (!scene.sees(frame_joints(planted, t)) && scene.sees(frame_joints(out.motion, t)))
        for (int j = 0; j < 17; ++j) planted.set(t, j, out.motion.at(t, j));
    out.motion = std::move(planted);
    for (int64_t t = 0; t < T; ++t) out.placed_path[t] = ground(out.motion.at(t, h36m::kPelvis));
  }
  out.feet_after = foot_stats(out.motion, out.floor_y, o);
  return out;
}

}  // namespace reenact::pipeline
