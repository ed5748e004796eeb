#include "io/mocap/asf_amc.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "io/mocap/detail/asf_parser.h"
#include "io/core/error.h"

namespace reenact::io {
namespace {

using io::detail::Asf;
using io::detail::axis_of;
using io::detail::axis_rotation;
using io::detail::Bone;
using io::detail::Channel;
using io::detail::fail;
using io::detail::is_rotation;
using io::detail::kDegToRad;
using io::detail::Line;
using io::detail::read_lines;
using io::detail::to_number;

constexpr double kInchM = 0.0254;

// AMC values: [frames][dofs of all bones, bone by bone in ASF order], as in the file's units.
struct Amc {
  std::vector<double> values;
  std::vector<int> offset;  // per bone, into a frame's values
  int per_frame = 0;
  int64_t frames = 0;
  double angle_to_rad = kDegToRad;
};

void check_frame_complete(const Asf& asf, const std::vector<char>& seen, int64_t frame, int line,
                          const std::string& path) {
  std::string missing;
  for (size_t b = 0; b < asf.bones.size(); ++b)
    if (!seen[b] && !asf.bones[b].dofs.empty()) missing += (missing.empty() ? "'" : ", '") + asf.bones[b].name + "'";
  if (!missing.empty())
    fail(path, line, "frame " + std::to_string(frame) + " lacks bone(s) " + missing + " (truncated file?)");
}

void read_bone_line(const Asf& asf, const Line& l, Amc& amc, std::vector<char>& seen, const std::string& path) {
  auto it = asf.index.find(l.tokens[0]);
  if (it == asf.index.end()) fail(path, l.number, "unknown bone '" + l.tokens[0] + "' (not in the ASF)");
  const Bone& b = asf.bones[it->second];
  if (seen[it->second]) fail(path, l.number, "bone '" + b.name + "' appears twice in one frame");
  seen[it->second] = 1;
  const size_t got = l.tokens.size() - 1;
  if (got != b.dofs.size())
    fail(path, l.number,
         "bone '" + b.name + "' has " + std::to_string(got) + " values, the ASF declares " +
             std::to_string(b.dofs.size()) + " DOFs");
  double* out = amc.values.data() + (amc.frames - 1) * amc.per_frame + amc.offset[it->second];
  for (size_t k = 0; k < got; ++k) out[k] = to_number(l.tokens[k + 1], path, l.number, "value of '" + b.name + "'");
}

Amc read_amc(const Asf& asf, const std::string& path) {
  const std::vector<Line> lines = read_lines(path, "AMC motion");
  Amc amc;
  amc.angle_to_rad = asf.angle_to_rad;
  for (const Bone& b : asf.bones) amc.offset.push_back(amc.per_frame), amc.per_frame += static_cast<int>(b.dofs.size());
  std::vector<char> seen(asf.bones.size(), 0);
  int64_t index = 0;
  int frame_line = 0;
  for (const Line& l : lines) {
    const std::string& first = l.tokens[0];
    if (first[0] == ':') {
      if (amc.frames > 0) fail(path, l.number, "header keyword '" + first + "' inside the motion");
      if (first == ":DEGREES") amc.angle_to_rad = kDegToRad;
      if (first == ":RADIANS") amc.angle_to_rad = 1.0;
      continue;  // :FULLY-SPECIFIED and others change nothing for us
    }
    if (l.tokens.size() == 1 && first.find_first_not_of("0123456789") == std::string::npos) {
      const int64_t next = std::stoll(first.substr(0, 18));
      if (amc.frames > 0) {
        check_frame_complete(asf, seen, index, frame_line, path);
        if (next != index + 1)
          fail(path, l.number, "frame number " + first + " follows " + std::to_string(index) + " (expected +1)");
      }
      index = next, frame_line = l.number, ++amc.frames;
      std::fill(seen.begin(), seen.end(), 0);
      amc.values.resize(amc.frames * amc.per_frame, 0.0);
      continue;
    }
    if (amc.frames == 0) fail(path, l.number, "'" + first + "' before the first frame number");
    read_bone_line(asf, l, amc, seen, path);
  }
  if (amc.frames == 0) throw Error(ErrorCode::kInput, "AMC motion '" + path + "' has no frames");
  check_frame_complete(asf, seen, index, frame_line, path);
  return amc;
}

// One frame of forward kinematics: global rotation and end point of every bone (index = ASF order).
void pose_frame(const Asf& asf, const Amc& amc, const double* v, double to_m, std::vector<Eigen::Matrix3d>& rot,
                std::vector<Eigen::Vector3d>& end) {
  for (int b : asf.order) {
    const Bone& bone = asf.bones[b];
    Eigen::Matrix3d motion = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    const double* x = v + amc.offset[b];
    for (size_t k = 0; k < bone.dofs.size(); ++k) {
      const Channel c = bone.dofs[k];
      if (is_rotation(c)) motion = axis_rotation(axis_of(c), x[k] * amc.angle_to_rad) * motion;
      else translation[axis_of(c)] = x[k] * to_m;
    }
    const Eigen::Matrix3d local = bone.axis * motion * bone.axis.transpose();  // L = C·M·C⁻¹
    if (bone.parent < 0) {
      rot[b] = local, end[b] = translation;
    } else {
      rot[b] = rot[bone.parent] * local;
      end[b] = end[bone.parent] + rot[b] * bone.direction * (bone.length * to_m);
    }
  }
}

}  // namespace

PoseSequence read_asf_amc(const std::string& asf_path, const std::string& amc_path, double fps) {
  if (!(fps > 0) || !std::isfinite(fps))
    throw Error(ErrorCode::kInput, "'" + amc_path + "': frame rate " + std::to_string(fps) + " must be positive");
  const Asf asf = io::detail::parse_asf(asf_path);
  const Amc amc = read_amc(asf, amc_path);
  const double to_m = kInchM / asf.length_unit;

  std::vector<std::string> names;
  std::vector<int> parents, joint_of(asf.bones.size(), -1);
  for (int b : asf.order) {
    joint_of[b] = static_cast<int>(names.size());
    names.push_back(asf.bones[b].name);
    parents.push_back(asf.bones[b].parent < 0 ? -1 : joint_of[asf.bones[b].parent]);
  }
  PoseSequence seq(Skeleton("cmu_asf", names, parents), fps, amc.frames);
  seq.format = "asf/amc";
  seq.source = amc_path;
  seq.subject = std::filesystem::path(asf_path).stem().string();
  std::vector<Eigen::Matrix3d> rot(asf.bones.size());
  std::vector<Eigen::Vector3d> end(asf.bones.size());
  for (int64_t t = 0; t < amc.frames; ++t) {
    pose_frame(asf, amc, amc.values.data() + t * amc.per_frame, to_m, rot, end);
    for (size_t b = 0; b < asf.bones.size(); ++b) seq.set(t, joint_of[b], end[b].cast<float>());
  }
  seq.validate(amc_path);
  return seq;
}

RigMapping cmu_asf_mapping() {
  RigMapping m;
  m.name = "cmu_asf";
  auto one = [](const char* j) { return JointRecipe{{{j, 1.0f}}}; };
  m.joints = {
      {{{"lhipjoint", 0.5f}, {"rhipjoint", 0.5f}}},  // pelvis: hip centres' midpoint, not "root"
      one("rhipjoint"), one("rfemur"), one("rtibia"), one("lhipjoint"), one("lfemur"), one("ltibia"),
      {{{"lhipjoint", 0.25f}, {"rhipjoint", 0.25f}, {"lclavicle", 0.25f}, {"rclavicle", 0.25f}}},  // spine
      {{{"lclavicle", 0.5f}, {"rclavicle", 0.5f}}},  // thorax: where the upper arms start
      one("upperneck"), one("head"),  // skull base; the head bone's end, as for CMU in BVH
      one("lclavicle"), one("lhumerus"), one("lradius"), one("rclavicle"), one("rhumerus"), one("rradius"),
  };
  return m;
}

}  // namespace reenact::io
