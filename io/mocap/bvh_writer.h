// BVH writer: any H36M-17 pose sequence (a video's pose track, a transfer, a sample, mapped mocap)
// as a BVH that Blender, MotionBuilder or a game engine imports.
//
// The rig: the 17 Human3.6M joints under their reenact names, pelvis the ROOT (3 position + 3
// rotation channels), every other joint 3 rotation channels, End Sites beyond the head, wrists and
// ankles. One rotation cannot place three bones whose angles to each other change (the pelvis's
// hips and spine, the thorax's neck and shoulders do in a video pose), so, as in CMU's rigs
// (LHipJoint, LeftShoulder), four link joints sit at the pelvis and thorax with zero offset, one
// per hip and shoulder bone: l_hip_link, r_hip_link, l_clavicle, r_clavicle. With them every
// position is reproduced exactly (after bone lengths are set to their medians).
//
// Rest pose: a T-pose facing +z (y up) or -y (z up), left = +x; offsets from the sequence's median
// bone lengths. Rotations: the pelvis from the spine direction and the hip line, the thorax from
// the neck direction and the shoulder line, every other joint the smallest rotation that turns its
// bone from where its parent carries it to where it is (so the twist follows the parent: no flips),
// Euler angles chosen frame to frame nearest to the previous ones.
//
//   BvhWriteReport r = write_bvh(track, "walk.bvh", {});   // cm, ZXY, y up
#pragma once

#include <cstdint>
#include <string>

#include "io/core/pose_sequence.h"

namespace reenact::io {

struct BvhWriteOptions {
  std::string unit = "cm";            // "cm" or "m": the file's length unit
  std::string rotation_order = "ZXY";  // the order the rotation channels are listed and composed in
  std::string up = "y";               // "y" (the BVH convention) or "z"
  void validate() const;              // Error(kConfig) naming the field and the choices
};

struct BvhWriteReport {
  int64_t frames = 0;
  int64_t interpolated = 0;     // invalid frames between valid ones: positions interpolated linearly
  int64_t held = 0;             // invalid frames before the first / after the last valid one: held
  double max_step_deg = 0;      // largest rotation of any joint between two frames (continuity)
};

// The sequence as the BVH holds it: invalid frames filled (interpolated, ends held), every bone at
// its median length along its own direction, from the pelvis out. Error(kInput) if no frame is valid.
PoseSequence bvh_normalized(const PoseSequence& body, BvhWriteReport* report = nullptr);

// Writes `body` (H36M-17, metres, y up) as BVH to `path` (atomically). Error(kInput) for another
// skeleton or no valid frame, Error(kOutput) when the file cannot be written.
BvhWriteReport write_bvh(const PoseSequence& body, const std::string& path, const BvhWriteOptions& options = {});

}  // namespace reenact::io
