#include "io/mocap/bvh.h"

#include <Eigen/Geometry>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "io/core/error.h"
#include "io/core/motion.h"
#include "io/mocap/rig_mapping.h"

namespace reenact::io {
namespace {

enum class Channel { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };

struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
  std::vector<Channel> channels;
  int first_channel = 0;  // index of its first value in a frame line
  bool end_site = false;
};

struct BvhFile {
  std::vector<BvhJoint> joints;
  int channel_count = 0;
  int64_t frames = 0;
  double frame_time_s = 0;
  std::vector<float> values;  // [frames][channel_count]
};

// Reads whitespace-separated tokens with line numbers, for error messages.
class Tokens {
 public:
  Tokens(std::istream& in, std::string path) : in_(in), path_(std::move(path)) {}
  bool next(std::string& tok) {
    while (!(line_stream_ >> tok)) {
      std::string line;
      if (!std::getline(in_, line)) return false;
      ++line_no_;
      line_stream_.clear();
      line_stream_.str(line);
    }
    return true;
  }
  std::string expect_any() {
    std::string tok;
    if (!next(tok)) throw error("unexpected end of file");
    return tok;
  }
  void expect(const std::string& want) {
    const std::string got = expect_any();
    if (got != want) throw error("expected '" + want + "', found '" + got + "'");
  }
  float number() { return static_cast<float>(real()); }
  double real() {
    const std::string tok = expect_any();
    double v;
    auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || p != tok.data() + tok.size()) throw error("expected a number, found '" + tok + "'");
    return v;
  }
  Error error(const std::string& what) const {
    return Error(ErrorCode::kInput, "'" + path_ + "' line " + std::to_string(line_no_) + ": " + what);
  }
  int line_no() const { return line_no_; }
  std::istream& stream() { return in_; }
  // The rest of the current line (after the tokens read so far).
  std::string rest_of_line() {
    std::string rest;
    std::getline(line_stream_, rest);
    line_stream_.clear();
    line_stream_.str("");
    return rest;
  }

 private:
  std::istream& in_;
  std::string path_;
  std::istringstream line_stream_;
  int line_no_ = 0;
};

Channel parse_channel(const std::string& name, const Tokens& t) {
  static const std::pair<const char*, Channel> kNames[] = {
      {"Xposition", Channel::kXpos}, {"Yposition", Channel::kYpos}, {"Zposition", Channel::kZpos},
      {"Xrotation", Channel::kXrot}, {"Yrotation", Channel::kYrot}, {"Zrotation", Channel::kZrot}};
  for (const auto& [n, c] : kNames)
    if (name == n) return c;
  throw t.error("unknown channel '" + name + "'");
}

// ROOT/JOINT body after its name: '{' OFFSET CHANNELS (JOINT|End Site)* '}'.
void parse_joint(Tokens& t, BvhFile& file, const std::string& name, int parent) {
  const int index = static_cast<int>(file.joints.size());
  BvhJoint joint;
  joint.name = name;
  joint.parent = parent;
  file.joints.push_back(joint);
  t.expect("{");
  t.expect("OFFSET");
  for (int k = 0; k < 3; ++k) file.joints[index].offset[k] = t.number();
  t.expect("CHANNELS");
  const std::string count_tok = t.expect_any();
  int count = -1;
  auto [end, ec] = std::from_chars(count_tok.data(), count_tok.data() + count_tok.size(), count);
  if (ec != std::errc() || end != count_tok.data() + count_tok.size() || count < 0 || count > 6) throw t.error("joint '" + name + "' has " + count_tok + " channels; expected 0..6");
  file.joints[index].first_channel = file.channel_count;
  for (int k = 0; k < count; ++k) file.joints[index].channels.push_back(parse_channel(t.expect_any(), t));
  file.channel_count += count;
  while (true) {
    const std::string tok = t.expect_any();
    if (tok == "}") return;
    if (tok == "JOINT") {
      parse_joint(t, file, t.expect_any(), index);
    } else if (tok == "End") {
      t.expect("Site");
      t.expect("{");
      t.expect("OFFSET");
      BvhJoint end;
      end.name = name + "_end";
      end.parent = index;
      end.end_site = true;
      for (int k = 0; k < 3; ++k) end.offset[k] = t.number();
      t.expect("}");
      end.first_channel = file.channel_count;
      file.joints.push_back(end);
    } else {
      throw t.error("expected JOINT, End Site or '}' in joint '" + name + "', found '" + tok + "'");
    }
  }
}

void parse_motion(Tokens& t, BvhFile& file, const std::string& path) {
  t.expect("MOTION");
  t.expect("Frames:");
  const std::string frames_tok = t.expect_any();
  int64_t frames = 0;
  auto [end, ec] = std::from_chars(frames_tok.data(), frames_tok.data() + frames_tok.size(), frames);
  if (ec != std::errc() || end != frames_tok.data() + frames_tok.size() || frames < 1)
    throw t.error("'Frames:' must be a positive integer, found '" + frames_tok + "'");
  file.frames = frames;
  t.expect("Frame");
  t.expect("Time:");
  file.frame_time_s = t.real();
  if (!(file.frame_time_s > 0)) throw t.error("'Frame Time:' must be positive");
  t.rest_of_line();
  // Grown as lines arrive: a header claiming a billion frames must not allocate them up front.
  file.values.reserve(std::min<int64_t>(file.frames, 1 << 20) * file.channel_count);
  std::string line;
  int line_no = t.line_no();
  for (int64_t f = 0; f < file.frames; ++f) {
    do {
      if (!std::getline(t.stream(), line))
        throw Error(ErrorCode::kInput, "'" + path + "': truncated: " + std::to_string(f) + " of " +
                                           std::to_string(file.frames) + " frames present");
      ++line_no;
    } while (line.find_first_not_of(" \t\r") == std::string::npos);
    const char* p = line.data();
    const char* end = p + line.size();
    int k = 0;
    while (true) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p == end) break;
      float v;
      auto [next, ec] = std::from_chars(p, end, v);
      if (ec != std::errc())
        throw Error(ErrorCode::kInput, "'" + path + "' line " + std::to_string(line_no) + ": not a number");
      if (!std::isfinite(v))
        throw Error(ErrorCode::kInput, "'" + path + "' line " + std::to_string(line_no) + ": NaN or infinite value");
      if (k < file.channel_count) file.values.push_back(v);
      ++k;
      p = next;
    }
    if (k != file.channel_count)
      throw Error(ErrorCode::kInput, "'" + path + "' line " + std::to_string(line_no) + ": frame " +
                                         std::to_string(f) + " has " + std::to_string(k) + " values, the hierarchy has " +
                                         std::to_string(file.channel_count) + " channels");
  }
}

BvhFile parse_bvh(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kInput, "cannot open '" + path + "': no such file or not readable");
  Tokens t(in, path);
  BvhFile file;
  std::string tok;
  if (!t.next(tok) || tok != "HIERARCHY") throw t.error("not a BVH file: it must start with HIERARCHY");
  t.expect("ROOT");
  parse_joint(t, file, t.expect_any(), -1);
  parse_motion(t, file, path);
  return file;
}

// Local rotation of a joint in one frame: the rotation channels composed in their listed order.
Eigen::Matrix3f local_rotation(const BvhJoint& j, const float* values) {
  Eigen::Matrix3f r = Eigen::Matrix3f::Identity();
  for (size_t k = 0; k < j.channels.size(); ++k) {
    const float rad = values[j.first_channel + k] * static_cast<float>(M_PI / 180.0);
    switch (j.channels[k]) {
      case Channel::kXrot: r = r * Eigen::AngleAxisf(rad, Eigen::Vector3f::UnitX()).toRotationMatrix(); break;
      case Channel::kYrot: r = r * Eigen::AngleAxisf(rad, Eigen::Vector3f::UnitY()).toRotationMatrix(); break;
      case Channel::kZrot: r = r * Eigen::AngleAxisf(rad, Eigen::Vector3f::UnitZ()).toRotationMatrix(); break;
      default: break;
    }
  }
  return r;
}

Eigen::Vector3f local_translation(const BvhJoint& j, const float* values) {
  Eigen::Vector3f t = j.offset;
  for (size_t k = 0; k < j.channels.size(); ++k) {
    const float v = values[j.first_channel + k];
    switch (j.channels[k]) {
      case Channel::kXpos: t.x() = v; break;
      case Channel::kYpos: t.y() = v; break;
      case Channel::kZpos: t.z() = v; break;
      default: break;
    }
  }
  return t;
}

// Stature of the performer in file units: median_stature_m of the H36M-17 body the rig maps to
// (bone lengths: raised arms and crouching do not change it; unlike the rest pose, it works for
// rigs whose rest pose is not standing, as Bandai's and iClone's). Rigs that cannot be mapped use
// the 90th percentile over frames of the joints' vertical extent.
float performer_height(const PoseSequence& rig) {
  try {
    return median_stature_m(map_to_h36m(rig, find_rig_mapping(rig.skeleton)));
  } catch (const Error&) {
  }
  std::vector<float> extents;
  for (int64_t t = 0; t < rig.frames; t += std::max<int64_t>(1, rig.frames / 500)) {
    float lo = 1e30f, hi = -1e30f;
    for (int j = 0; j < rig.joints(); ++j) {
      lo = std::min(lo, rig.at(t, j).y());
      hi = std::max(hi, rig.at(t, j).y());
    }
    extents.push_back(hi - lo);
  }
  std::sort(extents.begin(), extents.end());
  return extents[static_cast<size_t>(0.9 * static_cast<double>(extents.size() - 1))];
}

double choose_scale(const PoseSequence& seq, const std::string& unit, const std::string& path) {
  const float height = performer_height(seq);
  if (unit != "auto") {
    const double scale = unit_scale(unit);
    const double h = height * scale;
    if (h < 1.4 || h > 2.1)
      spdlog::warn("'{}': the performer is {:.2f} m tall with unit '{}' (expected 1.4-2.1 m); is the unit right?",
                   path, h, unit);
    return scale;
  }
  if (!(height > 0)) throw Error(ErrorCode::kInput, "'" + path + "': the motion has no vertical extent");
  // The unit whose height is in the human range; else the one closest to 1.75 m, with a warning.
  std::string best;
  double best_error = 1e30;
  for (const char* name : {"m", "cm", "inch", "cmu", "mm"}) {
    const double h = height * unit_scale(name);
    if (h >= 1.4 && h <= 2.1) return unit_scale(name);
    const double error = std::abs(std::log(h / 1.75));
    if (error < best_error) best_error = error, best = name;
  }
  spdlog::warn("'{}': no unit gives a human height; taking '{}' ({:.2f} m tall). Give --unit if that is wrong.",
               path, best, height * unit_scale(best));
  return unit_scale(best);
}

}  // namespace

double unit_scale(const std::string& unit) {
  if (unit == "m") return 1.0;
  if (unit == "cm") return 0.01;
  if (unit == "mm") return 0.001;
  if (unit == "inch") return 0.0254;
  if (unit == "cmu") return 0.0254 / 0.45;  // ASF ":units length 0.45": lengths are inches * (1 / 0.45)
  double value = 0;
  auto [p, ec] = std::from_chars(unit.data(), unit.data() + unit.size(), value);
  if (ec != std::errc() || p != unit.data() + unit.size() || !(value > 0))
    throw Error(ErrorCode::kConfig, "unit '" + unit + "': use auto, m, cm, mm, inch, cmu or metres per unit (e.g. 0.01)");
  return value;
}

void BvhOptions::validate() const {
  if (unit != "auto") unit_scale(unit);
  if (fps < 0 || !std::isfinite(fps))
    throw Error(ErrorCode::kConfig, "bvh.fps = " + std::to_string(fps) + ": must be >= 0 (0 = from the file)");
}

PoseSequence read_bvh(const std::string& path, const BvhOptions& options) {
  options.validate();
  const BvhFile file = parse_bvh(path);
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const BvhJoint& j : file.joints) {
    names.push_back(j.name);
    parents.push_back(j.parent);
  }
  // Frame times are printed with 5-7 digits (.0083333): snap rates within 0.1% of an integer.
  double fps = 1.0 / file.frame_time_s;
  if (std::abs(fps - std::round(fps)) < 1e-3 * fps) fps = std::round(fps);
  PoseSequence seq(Skeleton("bvh", names, parents), options.fps > 0 ? options.fps : fps, file.frames);
  seq.source = path;
  seq.format = "bvh";
  const int n = static_cast<int>(file.joints.size());
  std::vector<Eigen::Matrix3f> rot(n);
  std::vector<Eigen::Vector3f> pos(n);
  for (int64_t f = 0; f < file.frames; ++f) {
    const float* values = file.values.data() + f * file.channel_count;
    for (int j = 0; j < n; ++j) {
      const BvhJoint& joint = file.joints[j];
      const Eigen::Vector3f t = local_translation(joint, values);
      if (joint.parent < 0) {
        pos[j] = t;
        rot[j] = local_rotation(joint, values);
      } else {
        pos[j] = pos[joint.parent] + rot[joint.parent] * t;
        rot[j] = joint.end_site ? rot[joint.parent] : rot[joint.parent] * local_rotation(joint, values);
      }
      seq.set(f, j, pos[j]);
    }
  }
  const float scale = static_cast<float>(choose_scale(seq, options.unit, path));
  for (float& v : seq.xyz) v *= scale;
  return seq;
}

}  // namespace reenact::io
