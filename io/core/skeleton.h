// Skeleton: joint names and the parent of each joint (a tree, parents before children), and the
// one joint set every stage of reenact speaks: Human3.6M-17 in the VideoPose3D order.
//
// H36M-17 (index: joint): 0 pelvis, 1 r_hip, 2 r_knee, 3 r_ankle, 4 l_hip, 5 l_knee, 6 l_ankle,
// 7 spine, 8 thorax, 9 neck_nose, 10 head_top, 11 l_shoulder, 12 l_elbow, 13 l_wrist,
// 14 r_shoulder, 15 r_elbow, 16 r_wrist. (= H3.6M-32 indices 0,1,2,3,6,7,8,12,13,14,15,17,18,19,
// 25,26,27.) The paper's reference code orders the same joints differently (hips first); convert
// with h36m17_from_reference_order() at that edge only.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace reenact {

// Indices of the H36M-17 joints, by name.
namespace h36m {
enum Joint : int {
  kPelvis = 0, kRHip, kRKnee, kRAnkle, kLHip, kLKnee, kLAnkle, kSpine, kThorax, kNeckNose, kHeadTop,
  kLShoulder, kLElbow, kLWrist, kRShoulder, kRElbow, kRWrist, kCount
};
}  // namespace h36m

class Skeleton {
 public:
  Skeleton() = default;
  // parents[j] < j for every joint but the root (parent -1). Throws Error(kInput) otherwise.
  Skeleton(std::string name, std::vector<std::string> joints, std::vector<int> parents);

  static const Skeleton& h36m17();

  const std::string& name() const { return name_; }
  int size() const { return static_cast<int>(joints_.size()); }
  const std::vector<std::string>& joints() const { return joints_; }
  const std::vector<int>& parents() const { return parents_; }
  const std::string& joint(int j) const { return joints_.at(j); }
  int parent(int j) const { return parents_.at(j); }
  // -1 when absent.
  int index_of(const std::string& joint) const;
  // (parent, child) for every non-root joint, in joint order.
  std::vector<std::pair<int, int>> bones() const;
  bool operator==(const Skeleton& o) const { return joints_ == o.joints_ && parents_ == o.parents_; }
  bool operator!=(const Skeleton& o) const { return !(*this == o); }

 private:
  std::string name_;
  std::vector<std::string> joints_;
  std::vector<int> parents_;
};

// The reference implementation's order of the same 17 joints (R-hip first, pelvis 6):
// kReferenceOrder[k] = our index of the reference's joint k.
inline constexpr std::array<int, 17> kReferenceOrder = {1, 2, 3, 4, 5, 6, 0, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

}  // namespace reenact
