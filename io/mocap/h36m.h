// Human3.6M 3-D poses as users hold them: VideoPose3D's data_3d_h36m.npz (its
// prepare_data_h36m.py), read without Python.
//
// Input: an .npz whose entry 'positions_3d' is a pickled dict (a 0-d '|O' array):
// subject ("S1", "S5", ...) → action ("Walking", "Walking 1", ...) → float32 or float64
// [T, 32, 3], the 32 Human3.6M points in metres, 50 Hz, world frame with z up. Pickle protocols
// 2-5 (numpy 1 and 2); nothing in the file is executed (io/mocap/detail/pickle.h).
//
// Output: one PoseSequence per (subject, action) key, sorted by subject then action in natural
// order (S1, S5, ..., S11; "Walking" before "Walking 1"), each with
//   skeleton  Skeleton::h36m17(): the 32 points at kH36m17From32
//   xyz       metres, y up: (x, y, z) → (x, z, −y), a −90° rotation about x. A rotation, not an
//             axis swap, so the frame stays right-handed and bone directions are not mirrored;
//             the Human3.6M floor (the x–y plane) becomes our x–z plane
//   fps       50, format "h36m", subject "S1"
//   action    the label without its take number: "Walking 1" → "Walking"; names are kept as the
//             file spells them ("WalkDog" and "WalkingDog" stay distinct)
//   source    "<path>:S1/Walking 1", the file and the raw key
// Errors: Error(kInput) naming the file and the key: no 'positions_3d', not a pickled dict of
// dicts, an entry that is not [T, 32, 3], a non-float dtype, a truncated or malformed pickle, a
// pickle naming a forbidden global.
//
//   std::vector<PoseSequence> takes = read_h36m_npz("data/data_3d_h36m.npz");
#pragma once

#include <array>
#include <string>
#include <vector>

#include "io/core/pose_sequence.h"

namespace reenact::io {

// kH36m17From32[j] = Human3.6M-32 index of our H36M-17 joint j.
inline constexpr std::array<int, 17> kH36m17From32 = {0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27};

std::vector<PoseSequence> read_h36m_npz(const std::string& path);

// "Walking 1" → "Walking", "SittingDown 2" → "SittingDown", "Posing" → "Posing": drops a trailing
// " <digits>" (the take number).
std::string h36m_action_label(const std::string& raw);

}  // namespace reenact::io
