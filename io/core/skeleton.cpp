#include "io/core/skeleton.h"

#include <algorithm>

#include "io/core/error.h"

namespace reenact {

Skeleton::Skeleton(std::string name, std::vector<std::string> joints, std::vector<int> parents)
    : name_(std::move(name)), joints_(std::move(joints)), parents_(std::move(parents)) {
  if (joints_.size() != parents_.size())
    throw Error(ErrorCode::kInput, "skeleton '" + name_ + "': " + std::to_string(joints_.size()) + " joints but " +
                                       std::to_string(parents_.size()) + " parents");
  for (size_t j = 0; j < parents_.size(); ++j) {
    const int p = parents_[j];
    if ((j == 0 && p != -1) || (j > 0 && (p < 0 || p >= static_cast<int>(j))))
      throw Error(ErrorCode::kInput, "skeleton '" + name_ + "': joint " + std::to_string(j) + " ('" + joints_[j] +
                                         "') has parent " + std::to_string(p) +
                                         "; the root must be first and parents must precede children");
  }
}

const Skeleton& Skeleton::h36m17() {
  static const Skeleton skeleton(
      "h36m17",
      {"pelvis", "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "spine", "thorax", "neck_nose",
       "head_top", "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist"},
      {-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15});
  return skeleton;
}

int Skeleton::index_of(const std::string& joint) const {
  auto it = std::find(joints_.begin(), joints_.end(), joint);
  return it == joints_.end() ? -1 : static_cast<int>(it - joints_.begin());
}

std::vector<std::pair<int, int>> Skeleton::bones() const {
  std::vector<std::pair<int, int>> out;
  for (int j = 1; j < size(); ++j) out.emplace_back(parents_[j], j);
  return out;
}

}  // namespace reenact
