// PoseSequence: T frames of J joint positions in metres, in a right-handed frame with y up
// (gravity), at a frame rate, with its Skeleton and provenance. What the pose stage produces and
// the behavior model reads; J = 17 (Skeleton::h36m17()) once mapped.
//
// File form (.npz, numpy.load-able): positions float32 [T, J, 3] metres; fps float64 scalar;
// joint_names unicode [J]; parents int32 [J]; valid bool [T] (false = no pose in that frame);
// source, format, subject, action, skeleton unicode scalars. Other stages may add arrays of their
// own (to_npz / from_npz keep what they do not know).
//
//   PoseSequence seq = load_pose_sequence("walk.npz");
//   Eigen::Vector3f head = seq.at(10, h36m::kHeadTop);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "io/npz.h"
#include "io/core/skeleton.h"

namespace reenact {

struct PoseSequence {
  Skeleton skeleton = Skeleton::h36m17();
  double fps = 25.0;
  int64_t frames = 0;
  std::vector<float> xyz;      // [frames][joints][3], metres, y up
  std::vector<uint8_t> valid;  // [frames], 1 = a pose; empty means every frame is valid
  std::string source;          // file it came from
  std::string format;          // "bvh", "asf/amc", "deepmimic", "h36m", "video", ...
  std::string subject;         // performer id when known (split by subject/clip)
  std::string action;          // action label, empty if unknown

  PoseSequence() = default;
  PoseSequence(Skeleton s, double fps_hz, int64_t frame_count);  // zero positions, all valid

  int joints() const { return skeleton.size(); }
  double duration_s() const { return fps > 0 ? static_cast<double>(frames) / fps : 0.0; }
  bool is_valid(int64_t t) const { return valid.empty() || valid[t] != 0; }

  Eigen::Vector3f at(int64_t t, int j) const {
    const float* p = xyz.data() + (t * joints() + j) * 3;
    return {p[0], p[1], p[2]};
  }
  void set(int64_t t, int j, const Eigen::Vector3f& v) {
    float* p = xyz.data() + (t * joints() + j) * 3;
    p[0] = v.x(), p[1] = v.y(), p[2] = v.z();
  }

  // Sizes agree, values finite, fps > 0. Error(kInput) naming `where` (usually the source file).
  void validate(const std::string& where) const;
};

io::NpzArchive to_npz(const PoseSequence& seq);
PoseSequence from_npz(const io::NpzArchive& npz);  // Error(kInput) naming the file and array

void save_pose_sequence(const PoseSequence& seq, const std::string& path);  // atomic
PoseSequence load_pose_sequence(const std::string& path);

// Length of every bone (parent, child) in every frame: [frames][bones] metres.
std::vector<float> bone_lengths(const PoseSequence& seq);

}  // namespace reenact
