// The Acclaim ASF skeleton parser behind read_asf_amc (io/mocap/asf_amc.h), for io/asf_amc.cpp only, plus
// the line tokeniser and number / error helpers that its AMC reader shares.
//
// In: an .asf path. Out: Asf — units, bones (direction, length, axis C, DOF channels, hierarchy) and
// a root-first depth-first order. Errors: Error(kInput) naming the file, line and problem.
//
//   const Asf asf = parse_asf("cmu/01/01.asf");   // asf.bones[0] is "root"
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace reenact::io::detail {

inline constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// One non-blank line split at whitespace, '#' comments removed; number is 1-based.
struct Line {
  int number = 0;
  std::vector<std::string> tokens;
};

// The whole file as tokenised lines (kind names it in messages: "ASF skeleton"). CMU files have
// CRLF line ends, which this drops.
std::vector<Line> read_lines(const std::string& path, const char* kind);

// Error(kInput): "'<path>' line <line>: <what>".
[[noreturn]] void fail(const std::string& path, int line, const std::string& what);

// Locale-independent; "inf" only where allow_inf (ASF limits may be infinite), never NaN.
double to_number(const std::string& token, const std::string& path, int line, const std::string& what,
                 bool allow_inf = false);

// A rotation or translation channel of a bone or the root.
enum class Channel { kRx, kRy, kRz, kTx, kTy, kTz };
inline bool is_rotation(Channel c) { return c <= Channel::kRz; }
inline int axis_of(Channel c) { return static_cast<int>(c) % 3; }

// Rotation by rad about x (0), y (1) or z (2).
Eigen::Matrix3d axis_rotation(int axis, double rad);

struct Bone {
  std::string name;
  int line = 0;                                         // where its definition starts
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // unit, in the global rest frame
  double length = 0.0;                                  // Acclaim length units
  Eigen::Matrix3d axis = Eigen::Matrix3d::Identity();   // C
  std::vector<Channel> dofs;                            // in the order AMC lines give them
  int parent = -1;
  std::vector<int> children;
};

struct Asf {
  double length_unit = 1.0;  // ":units length": file lengths are inches times this
  double angle_to_rad = kDegToRad;
  std::vector<Bone> bones;  // [0] is the root
  std::map<std::string, int> index;
  std::vector<int> order;  // root first, then depth-first along :hierarchy
};

Asf parse_asf(const std::string& path);

}  // namespace reenact::io::detail
