#include "pipeline/render/body_side.h"

#include <cctype>

namespace reenact::pipeline {
namespace {

// Splits a joint name into lower-case words at separators and camelCase boundaries
// ("mixamorig:LeftUpLeg" -> mixamorig, left, up, leg; "LHip" -> l, hip; "Toe0Nub" -> toe0, nub).
std::vector<std::string> name_words(const std::string& name) {
  std::vector<std::string> words;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) words.push_back(word);
    word.clear();
  };
  for (size_t i = 0; i < name.size(); ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (std::isupper(c) && !word.empty()) {
      const auto prev = static_cast<unsigned char>(name[i - 1]);
      const bool next_lower = i + 1 < name.size() && std::islower(static_cast<unsigned char>(name[i + 1]));
      if (std::islower(prev) || std::isdigit(prev) || (std::isupper(prev) && next_lower)) flush();
    }
    word += static_cast<char>(std::tolower(c));
  }
  flush();
  return words;
}

// Body-part words that may follow a glued l/r (CMU ASF "lfemur", "rhipjoint"), so that "lowerback",
// "root" or "rib" stay centre joints.
bool is_part_word(const std::string& w) {
  static const char* kParts[] = {"hip",   "femur", "thigh",  "upleg",   "leg",    "knee",  "tibia", "shin",
                                 "calf",  "ankle", "foot",   "toe",     "heel",   "ball",  "shoulder",
                                 "shldr", "clavicle", "collar", "scapula", "arm", "uparm", "humerus",
                                 "elbow", "radius", "ulna",  "forearm", "wrist",  "hand",  "finger",
                                 "thumb", "index", "middle", "ring",    "pinky",  "eye",   "ear"};
  for (const char* p : kParts)
    if (w.rfind(p, 0) == 0) return true;
  return false;
}

// The side a name states and the name with the side removed ("l_hip" and "r_hip" -> "hip").
std::pair<BodySide, std::string> split_side(const std::string& name) {
  std::vector<std::string> words = name_words(name);
  BodySide side = BodySide::kCentre;
  for (auto& w : words) {
    const bool left = w == "l" || w.rfind("left", 0) == 0, right = w == "r" || w.rfind("right", 0) == 0;
    if (left || right) {
      side = left ? BodySide::kLeft : BodySide::kRight;
      w = w.size() == 1 ? "" : w.substr(left ? 4 : 5);
      break;
    }
  }
  for (size_t i = 0; side == BodySide::kCentre && i < words.size(); ++i) {
    std::string& w = words[i];
    if (w.size() > 1 && (w[0] == 'l' || w[0] == 'r') && is_part_word(w.substr(1))) {
      side = w[0] == 'l' ? BodySide::kLeft : BodySide::kRight;
      w = w.substr(1);
    }
  }
  std::string base;
  for (const auto& w : words) base += w.empty() ? "" : (base.empty() ? "" : "_") + w;
  return {side, base};
}

}  // namespace

std::vector<std::pair<int, int>> mirrored_pairs(const Skeleton& skeleton) {
  std::vector<std::pair<int, int>> all, trunk;
  std::vector<std::pair<BodySide, std::string>> split;
  for (const auto& name : skeleton.joints()) split.push_back(split_side(name));
  for (size_t l = 0; l < split.size(); ++l) {
    if (split[l].first != BodySide::kLeft) continue;
    for (size_t r = 0; r < split.size(); ++r) {
      if (split[r].first != BodySide::kRight || split[r].second != split[l].second) continue;
      all.emplace_back(static_cast<int>(l), static_cast<int>(r));
      const std::string& base = split[l].second;
      for (const char* key : {"hip", "thigh", "femur", "up_leg", "upleg", "shoulder", "shldr", "clavicle", "collar"})
        if (base.find(key) != std::string::npos) {
          trunk.push_back(all.back());
          break;
        }
    }
  }
  return trunk.empty() ? all : trunk;
}

BodySide body_side(const std::string& joint_name) { return split_side(joint_name).first; }

std::vector<BodySide> body_sides(const Skeleton& skeleton) {
  std::vector<BodySide> sides;
  for (int j = 0; j < skeleton.size(); ++j) {
    BodySide s = body_side(skeleton.joint(j));
    if (s == BodySide::kCentre && skeleton.parent(j) >= 0) s = sides[skeleton.parent(j)];  // parents come first
    sides.push_back(s);
  }
  return sides;
}

}  // namespace reenact::pipeline
