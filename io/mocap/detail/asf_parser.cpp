#include "io/mocap/detail/asf_parser.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/core/error.h"

namespace reenact::io::detail {

std::vector<Line> read_lines(const std::string& path, const char* kind) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ErrorCode::kInput, std::string("cannot open ") + kind + " '" + path + "': no such file");
  if (std::filesystem::is_directory(path, ec))
    throw Error(ErrorCode::kInput, std::string("cannot read ") + kind + " '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, std::string("cannot read ") + kind + " '" + path + "'");
  std::vector<Line> lines;
  std::string text;
  for (int number = 1; std::getline(in, text); ++number) {
    std::istringstream words(text.substr(0, text.find('#')));  // '\r' is whitespace to >>
    Line line{number, {}};
    for (std::string w; words >> w;) line.tokens.push_back(w);
    if (!line.tokens.empty()) lines.push_back(std::move(line));
  }
  return lines;
}

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw Error(ErrorCode::kInput, "'" + path + "' line " + std::to_string(line) + ": " + what);
}

double to_number(const std::string& token, const std::string& path, int line, const std::string& what,
                 bool allow_inf) {
  double v = 0.0;
  const char* begin = token.data() + (!token.empty() && token[0] == '+' ? 1 : 0);
  const char* end = token.data() + token.size();
  auto [stop, ec] = std::from_chars(begin, end, v);
  if (ec != std::errc() || stop != end) fail(path, line, what + " '" + token + "' is not a number");
  if (std::isnan(v) || (!allow_inf && std::isinf(v))) fail(path, line, what + " is " + token + ", not a finite number");
  return v;
}

Eigen::Matrix3d axis_rotation(int axis, double rad) {
  return Eigen::AngleAxisd(rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

namespace {

// Euler angles (about x, y, z) composed in `order`: "XYZ" applies x first, i.e. Rz·Ry·Rx.
Eigen::Matrix3d euler(const Eigen::Vector3d& rad, const std::string& order, const std::string& path, int line) {
  std::string o;
  for (char c : order) o += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (o.size() != 3 || !std::is_permutation(o.begin(), o.end(), std::string("XYZ").begin()))
    fail(path, line, "rotation order '" + order + "' is not a permutation of XYZ");
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (char c : o) m = axis_rotation(c - 'X', rad[c - 'X']) * m;
  return m;
}

Eigen::Vector3d three_numbers(const Line& l, size_t from, const std::string& path, const std::string& what) {
  if (l.tokens.size() < from + 3)
    fail(path, l.number, what + " needs 3 numbers, got " + std::to_string(l.tokens.size() - from));
  return {to_number(l.tokens[from], path, l.number, what), to_number(l.tokens[from + 1], path, l.number, what),
          to_number(l.tokens[from + 2], path, l.number, what)};
}

Channel parse_channel(const std::string& token, const std::string& path, int line) {
  std::string t;
  for (char c : token) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t.size() != 2 || (t[0] != 'r' && t[0] != 't') || t[1] < 'x' || t[1] > 'z')
    fail(path, line, "unsupported DOF '" + token + "' (expected rx ry rz tx ty tz)");
  return static_cast<Channel>((t[0] == 't' ? 3 : 0) + (t[1] - 'x'));
}

// Reads an ASF. `i` walks the lines; each section reader stops at the next ':' keyword.
class AsfParser {
 public:
  explicit AsfParser(std::string path) : path_(std::move(path)), lines_(read_lines(path_, "ASF skeleton")) {}
  Asf parse();

 private:
  bool in_section() const { return i_ < lines_.size() && lines_[i_].tokens[0][0] != ':'; }
  void units();
  void root();
  void bone(const Line& begin);
  void limits(const Line& first, size_t dofs);
  void hierarchy();
  void connect(const Line& l);
  void order_bones();

  std::string path_;
  std::vector<Line> lines_;
  size_t i_ = 0;
  Asf asf_;
};

Asf AsfParser::parse() {
  if (lines_.empty()) throw Error(ErrorCode::kInput, "ASF skeleton '" + path_ + "' is empty");
  asf_.bones.emplace_back();
  asf_.bones[0].name = "root";
  asf_.index["root"] = 0;
  bool saw_root = false, saw_hierarchy = false;
  while (i_ < lines_.size()) {
    const Line& l = lines_[i_++];
    const std::string& key = l.tokens[0];
    if (key[0] != ':') fail(path_, l.number, "expected a section such as :root or :bonedata, got '" + key + "'");
    if (key == ":units") units();
    else if (key == ":root") root(), saw_root = true;
    else if (key == ":bonedata") while (in_section()) bone(lines_[i_++]);
    else if (key == ":hierarchy") hierarchy(), saw_hierarchy = true;
    else while (in_section()) ++i_;  // :version, :name, :documentation, :skin: nothing we use
  }
  if (!saw_root) fail(path_, lines_.back().number, "no :root section (truncated file?)");
  if (!saw_hierarchy) fail(path_, lines_.back().number, "no :hierarchy section (truncated file?)");
  order_bones();
  return std::move(asf_);
}

void AsfParser::units() {
  for (; in_section(); ++i_) {
    const Line& l = lines_[i_];
    if (l.tokens.size() != 2) fail(path_, l.number, "a :units line is '<unit> <value>'");
    const std::string& key = l.tokens[0];
    if (key == "angle") {
      if (l.tokens[1] != "deg" && l.tokens[1] != "rad")
        fail(path_, l.number, "angle unit '" + l.tokens[1] + "' is neither deg nor rad");
      asf_.angle_to_rad = l.tokens[1] == "deg" ? kDegToRad : 1.0;
    } else if (key == "length" || key == "mass") {
      const double v = to_number(l.tokens[1], path_, l.number, key + " unit");
      if (!(v > 0)) fail(path_, l.number, key + " unit " + l.tokens[1] + " must be positive");
      if (key == "length") asf_.length_unit = v;  // mass does not enter kinematics
    } else {
      fail(path_, l.number, "unknown unit '" + key + "' (expected mass, length, angle)");
    }
  }
}

void AsfParser::root() {
  Bone& r = asf_.bones[0];
  r.line = i_ > 0 ? lines_[i_ - 1].number : 0;
  Eigen::Vector3d orientation = Eigen::Vector3d::Zero();
  std::string axis_order = "XYZ";
  int axis_line = r.line;
  for (; in_section(); ++i_) {
    const Line& l = lines_[i_];
    const std::string& key = l.tokens[0];
    if (key == "order") {
      for (size_t k = 1; k < l.tokens.size(); ++k) r.dofs.push_back(parse_channel(l.tokens[k], path_, l.number));
    } else if (key == "axis" && l.tokens.size() == 2) {
      axis_order = l.tokens[1], axis_line = l.number;
    } else if (key == "position") {
      three_numbers(l, 1, path_, "root position");  // checked; see the header for why it is not added
    } else if (key == "orientation") {
      orientation = three_numbers(l, 1, path_, "root orientation");
    } else {
      fail(path_, l.number,
           "unknown or malformed :root entry '" + key + "' (expected order, axis, position, orientation)");
    }
  }
  r.axis = euler(orientation * asf_.angle_to_rad, axis_order, path_, axis_line);
}

void AsfParser::bone(const Line& begin) {
  if (begin.tokens[0] != "begin")
    fail(path_, begin.number, "expected 'begin' of a bone, got '" + begin.tokens[0] + "'");
  Bone b;
  b.line = begin.number;
  bool has_direction = false, has_length = false, has_axis = false, closed = false;
  while (in_section()) {
    const Line& l = lines_[i_++];
    const std::string& key = l.tokens[0];
    if (key == "end") {
      closed = true;
      break;
    }
    if (key == "name" && l.tokens.size() == 2) {
      b.name = l.tokens[1];
    } else if (key == "direction") {
      b.direction = three_numbers(l, 1, path_, "direction"), has_direction = true;
    } else if (key == "length" && l.tokens.size() == 2) {
      b.length = to_number(l.tokens[1], path_, l.number, "length"), has_length = true;
    } else if (key == "axis" && l.tokens.size() == 5) {
      b.axis = euler(three_numbers(l, 1, path_, "axis") * asf_.angle_to_rad, l.tokens[4], path_, l.number);
      has_axis = true;
    } else if (key == "dof") {
      for (size_t k = 1; k < l.tokens.size(); ++k) b.dofs.push_back(parse_channel(l.tokens[k], path_, l.number));
      for (Channel c : b.dofs)
        if (!is_rotation(c)) fail(path_, l.number, "bone translation DOFs are not supported (only the root moves)");
    } else if (key == "limits") {
      limits(l, b.dofs.size());
    } else if (key != "id" && key != "bodymass" && key != "cofmass") {  // those have no kinematic meaning
      fail(path_, l.number, "unknown or malformed bone entry '" + key + "'");
    }
  }
  const std::string who = "bone '" + b.name + "' (from line " + std::to_string(b.line) + ")";
  if (!closed) fail(path_, b.line, who + " has no 'end' (truncated file?)");
  if (b.name.empty()) fail(path_, b.line, "bone without a name");
  if (!has_direction || !has_length || !has_axis) fail(path_, b.line, who + " lacks direction, length or axis");
  if (b.direction.norm() < 1e-9) fail(path_, b.line, who + " has a zero direction");
  if (b.length < 0) fail(path_, b.line, who + " has a negative length");
  if (asf_.index.count(b.name)) fail(path_, b.line, "bone '" + b.name + "' is defined twice");
  b.direction.normalize();
  asf_.index[b.name] = static_cast<int>(asf_.bones.size());
  asf_.bones.push_back(std::move(b));
}

// "limits (lo hi)" per DOF, over one or more lines. Checked, not enforced: captured motion may
// exceed the limits it was solved with, and clamping would change the data.
void AsfParser::limits(const Line& first, size_t dofs) {
  std::vector<std::string> tokens(first.tokens.begin() + 1, first.tokens.end());
  while (tokens.size() < 2 * dofs && in_section() && lines_[i_].tokens[0][0] == '(') {
    tokens.insert(tokens.end(), lines_[i_].tokens.begin(), lines_[i_].tokens.end());
    ++i_;
  }
  std::vector<double> values;
  for (std::string t : tokens) {
    t.erase(std::remove_if(t.begin(), t.end(), [](char c) { return c == '(' || c == ')'; }), t.end());
    if (!t.empty()) values.push_back(to_number(t, path_, first.number, "limit", true));
  }
  if (values.size() != 2 * dofs)
    fail(path_, first.number,
         std::to_string(values.size()) + " limit values for " + std::to_string(dofs) +
             " DOFs (expected one '(min max)' per DOF, after the dof line)");
}

void AsfParser::hierarchy() {
  if (!in_section() || lines_[i_].tokens[0] != "begin")
    fail(path_, i_ < lines_.size() ? lines_[i_].number : lines_.back().number, ":hierarchy must open with 'begin'");
  ++i_;
  for (; in_section(); ++i_) {
    if (lines_[i_].tokens[0] == "end") return void(++i_);
    connect(lines_[i_]);
  }
  fail(path_, lines_.back().number, ":hierarchy has no 'end' (truncated file?)");
}

void AsfParser::connect(const Line& l) {
  auto find = [&](const std::string& name) {
    auto it = asf_.index.find(name);
    if (it == asf_.index.end()) fail(path_, l.number, ":hierarchy names bone '" + name + "', which :bonedata lacks");
    return it->second;
  };
  const int parent = find(l.tokens[0]);
  for (size_t k = 1; k < l.tokens.size(); ++k) {
    const int child = find(l.tokens[k]);
    if (child == 0 || asf_.bones[child].parent >= 0)
      fail(path_, l.number, "bone '" + l.tokens[k] + "' is given a second parent");
    asf_.bones[child].parent = parent;
    asf_.bones[parent].children.push_back(child);
  }
}

void AsfParser::order_bones() {
  std::vector<int> stack = {0};
  while (!stack.empty()) {  // depth-first, children in :hierarchy order
    const int b = stack.back();
    stack.pop_back();
    asf_.order.push_back(b);
    const auto& kids = asf_.bones[b].children;
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
  }
  std::vector<char> reached(asf_.bones.size(), 0);
  for (int b : asf_.order) reached[b] = 1;
  for (size_t b = 0; b < asf_.bones.size(); ++b)
    if (!reached[b])
      fail(path_, asf_.bones[b].line, "bone '" + asf_.bones[b].name + "' is not connected to root in :hierarchy");
}

}  // namespace

Asf parse_asf(const std::string& path) { return AsfParser(path).parse(); }

}  // namespace reenact::io::detail
