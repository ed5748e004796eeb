// RigMapping: how the 17 H36M joints are made from the joints of a motion-capture rig. Each H36M
// joint is a weighted sum of rig joint positions (weights sum to 1; a negative weight
// extrapolates, e.g. head_top = head + 0.5 (head - neck) = 1.5 head - 0.5 neck). Tables exist for
// the rigs of ../shared/data; map_by_names() is the fallback for other rigs, reporting what it
// could not map.
//
//   PoseSequence rig = read_bvh("01_01.bvh");
//   PoseSequence h36m = map_to_h36m(rig, find_rig_mapping(rig.skeleton));
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "io/core/pose_sequence.h"

namespace reenact::io {

struct JointRecipe {
  std::vector<std::pair<std::string, float>> terms;  // (rig joint name, weight)
};

struct RigMapping {
  std::string name;                  // "cmu_cgspeed", "bandai22", ... or "by_names"
  std::vector<JointRecipe> joints;   // 17, in H36M-17 order
  std::vector<std::string> missing;  // H36M joints the fallback could not find (by_names only)
};

// The table whose joint names all exist in `rig`, or map_by_names(rig) when none fits.
RigMapping find_rig_mapping(const Skeleton& rig);
// Built-in tables, by name; Error(kConfig) listing the known names when absent.
RigMapping rig_mapping(const std::string& name);
std::vector<std::string> rig_mapping_names();
// Fallback: matches common joint names (hip/upleg/thigh, knee/leg/shin, ...) case-insensitively.
// Throws Error(kInput) naming the unmapped H36M joints if a leg, arm or the pelvis is missing.
RigMapping map_by_names(const Skeleton& rig);

// H36M-17 sequence from a rig sequence; keeps fps, provenance and validity. Error(kInput) naming
// a rig joint the mapping needs but the skeleton lacks.
PoseSequence map_to_h36m(const PoseSequence& rig, const RigMapping& mapping);

}  // namespace reenact::io
