// One entry point for every motion file reenact reads, by extension and content:
//   .bvh                      BVH of any rig (read_bvh)
//   .amc                      CMU ASF/AMC; the skeleton is the .asf next to it (or `asf`)
//   .txt                      DeepMimic motion; the character is characters/humanoid3d.txt next
//                             to it (or `character`)
//   .npz with 'positions'     a reenact PoseSequence
//   .npz with 'positions_3d'  Human3.6M in the VideoPose3D layout (one sequence per take)
// and the mapping of any of them to the H36M-17 body.
//
//   for (const PoseSequence& rig : read_motion_file("01_01.bvh", {})) use(to_h36m(rig));
#pragma once

#include <string>
#include <vector>

#include "io/core/pose_sequence.h"

namespace reenact::io {

struct MotionReadOptions {
  std::string unit = "auto";  // BVH length unit (see BvhOptions::unit)
  double fps = 0.0;           // capture rate override; 0 = the file's (BVH), 120 (AMC), durations (DeepMimic)
  std::string asf;            // AMC: the skeleton file; empty = the only .asf in the AMC's folder
  std::string character;      // DeepMimic: the character file; empty = characters/humanoid3d.txt beside it
  std::string rig_mapping;    // name of a built-in rig table; empty = the table that fits, else by names
  void validate() const;
};

enum class MotionFormat { kBvh, kAsfAmc, kDeepMimic, kPoseSequence, kH36m };
const char* to_string(MotionFormat format);

// Error(kInput) naming the file when the extension or content is not a motion format.
MotionFormat detect_motion_format(const std::string& path);

// Sequences in the file's own rig (H36M-17 already for .npz). Usually one; a Human3.6M file
// holds one per subject and take.
std::vector<PoseSequence> read_motion_file(const std::string& path, const MotionReadOptions& options);

// The H36M-17 body of a rig sequence (unchanged when it already is one).
PoseSequence to_h36m(const PoseSequence& rig, const std::string& rig_mapping_name = "");

}  // namespace reenact::io
