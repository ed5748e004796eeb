// DeepMimic reference motions (xbpeng/DeepMimic data/motions/*.txt) → joint positions, by the
// forward kinematics of the character file that drives them (data/characters/humanoid3d.txt).
//
// In: a motion, JSON {"Loop": ..., "Frames": [[duration_s, values...], ...]}, and its character,
// JSON {"Skeleton": {"Joints": [...]}, "BodyDefs": [...]}. The frame layout follows the character's
// joints in order: root position (3, metres) and quaternion (w, x, y, z); then per joint a
// quaternion for "spherical", one angle in radians for "revolute", nothing for "fixed" (humanoid3d:
// 1 + 43 = 44 values). Rotations are local. Each joint sits at its parent's frame · T(Attach) ·
// R(AttachTheta, Rz·Ry·Rx) · R(joint), as in DeepMimic's cKinTree; a revolute joint turns about
// its local z axis, which DeepMimic fixes in code (the character file has no axis field).
// Out: a PoseSequence in the character's own skeleton ("deepmimic_<character file stem>"): its
// joints by name in file order, then end points taken from the collision bodies of BodyDefs
// (DeepMimic sizes: sphere Param0 = diameter, box Param0-2 = full extents):
//   "head_top"             top of the "neck" joint's body (humanoid3d: the head sphere, 0.28 m up),
//   "right_toe"/"left_toe" front-bottom edge of the ankle's box, front = the side the box is
//                          shifted to from the ankle (humanoid3d: +x, 0.13 m ahead, 0.05 m down).
// A site is left out when its joint or body is missing or has another shape. Metres, y up,
// right-handed; humanoid3d faces +x in its rest pose with its left towards -z.
//
// Frame rate: 1 / the most common frame duration (the last frame's duration is ignored: DeepMimic
// stores 0 there), rounded to a whole fps when within 0.1% (the files print 1/60 as 0.016666).
// A frame lasting k whole frame times (k = 2..10, within 0.1 frame; humanoid3d_roll frame 5 lasts
// 0.032666 s at 60 fps) is followed by k-1 poses interpolated between it and the next frame
// (slerp for rotations, lerp for positions and angles), which is how DeepMimic itself plays a
// motion back, so the output has a constant rate and more frames than the file. Any other
// duration is an error.
//
// Errors: Error(kInput) naming the file, and the frame and value where sensible, for a missing
// file, invalid JSON (with nlohmann's line and column), missing keys, unsupported joint types,
// a frame with the wrong number of values, non-numbers, a zero quaternion, an empty motion.
//
//   PoseSequence seq = read_deepmimic("humanoid3d_walk.txt", "characters/humanoid3d.txt");
//   PoseSequence h36m = map_to_h36m(seq, deepmimic_mapping());
#pragma once

#include <string>

#include "io/core/pose_sequence.h"
#include "io/mocap/rig_mapping.h"

namespace reenact::io {

// format = "deepmimic", source = motion_path, action = the motion's stem without the character
// prefix ("humanoid3d_walk" → "walk"), subject empty (the files do not say who was captured).
PoseSequence read_deepmimic(const std::string& motion_path, const std::string& skeleton_path);

// H36M-17 from the humanoid3d joints: hips, knees, ankles, shoulders, elbows, wrists by name;
// head_top = the head_top site; neck_nose = halfway between "neck" and head_top, because
// humanoid3d's neck joint is the head's pivot at the base of the neck, 2 cm below the shoulder
// line, where a neck_nose would make the H36M neck point down.
RigMapping deepmimic_mapping();

}  // namespace reenact::io
