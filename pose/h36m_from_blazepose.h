// The 33 BlazePose landmarks → the 17 Human3.6M joints of io/core/skeleton.h (h36m::Joint order), for
// image points (px) and world points (metres) alike, and the COCO-17 subset of BlazePose that
// MoveNet predicts. BlazePose's "left" is the person's left, as is ours: no side swap.
//
// Derivations (one place; every factor is a ratio of lengths along one line, so it holds in 2D
// projections as in 3D):
//   hips, knees, ankles, shoulders, elbows, wrists   copied: 23/24, 25/26, 27/28, 11/12, 13/14, 15/16
//   pelvis  P = (l_hip 23 + r_hip 24) / 2             H36M's pelvis is the midpoint of its hip joints
//   thorax  T = (l_shoulder 11 + r_shoulder 12) / 2   H36M's thorax sits at shoulder height, between them
//   spine   P + 0.476 · (T − P)                       H36M mean bones pelvis→spine ≈ 233 mm,
//                                                     spine→thorax ≈ 257 mm: 233 / 490 = 0.476
//   head centre  H = (nose 0 + (l_ear 7 + r_ear 8) / 2) / 2
//           the ear midpoint is on the head's axis at tragion height, the nose in front of it at
//           about the same height; their mean is steadier than either (ears are guessed in profile,
//           the nose flips with the face). For a 1.75 m adult H is ≈ 0.17 m above T (acromion
//           ≈ 0.818 × stature, tragion and nose tip ≈ 0.91–0.92 × stature).
//   neck_nose  T + 0.71 · (H − T)                     H36M thorax→neck_nose ≈ 121 mm: 121 / 170
//   head_top   T + 1.39 · (H − T)                     + neck_nose→head_top ≈ 115 mm: 236 / 170.
//           H36M's head_top is the end of its head segment (≈ 0.24 m above the thorax), not the
//           anatomical vertex (≈ 0.32 m); lifting networks trained on H36M expect its proportions.
//           The head is extrapolated along the neck (T → H) rather than from the eye/nose direction,
//           which has no "up" component in frontal 2D views; a bowed head therefore puts head_top
//           slightly in front of H36M's.
// The H36M bone lengths are the subject means commonly reported for S1, S5–S8; re-derive the
// factors when data_3d_h36m.npz is in ../shared/data.
// Visibility of a derived joint = the minimum over the landmarks it uses.
//
//   std::array<Eigen::Vector3f, 17> h36m = h36m_from_blazepose(pose.world_m);
#pragma once

#include <array>

#include <Eigen/Core>

namespace reenact::pose {

inline constexpr float kSpineFraction = 233.0f / 490.0f;  // from P towards T
inline constexpr float kNeckNoseFraction = 0.71f;         // from T towards H
inline constexpr float kHeadTopFraction = 1.39f;          // from T past H

// BlazePose indices used here.
namespace blazepose {
enum Landmark : int {
  kNose = 0, kLEye = 2, kREye = 5, kLEar = 7, kREar = 8, kLShoulder = 11, kRShoulder = 12, kLElbow = 13,
  kRElbow = 14, kLWrist = 15, kRWrist = 16, kLHip = 23, kRHip = 24, kLKnee = 25, kRKnee = 26, kLAnkle = 27,
  kRAnkle = 28, kCount = 33
};
}  // namespace blazepose

// kBlazePoseFromCoco[k] = BlazePose index of COCO-17 keypoint k (nose, eyes, ears, shoulders,
// elbows, wrists, hips, knees, ankles; left before right).
inline constexpr std::array<int, 17> kBlazePoseFromCoco = {0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28};

std::array<Eigen::Vector2f, 17> h36m_from_blazepose(const std::array<Eigen::Vector2f, 33>& image_px);
std::array<Eigen::Vector3f, 17> h36m_from_blazepose(const std::array<Eigen::Vector3f, 33>& world_m);
std::array<float, 17> h36m_visibility_from_blazepose(const std::array<float, 33>& visibility);

}  // namespace reenact::pose
