// CMU / Acclaim ASF+AMC motion capture: an ASF skeleton (bone directions, lengths, axes, DOFs,
// hierarchy) and an AMC motion (per-frame DOF values) → joint positions by forward kinematics.
//
// In: an .asf and an .amc of the same subject (CMU: `:FULLY-SPECIFIED`, `:DEGREES`, 120 fps; the
// files do not store the frame rate, so the caller passes it).
// Out: a PoseSequence in the rig's own skeleton, named "cmu_asf": joint 0 "root" (the AMC root
// position), then one joint per ASF bone, named after the bone and placed at the bone's END point,
// parents before children (depth-first along `:hierarchy`). So joint "lfemur" is the left knee,
// "ltibia" the left ankle, "lhipjoint" the left hip centre, "lclavicle" the left shoulder,
// "lradius" the left wrist. Positions in metres, y up (CMU's ASF is y-up already), right-handed;
// CMU subjects face +z in the rest pose with their left towards +x.
//
// Units: an Acclaim length L is L / (":units length" factor) inches, so metres = L / f · 0.0254
// (CMU: f = 0.45, one unit = 5.644 cm; the file does not say "inches", CMU's convention does).
// Checked on the data: the head bone's end stands 1.53–1.60 m above the stance foot (subjects 01,
// 02, 03), thighs are 0.40–0.43 m. Angles follow the ASF `angle` unit for the ASF and `:DEGREES` /
// `:RADIANS` in the AMC header for the AMC.
//
// Kinematics (Acclaim spec): C = rotation from the bone's `axis` angles composed in the order
// its letters give (XYZ: C = Rz·Ry·Rx, x applied first), M = the bone's DOF rotations composed
// likewise in the order the `dof` line lists them, L = C·M·C⁻¹, global rotation G = G_parent·L,
// and end = parent end + G·direction·length. The root uses its `orientation` and `axis` lines
// and the AMC TX TY TZ as its absolute position (the ASF `position`, 0 0 0 in every CMU file, is
// checked but not added: a fully specified AMC gives the root's position, not an offset).
//
// Errors: Error(kInput) naming the file, line and problem for a missing file, unknown section
// content, an unknown or repeated bone in a frame, too few / too many values, non-numbers, NaN,
// bones missing from a frame (including a truncated last frame), an empty motion.
//
//   PoseSequence seq = read_asf_amc("cmu/01/01.asf", "cmu/01/01_01.amc");   // 2751 frames, 31 joints
//   PoseSequence h36m = map_to_h36m(seq, cmu_asf_mapping());
#pragma once

#include <string>

#include "io/core/pose_sequence.h"
#include "io/mocap/rig_mapping.h"

namespace reenact::io {

// fps: the capture rate, which AMC files do not record (CMU: 120 Hz, except subjects 60/61 at 60).
// format = "asf/amc", source = amc_path, subject = the ASF file's stem (CMU: "01").
PoseSequence read_asf_amc(const std::string& asf_path, const std::string& amc_path, double fps = 120.0);

// H36M-17 from the "cmu_asf" joints, as for CMU in BVH ("cmu_cgspeed"): hips = hipjoint ends,
// knees = femur ends, ankles = tibia ends, shoulders = clavicle ends, elbows = humerus ends,
// wrists = radius ends (CMU's "wrist" bone is the base of the hand), neck_nose = upperneck end
// (skull base), head_top = head end.
RigMapping cmu_asf_mapping();

}  // namespace reenact::io
