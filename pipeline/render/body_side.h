// Body sides from joint names, for any skeleton (H36M-17, CMU ASF, BVH rigs, Mixamo, Biped, ...):
// which side a joint is on, per joint with inheritance, and the mirrored left/right joint pairs.
// skeleton_render colours bones by side and takes the facing direction from the mirrored pairs.
//
//   body_side("mixamorig:LeftUpLeg") == BodySide::kLeft;  body_side("lowerback") == BodySide::kCentre
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "io/core/skeleton.h"

namespace reenact::pipeline {

// Which side of the body a joint is on, from its name: tokens "l"/"left" vs "r"/"right" after splitting
// on separators and camelCase ("l_hip", "LeftUpLeg", "mixamorig:RightArm", "Bip01 L Thigh", "thigh_r",
// "lShldr"), or a glued l/r before a body-part word ("lfemur", "rradius"; "lowerback" stays centre).
enum class BodySide { kCentre, kLeft, kRight };
BodySide body_side(const std::string& joint_name);
// Per joint; a joint without a side of its own inherits its parent's (a nameless toe tip of a left foot).
std::vector<BodySide> body_sides(const Skeleton& skeleton);

// (left, right) joints whose names match once the side is removed; hips and shoulders only when
// the skeleton has them (hands and feet swing, the trunk shows where the body faces).
std::vector<std::pair<int, int>> mirrored_pairs(const Skeleton& skeleton);

}  // namespace reenact::pipeline
