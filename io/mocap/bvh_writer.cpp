#include "io/mocap/bvh_writer.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>

#include "io/atomic_file.h"
#include "io/core/error.h"

namespace reenact::io {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
namespace j = h36m;

// How a BVH joint gets its world rotation from the positions.
enum class Solve {
  kFrame,      // from a primary bone (exact) and a secondary direction (the twist)
  kTransport,  // the smallest rotation that turns its one bone from where the parent carries it
  kHold,       // the parent's (a leaf: nothing beyond it is measured)
};

struct RigJoint {
  std::string name;
  int parent;  // index into the rig, -1 for the root
  int body;    // H36M joint at this joint's origin
  int child;   // H36M joint its bone points to (-1 for leaves)
  Solve solve;
};

// Depth first, parents before children; links share their parent's body joint.
const std::vector<RigJoint>& rig() {
  static const std::vector<RigJoint> kRig = {
      {"pelvis", -1, j::kPelvis, j::kSpine, Solve::kFrame},              // 0
      {"r_hip_link", 0, j::kPelvis, j::kRHip, Solve::kTransport},        // 1
      {"r_hip", 1, j::kRHip, j::kRKnee, Solve::kTransport},              // 2
      {"r_knee", 2, j::kRKnee, j::kRAnkle, Solve::kTransport},           // 3
      {"r_ankle", 3, j::kRAnkle, -1, Solve::kHold},                      // 4
      {"l_hip_link", 0, j::kPelvis, j::kLHip, Solve::kTransport},        // 5
      {"l_hip", 5, j::kLHip, j::kLKnee, Solve::kTransport},              // 6
      {"l_knee", 6, j::kLKnee, j::kLAnkle, Solve::kTransport},           // 7
      {"l_ankle", 7, j::kLAnkle, -1, Solve::kHold},                      // 8
      {"spine", 0, j::kSpine, j::kThorax, Solve::kTransport},            // 9
      {"thorax", 9, j::kThorax, j::kNeckNose, Solve::kFrame},            // 10
      {"neck_nose", 10, j::kNeckNose, j::kHeadTop, Solve::kTransport},   // 11
      {"head_top", 11, j::kHeadTop, -1, Solve::kHold},                   // 12
      {"l_clavicle", 10, j::kThorax, j::kLShoulder, Solve::kTransport},  // 13
      {"l_shoulder", 13, j::kLShoulder, j::kLElbow, Solve::kTransport},  // 14
      {"l_elbow", 14, j::kLElbow, j::kLWrist, Solve::kTransport},        // 15
      {"l_wrist", 15, j::kLWrist, -1, Solve::kHold},                     // 16
      {"r_clavicle", 10, j::kThorax, j::kRShoulder, Solve::kTransport},  // 17
      {"r_shoulder", 17, j::kRShoulder, j::kRElbow, Solve::kTransport},  // 18
      {"r_elbow", 18, j::kRElbow, j::kRWrist, Solve::kTransport},        // 19
      {"r_wrist", 19, j::kRWrist, -1, Solve::kHold},                     // 20
  };
  return kRig;
}

// Rest direction (T-pose, y up, facing +z, left +x) of the bone from an H36M joint's parent to it.
Vector3d rest_direction(int body_joint) {
  switch (body_joint) {
    case j::kRHip: case j::kRShoulder: case j::kRElbow: case j::kRWrist: return -Vector3d::UnitX();
    case j::kLHip: case j::kLShoulder: case j::kLElbow: case j::kLWrist: return Vector3d::UnitX();
    case j::kRKnee: case j::kRAnkle: case j::kLKnee: case j::kLAnkle: return -Vector3d::UnitY();
    default: return Vector3d::UnitY();  // spine, thorax, neck, head top
  }
}

// The secondary direction of a kFrame joint: the hip line for the pelvis, the shoulder line for the thorax.
Vector3d secondary(const std::vector<Vector3d>& p, int body_joint) {
  return body_joint == j::kPelvis ? Vector3d(p[j::kLHip] - p[j::kRHip])
                                  : Vector3d(p[j::kLShoulder] - p[j::kRShoulder]);
}

// Rotation whose columns map (b1, b2) rest axes to (a1, a2) with a1 exact, a2 orthogonalised.
// Returns false when the secondary is (nearly) parallel to the primary.
bool frame_rotation(const Vector3d& primary, const Vector3d& second, const Vector3d& rest1, const Vector3d& rest2,
                    Matrix3d* out) {
  const Vector3d a1 = primary.normalized();
  Vector3d a2 = second - second.dot(a1) * a1;
  if (a2.norm() < 1e-6 * std::max(1.0, second.norm())) return false;
  a2.normalize();
  Matrix3d a, b;
  a << a1, a2, a1.cross(a2);
  b << rest1, rest2, rest1.cross(rest2);
  *out = a * b.transpose();
  return true;
}

// Smallest rotation taking unit vector u to unit vector v; `fallback_axis` when they are opposite.
Matrix3d min_rotation(const Vector3d& u, const Vector3d& v, const Vector3d& fallback_axis) {
  const double c = std::clamp(u.dot(v), -1.0, 1.0);
  Vector3d axis = u.cross(v);
  const double s = axis.norm();
  if (s < 1e-9) {
    if (c > 0) return Matrix3d::Identity();
    Vector3d a = fallback_axis - fallback_axis.dot(u) * u;
    if (a.norm() < 1e-9) a = u.unitOrthogonal();
    return Eigen::AngleAxisd(M_PI, a.normalized()).toRotationMatrix();
  }
  return Eigen::AngleAxisd(std::atan2(s, c), axis / s).toRotationMatrix();
}

// Axis indices of a rotation order ("ZXY" -> {2, 0, 1}); Error(kConfig) otherwise.
std::array<int, 3> order_axes(const std::string& order) {
  std::array<int, 3> axes{};
  bool ok = order.size() == 3;
  for (size_t k = 0; ok && k < 3; ++k) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(order[k])));
    axes[k] = c == 'X' ? 0 : c == 'Y' ? 1 : c == 'Z' ? 2 : -1;
    ok = axes[k] >= 0;
  }
  ok = ok && axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2];
  if (!ok)
    throw Error(ErrorCode::kConfig, "rotation order '" + order + "': use one of XYZ, XZY, YXZ, YZX, ZXY, ZYX");
  return axes;
}

Matrix3d compose(const std::array<int, 3>& axes, const Vector3d& angles) {
  Matrix3d r = Matrix3d::Identity();
  for (int k = 0; k < 3; ++k) r = r * Eigen::AngleAxisd(angles[k], Vector3d::Unit(axes[k])).toRotationMatrix();
  return r;
}

double wrap_near(double angle, double reference) {
  return angle - 2 * M_PI * std::round((angle - reference) / (2 * M_PI));
}

// Euler angles of r in the given order, of the two equivalent solutions the one nearest to `previous`
// (each angle unwrapped by whole turns), so channels never jump by 180 or 360 degrees.
Vector3d euler_near(const Matrix3d& r, const std::array<int, 3>& axes, const Vector3d& previous) {
  const Vector3d e = r.eulerAngles(axes[0], axes[1], axes[2]);
  std::vector<Vector3d> candidates = {e};
  for (double s0 : {1.0, -1.0})
    for (double s1 : {1.0, -1.0}) {
      const Vector3d alt(e[0] + s0 * M_PI, s1 * M_PI - e[1], e[2] + s0 * M_PI);
      if ((compose(axes, alt) - r).norm() < 1e-6) candidates.push_back(alt);
    }
  Vector3d best = e;
  double best_d = 1e300;
  for (Vector3d c : candidates) {
    for (int k = 0; k < 3; ++k) c[k] = wrap_near(c[k], previous[k]);
    const double d = (c - previous).squaredNorm();
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

}  // namespace

void BvhWriteOptions::validate() const {
  if (unit != "cm" && unit != "m") throw Error(ErrorCode::kConfig, "BVH unit '" + unit + "': use cm or m");
  if (up != "y" && up != "z") throw Error(ErrorCode::kConfig, "BVH up axis '" + up + "': use y or z");
  order_axes(rotation_order);
}

PoseSequence bvh_normalized(const PoseSequence& body, BvhWriteReport* report) {
  if (body.skeleton != Skeleton::h36m17())
    throw Error(ErrorCode::kInput, "'" + body.source + "': BVH export needs the 17-joint H36M body, got '" +
                                       body.skeleton.name() + "' (" + std::to_string(body.joints()) + " joints)");
  body.validate(body.source);
  std::vector<int64_t> valid;
  for (int64_t t = 0; t < body.frames; ++t)
    if (body.is_valid(t)) valid.push_back(t);
  if (valid.empty())
    throw Error(ErrorCode::kInput, "'" + body.source + "': no frame has a pose; nothing to export");
  BvhWriteReport r;
  r.frames = body.frames;
  PoseSequence out = body;
  out.valid.clear();
  // Fill invalid frames: linear between the valid frames around them, the nearest held at the ends.
  size_t next = 0;
  for (int64_t t = 0; t < body.frames; ++t) {
    while (next < valid.size() && valid[next] < t) ++next;
    if (next < valid.size() && valid[next] == t) continue;
    const bool has_before = next > 0, has_after = next < valid.size();
    for (int k = 0; k < h36m::kCount; ++k) {
      if (has_before && has_after) {
        const int64_t a = valid[next - 1], b = valid[next];
        const float w = static_cast<float>(t - a) / static_cast<float>(b - a);
        out.set(t, k, (1 - w) * body.at(a, k) + w * body.at(b, k));
      } else {
        out.set(t, k, body.at(has_before ? valid[next - 1] : valid[next], k));
      }
    }
    (has_before && has_after ? r.interpolated : r.held) += 1;
  }
  // Median length of every bone over the valid frames; positions rebuilt from the pelvis out.
  const auto bones = Skeleton::h36m17().bones();
  const std::vector<float> lengths = bone_lengths(body);
  std::vector<float> median(h36m::kCount, 0.f);
  for (size_t b = 0; b < bones.size(); ++b) {
    std::vector<float> l;
    for (int64_t t : valid) l.push_back(lengths[t * bones.size() + b]);
    std::nth_element(l.begin(), l.begin() + l.size() / 2, l.end());
    median[bones[b].second] = std::max(l[l.size() / 2], 1e-3f);  // a joint never seen apart: 1 mm
  }
  std::vector<Eigen::Vector3f> last_dir(h36m::kCount);
  for (int k = 0; k < h36m::kCount; ++k) last_dir[k] = rest_direction(k).cast<float>();
  PoseSequence filled = out;
  for (int64_t t = 0; t < out.frames; ++t)
    for (const auto& [parent, child] : bones) {
      Eigen::Vector3f d = filled.at(t, child) - filled.at(t, parent);
      if (d.norm() > 1e-6f) last_dir[child] = d.normalized();  // a zero-length bone keeps its last direction
      out.set(t, child, out.at(t, parent) + median[child] * last_dir[child]);
    }
  if (report) *report = r;
  return out;
}

BvhWriteReport write_bvh(const PoseSequence& body, const std::string& path, const BvhWriteOptions& options) {
  options.validate();
  BvhWriteReport report;
  const PoseSequence seq = bvh_normalized(body, &report);
  const std::array<int, 3> axes = order_axes(options.rotation_order);
  const double unit = options.unit == "cm" ? 100.0 : 1.0;
  // File axes from reenact's (y up): z up turns +90 degrees about x, so y -> z and forward +z -> -y.
  const Matrix3d to_file = options.up == "z" ? Matrix3d(Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitX()))
                                             : Matrix3d::Identity();
  const std::vector<RigJoint>& joints = rig();
  const int n = static_cast<int>(joints.size());

  // Offsets: rest direction times the median length (all frames have it after normalisation).
  std::vector<Vector3d> offset(n, Vector3d::Zero()), rest_bone(n, Vector3d::Zero());
  std::vector<double> bone_length(n, 0);
  for (int i = 0; i < n; ++i) {
    const RigJoint& rj = joints[i];
    if (rj.child >= 0) {
      rest_bone[i] = to_file * rest_direction(rj.child);
      bone_length[i] = (seq.at(0, rj.child) - seq.at(0, rj.body)).cast<double>().norm();
    }
    if (rj.parent >= 0 && rj.body != joints[rj.parent].body)
      offset[i] = rest_bone[rj.parent] * bone_length[rj.parent];
  }
  // End Sites: a foot forward of the ankle, a hand beyond the wrist, a crown above the head top.
  auto end_site = [&](int i) -> Vector3d {
    const int b = joints[i].body;
    const double parent_length = bone_length[joints[i].parent];
    if (b == j::kLAnkle || b == j::kRAnkle) return to_file * Vector3d(0, 0, 0.5 * parent_length);
    return rest_bone[joints[i].parent] * (b == j::kHeadTop ? 0.25 : 0.4) * parent_length;
  };

  std::string text = "HIERARCHY\n";
  std::vector<int> depth(n, 0);
  for (int i = 0; i < n; ++i) {
    const RigJoint& rj = joints[i];
    depth[i] = rj.parent < 0 ? 0 : depth[rj.parent] + 1;
    const std::string pad(2 * depth[i], ' ');
    const Vector3d o = offset[i] * unit;
    text += fmt::format("{}{} {}\n{}{{\n{}  OFFSET {:.6f} {:.6f} {:.6f}\n", pad, rj.parent < 0 ? "ROOT" : "JOINT",
                        rj.name, pad, pad, o.x(), o.y(), o.z());
    std::string channels;
    for (int a : axes) channels += fmt::format(" {}rotation", "XYZ"[a]);
    text += rj.parent < 0 ? fmt::format("{}  CHANNELS 6 Xposition Yposition Zposition{}\n", pad, channels)
                          : fmt::format("{}  CHANNELS 3{}\n", pad, channels);
    if (rj.child < 0) {
      const Vector3d e = end_site(i) * unit;
      text += fmt::format("{}  End Site\n{}  {{\n{}    OFFSET {:.6f} {:.6f} {:.6f}\n{}  }}\n", pad, pad, pad, e.x(), e.y(),
                          e.z(), pad);
    }
    // Close this joint and every ancestor whose last child it ends.
    const int next_depth = i + 1 < n ? depth[joints[i + 1].parent] + 1 : 0;
    for (int d = depth[i]; d >= next_depth; --d) text += std::string(2 * d, ' ') + "}\n";
  }
  text += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.8f}\n", seq.frames, 1.0 / seq.fps);

  std::vector<Matrix3d> world(n), previous_world(n);
  std::vector<Vector3d> previous_euler(n, Vector3d::Zero()), previous_secondary(n, Vector3d::Zero());
  std::vector<Vector3d> p(h36m::kCount);
  for (int64_t t = 0; t < seq.frames; ++t) {
    for (int k = 0; k < h36m::kCount; ++k) p[k] = to_file * seq.at(t, k).cast<double>();
    std::string line = fmt::format("{:.6f} {:.6f} {:.6f}", p[j::kPelvis].x() * unit, p[j::kPelvis].y() * unit,
                                   p[j::kPelvis].z() * unit);
    for (int i = 0; i < n; ++i) {
      const RigJoint& rj = joints[i];
      const Matrix3d parent_world = rj.parent < 0 ? Matrix3d::Identity() : world[rj.parent];
      if (rj.solve == Solve::kHold) {
        world[i] = parent_world;
      } else {
        const Vector3d bone = (p[rj.child] - p[rj.body]).normalized();
        if (rj.solve == Solve::kFrame) {
          Vector3d second = secondary(p, rj.body);
          // A degenerate hip/shoulder line (both at one point, or along the spine) keeps the last one.
          if (!frame_rotation(bone, second, rest_bone[i], to_file * Vector3d::UnitX(), &world[i]) &&
              !(t > 0 && frame_rotation(bone, previous_secondary[i], rest_bone[i], to_file * Vector3d::UnitX(),
                                        &world[i])))
            world[i] = min_rotation(rest_bone[i], bone, to_file * Vector3d::UnitX());
          previous_secondary[i] = world[i] * (to_file * Vector3d::UnitX());
        } else {
          const Vector3d carried = parent_world * rest_bone[i];
          // Opposite directions: turn about the axis of the last frame's turn, else any perpendicular.
          const Vector3d fallback = t > 0 ? Vector3d(previous_world[i].col(0)) : Vector3d::UnitZ();
          world[i] = min_rotation(carried, bone, fallback) * parent_world;
        }
      }
      if (t > 0) {
        const double step = Eigen::AngleAxisd(world[i] * previous_world[i].transpose()).angle() * 180.0 / M_PI;
        report.max_step_deg = std::max(report.max_step_deg, step);
      }
      const Matrix3d local = parent_world.transpose() * world[i];
      previous_euler[i] = euler_near(local, axes, t > 0 ? previous_euler[i] : Vector3d::Zero());
      const Vector3d deg = previous_euler[i] * (180.0 / M_PI);
      line += fmt::format(" {:.6f} {:.6f} {:.6f}", deg.x(), deg.y(), deg.z());
    }
    previous_world = world;
    text += line + "\n";
  }
  io::write_atomically(path, [&](const std::string& part) {
    std::ofstream out(part, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw Error(ErrorCode::kOutput, "cannot write '" + part + "'");
  });
  return report;
}

}  // namespace reenact::io
