#include "io/mocap/deepmimic.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "io/core/error.h"

namespace reenact::io {
namespace {

using nlohmann::json;

enum class JointType { kRoot, kSpherical, kRevolute, kFixed };

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent = -1;
  Eigen::Isometry3d attach = Eigen::Isometry3d::Identity();  // child → parent frame at zero pose
  int offset = 0;                                            // of its values in a frame, after the duration
};

struct Site {
  std::string name;
  int joint = 0;
  Eigen::Vector3d point;  // in the joint's frame, metres
};

struct Character {
  std::string path;
  std::vector<Joint> joints;
  std::vector<Site> sites;
  int values = 0;  // per frame, without the duration
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(ErrorCode::kInput, "'" + path + "': " + what);
}

json read_json(const std::string& path, const std::string& kind) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ErrorCode::kInput, "cannot open " + kind + " '" + path + "': no such file");
  if (std::filesystem::is_directory(path, ec))
    throw Error(ErrorCode::kInput, "cannot read " + kind + " '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, "cannot read " + kind + " '" + path + "'");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {  // names line and column, e.g. a truncated file's end
    throw Error(ErrorCode::kInput, kind + " '" + path + "' is not valid JSON: " + e.what());
  }
}

// A numeric field; absent → fallback (DeepMimic's own default) or an error when there is none.
double number(const json& obj, const char* key, const std::string& path, const std::string& who,
              const double* fallback = nullptr) {
  if (!obj.contains(key)) {
    if (fallback) return *fallback;
    fail(path, who + " lacks \"" + key + "\"");
  }
  const json& v = obj[key];
  if (!v.is_number()) fail(path, who + ": \"" + key + "\" is " + v.dump() + ", not a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(path, who + ": \"" + key + "\" is not finite");
  return x;
}

// T(Attach X/Y/Z) · R(AttachTheta): DeepMimic's BuildAttachTrans; its Euler matrix is Rz·Ry·Rx.
Eigen::Isometry3d attach_transform(const json& obj, const std::string& path, const std::string& who) {
  static const double kZero = 0.0;
  auto get = [&](const char* key) { return number(obj, key, path, who, &kZero); };
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  a.translate(Eigen::Vector3d(get("AttachX"), get("AttachY"), get("AttachZ")));
  a.rotate(Eigen::AngleAxisd(get("AttachThetaZ"), Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(get("AttachThetaY"), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(get("AttachThetaX"), Eigen::Vector3d::UnitX()));
  return a;
}

Joint parse_joint(const json& obj, int j, const std::string& path) {
  std::string who = "joint " + std::to_string(j);
  if (!obj.is_object()) fail(path, who + " is not an object");
  if (!obj.contains("Name") || !obj["Name"].is_string()) fail(path, who + " has no \"Name\"");
  Joint joint;
  joint.name = obj["Name"].get<std::string>();
  who += " ('" + joint.name + "')";
  if (obj.contains("ID") && number(obj, "ID", path, who) != j)
    fail(path, who + ": \"ID\" must equal its place in \"Joints\" (DeepMimic indexes joints by position)");
  const double parent = number(obj, "Parent", path, who);
  joint.parent = static_cast<int>(parent);
  if (joint.parent != parent || (j == 0) != (joint.parent == -1) || joint.parent >= j || joint.parent < -1)
    fail(path, who + ": parent " + obj["Parent"].dump() + " (joint 0 alone must have -1, others an earlier joint)");
  const std::string type = obj.contains("Type") && obj["Type"].is_string() ? obj["Type"].get<std::string>() : "";
  if (j == 0)
    joint.type = JointType::kRoot;  // the root has 7 values whatever its type says
  else if (type == "spherical")
    joint.type = JointType::kSpherical;
  else if (type == "revolute")
    joint.type = JointType::kRevolute;
  else if (type == "fixed")
    joint.type = JointType::kFixed;
  else
    fail(path, who + ": unsupported joint type '" + type + "' (expected spherical, revolute or fixed)");
  joint.attach = attach_transform(obj, path, who);
  if (j == 0) joint.attach.translation().setZero();  // DeepMimic zeroes the root's attach point
  return joint;
}

// The end point of a body along a direction of its own frame, in its joint's frame. Only the
// shapes whose extents are plain (sphere, box, capsule along y) are used.
bool body_point(const json& body, const std::string& path, const std::string& who, const Eigen::Vector3d& dir,
                Eigen::Vector3d& out) {
  if (!body.is_object() || !body.contains("Shape") || !body["Shape"].is_string()) return false;
  const std::string shape = body["Shape"].get<std::string>();
  const Eigen::Vector3d size(number(body, "Param0", path, who), number(body, "Param1", path, who),
                             number(body, "Param2", path, who));
  Eigen::Vector3d local;
  if (shape == "sphere")
    local = dir * (0.5 * size[0]);
  else if (shape == "box")
    local = 0.5 * size.cwiseProduct(dir);
  else if (shape == "capsule" && dir == Eigen::Vector3d::UnitY())
    local = dir * (0.5 * size[1] + 0.5 * size[0]);
  else
    return false;
  out = attach_transform(body, path, who) * local;
  return true;
}

void add_sites(const json& root, Character& c) {
  if (!root.contains("BodyDefs") || !root["BodyDefs"].is_array()) return;
  const json& bodies = root["BodyDefs"];
  auto body_of = [&](const std::string& joint, int& j) -> const json* {
    for (j = 0; j < static_cast<int>(c.joints.size()); ++j)
      if (c.joints[j].name == joint) return j < static_cast<int>(bodies.size()) ? &bodies[j] : nullptr;
    return nullptr;
  };
  int j = 0;
  Eigen::Vector3d p;
  if (const json* head = body_of("neck", j);
      head && body_point(*head, c.path, "body 'neck'", Eigen::Vector3d::UnitY(), p))
    c.sites.push_back({"head_top", j, p});
  for (const char* side : {"right", "left"}) {
    const std::string ankle = std::string(side) + "_ankle";
    const json* foot = body_of(ankle, j);
    if (!foot || !foot->is_object() || !foot->contains("Shape") || (*foot)["Shape"] != "box") continue;
    const double ahead = number(*foot, "AttachX", c.path, "body '" + ankle + "'");  // box centre, toes' way
    if (ahead == 0.0) continue;
    if (body_point(*foot, c.path, "body '" + ankle + "'", Eigen::Vector3d(ahead > 0 ? 1 : -1, -1, 0), p))
      c.sites.push_back({std::string(side) + "_toe", j, p});
  }
}

Character read_character(const std::string& path) {
  const json root = read_json(path, "DeepMimic character");
  if (!root.is_object() || !root.contains("Skeleton") || !root["Skeleton"].is_object() ||
      !root["Skeleton"].contains("Joints") || !root["Skeleton"]["Joints"].is_array() ||
      root["Skeleton"]["Joints"].empty())
    fail(path, "no \"Skeleton\": {\"Joints\": [...]} (is this a DeepMimic character file?)");
  Character c;
  c.path = path;
  const json& joints = root["Skeleton"]["Joints"];
  for (int j = 0; j < static_cast<int>(joints.size()); ++j) {
    Joint joint = parse_joint(joints[j], j, path);
    for (const Joint& other : c.joints)
      if (other.name == joint.name) fail(path, "joint name '" + joint.name + "' appears twice");
    joint.offset = c.values;
    c.values += joint.type == JointType::kRoot        ? 7
                : joint.type == JointType::kSpherical ? 4
                : joint.type == JointType::kRevolute  ? 1
                                                      : 0;
    c.joints.push_back(std::move(joint));
  }
  add_sites(root, c);
  return c;
}

// Keyframes [frames][values] and durations, checked and with unit quaternions.
struct Keyframes {
  std::vector<double> values;
  std::vector<double> durations;
  int64_t count = 0;
};

void normalise_quaternion(double* q, const std::string& path, int64_t f, const std::string& joint) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (n < 1e-6) fail(path, "frame " + std::to_string(f) + ": quaternion of joint '" + joint + "' has zero length");
  for (int k = 0; k < 4; ++k) q[k] /= n;
}

Keyframes read_keyframes(const std::string& path, const Character& c) {
  const json root = read_json(path, "DeepMimic motion");
  if (!root.is_object() || !root.contains("Frames") || !root["Frames"].is_array())
    fail(path, "no \"Frames\" array (is this a DeepMimic motion file?)");
  const json& frames = root["Frames"];
  if (frames.empty()) fail(path, "\"Frames\" is empty: no motion");
  Keyframes k;
  k.count = static_cast<int64_t>(frames.size());
  k.values.reserve(k.count * c.values);
  for (int64_t f = 0; f < k.count; ++f) {
    const json& frame = frames[f];
    const std::string at = "frame " + std::to_string(f) + " of " + std::to_string(k.count);
    if (!frame.is_array() || static_cast<int>(frame.size()) != 1 + c.values)
      fail(path, at + " has " + (frame.is_array() ? std::to_string(frame.size()) : "no") + " values; character '" +
                     c.path + "' needs " + std::to_string(1 + c.values) + " (duration + " + std::to_string(c.values) +
                     ")");
    for (int v = 0; v <= c.values; ++v) {
      if (!frame[v].is_number())
        fail(path, at + ", value " + std::to_string(v) + ": " + frame[v].dump() + " is not a number");
      const double x = frame[v].get<double>();
      if (!std::isfinite(x)) fail(path, at + ", value " + std::to_string(v) + " is not finite");
      (v == 0 ? k.durations : k.values).push_back(x);
    }
    double* pose = k.values.data() + f * c.values;
    for (const Joint& j : c.joints)
      if (j.type == JointType::kRoot || j.type == JointType::kSpherical)
        normalise_quaternion(pose + j.offset + (j.type == JointType::kRoot ? 3 : 0), path, f, j.name);
  }
  return k;
}

// How many output frames each keyframe spans (see the header), and the frame rate.
std::vector<int> frame_steps(const Keyframes& k, const std::string& path, double& fps) {
  for (int64_t f = 0; f < k.count; ++f)
    if (k.durations[f] < 0) fail(path, "frame " + std::to_string(f) + " has a negative duration");
  // The most common duration (in microseconds; ties: the shorter) is the frame time.
  std::map<long long, int> count;
  for (int64_t f = 0; f < std::max<int64_t>(1, k.count - 1); ++f) ++count[std::llround(k.durations[f] * 1e6)];
  const auto mode = std::max_element(count.begin(), count.end(), [](auto& a, auto& b) { return a.second < b.second; });
  const double base = mode->first * 1e-6;
  if (!(base > 0)) fail(path, "frame durations give no frame rate (most frames last " + std::to_string(base) + " s)");
  fps = 1.0 / base;
  if (std::abs(fps - std::round(fps)) <= 1e-3 * fps) fps = std::round(fps);
  std::vector<int> steps(k.count, 1);
  for (int64_t f = 0; f + 1 < k.count; ++f) {
    const double ratio = k.durations[f] / base;
    const long n = std::lround(ratio);
    if (n < 1 || n > 10 || std::abs(ratio - n) > 0.1)
      fail(path, "frame " + std::to_string(f) + " lasts " + std::to_string(k.durations[f]) +
                     " s, not a whole number (1-10) of the clip's frame time " + std::to_string(base) + " s");
    steps[f] = static_cast<int>(n);
  }
  return steps;
}

// The pose a fraction w of the way from keyframe a to b.
void blend(const Character& c, const double* a, const double* b, double w, double* out) {
  for (int v = 0; v < c.values; ++v) out[v] = (1 - w) * a[v] + w * b[v];
  for (const Joint& j : c.joints) {
    if (j.type != JointType::kRoot && j.type != JointType::kSpherical) continue;
    const int q = j.offset + (j.type == JointType::kRoot ? 3 : 0);
    const Eigen::Quaterniond qa(a[q], a[q + 1], a[q + 2], a[q + 3]), qb(b[q], b[q + 1], b[q + 2], b[q + 3]);
    const Eigen::Quaterniond s = qa.slerp(w, qb).normalized();
    out[q] = s.w(), out[q + 1] = s.x(), out[q + 2] = s.y(), out[q + 3] = s.z();
  }
}

// Joint positions then site positions of one pose, into frame t of seq.
void pose_frame(const Character& c, const double* v, int64_t t, std::vector<Eigen::Isometry3d>& world,
                PoseSequence& seq) {
  for (size_t j = 0; j < c.joints.size(); ++j) {
    const Joint& joint = c.joints[j];
    const double* x = v + joint.offset;
    Eigen::Isometry3d local = joint.attach;
    switch (joint.type) {
      case JointType::kRoot:
        local = joint.attach * Eigen::Translation3d(x[0], x[1], x[2]) * Eigen::Quaterniond(x[3], x[4], x[5], x[6]);
        break;
      case JointType::kSpherical:
        local.rotate(Eigen::Quaterniond(x[0], x[1], x[2], x[3]));
        break;
      case JointType::kRevolute:
        local.rotate(Eigen::AngleAxisd(x[0], Eigen::Vector3d::UnitZ()));
        break;
      case JointType::kFixed:
        break;
    }
    world[j] = joint.parent < 0 ? local : world[joint.parent] * local;
    seq.set(t, static_cast<int>(j), world[j].translation().cast<float>());
  }
  for (size_t s = 0; s < c.sites.size(); ++s)
    seq.set(t, static_cast<int>(c.joints.size() + s), (world[c.sites[s].joint] * c.sites[s].point).cast<float>());
}

}  // namespace

PoseSequence read_deepmimic(const std::string& motion_path, const std::string& skeleton_path) {
  const Character c = read_character(skeleton_path);
  const Keyframes k = read_keyframes(motion_path, c);
  double fps = 0.0;
  const std::vector<int> steps = frame_steps(k, motion_path, fps);
  int64_t frames = 0;
  for (int64_t f = 0; f < k.count; ++f) frames += f + 1 < k.count ? steps[f] : 1;

  std::vector<std::string> names;
  std::vector<int> parents;
  for (const Joint& j : c.joints) names.push_back(j.name), parents.push_back(j.parent);
  for (const Site& s : c.sites) names.push_back(s.name), parents.push_back(s.joint);
  const std::string stem = std::filesystem::path(skeleton_path).stem().string();
  PoseSequence seq(Skeleton("deepmimic_" + stem, names, parents), fps, frames);
  seq.format = "deepmimic";
  seq.source = motion_path;
  seq.action = std::filesystem::path(motion_path).stem().string();
  if (seq.action.rfind(stem + "_", 0) == 0) seq.action.erase(0, stem.size() + 1);

  std::vector<Eigen::Isometry3d> world(c.joints.size());
  std::vector<double> pose(c.values);
  int64_t t = 0;
  for (int64_t f = 0; f < k.count; ++f) {
    const double* a = k.values.data() + f * c.values;
    pose_frame(c, a, t++, world, seq);
    for (int s = 1; f + 1 < k.count && s < steps[f]; ++s) {
      blend(c, a, a + c.values, static_cast<double>(s) / steps[f], pose.data());
      pose_frame(c, pose.data(), t++, world, seq);
    }
  }
  seq.validate(motion_path);
  return seq;
}

RigMapping deepmimic_mapping() {
  RigMapping m;
  m.name = "deepmimic";
  auto one = [](const char* j) { return JointRecipe{{{j, 1.0f}}}; };
  m.joints = {
      {{{"left_hip", 0.5f}, {"right_hip", 0.5f}}},
      one("right_hip"),
      one("right_knee"),
      one("right_ankle"),
      one("left_hip"),
      one("left_knee"),
      one("left_ankle"),
      {{{"left_hip", 0.25f}, {"right_hip", 0.25f}, {"left_shoulder", 0.25f}, {"right_shoulder", 0.25f}}},
      {{{"left_shoulder", 0.5f}, {"right_shoulder", 0.5f}}},
      {{{"neck", 0.5f}, {"head_top", 0.5f}}},  // see the header: the neck joint is below the shoulders
      one("head_top"),
      one("left_shoulder"),
      one("left_elbow"),
      one("left_wrist"),
      one("right_shoulder"),
      one("right_elbow"),
      one("right_wrist"),
  };
  return m;
}

}  // namespace reenact::io
