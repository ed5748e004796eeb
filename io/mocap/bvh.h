// BVH reader for any hierarchy: channel sets and rotation orders per joint, End Sites, forward
// kinematics to world positions, units detected (or given) and checked against a human's height.
//
// In: a .bvh file. Out: a PoseSequence in the file's own rig: one joint per ROOT/JOINT at its
// origin, plus one per End Site named "<parent>_end"; metres, y up (BVH's convention), fps from
// "Frame Time" unless overridden (the CMU salsa files claim 120 fps but are 60 fps).
// Translation channels replace the OFFSET of their joint (Bandai Namco writes both, equal).
//
//   PoseSequence rig = read_bvh("01_01.bvh");   // CMU cgspeed, 120 fps, auto units
#pragma once

#include <string>

#include "io/core/pose_sequence.h"

namespace reenact::io {

struct BvhOptions {
  // Length unit of the file: "auto" (choose m, cm, mm, inch or CMU's 0.45-inch unit so that the
  // rest-pose height is 1.4-2.1 m), one of those names, or metres per file unit as a number.
  std::string unit = "auto";
  double fps = 0.0;  // frame rate; 0 = 1 / "Frame Time" of the file
  void validate() const;
};

PoseSequence read_bvh(const std::string& path, const BvhOptions& options = {});

// Metres per unit for a unit name ("m", "cm", "mm", "inch", "cmu") or a positive number; Error(kConfig).
double unit_scale(const std::string& unit);

}  // namespace reenact::io
