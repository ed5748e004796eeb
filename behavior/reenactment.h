// Behavior transfer, sampling and encoding on PoseSequences (H36M-17, metres, any frame rate):
// the behavior model's public API for the pipeline.
//
// Every window the model sees is put in the canonical frame of its first frame, as in training
// (io/core/motion.h: pelvis above the origin, floor y = 0, facing +z, stature normalised), with the
// floor and stature of its whole sequence. Model output is mapped back with the inverse transform
// of the *start* posture, so a re-enactment begins exactly where the target stands, facing where it
// faces, at its size.
//
// Long sources (chaining): the source is cut into consecutive windows of seq_len frames (50 at
// 25 Hz = 2 s); window k's behavior code is decoded from the last posture the previous window
// produced (the target posture for k = 0), re-canonicalised, so the pieces join without a jump.
// Every source frame is re-enacted: the output has 1 + F frames for a source of F frames (at the
// model's rate). A remainder after the whole windows is re-enacted from the window that ends at
// the source's end, decoded from where the chain stands at that window's start: the chain is kept
// up to its end, the remainder's frames come from that decode, the 10 frames before the junction
// blend from one into the other. A source shorter than one window is read played forth and back
// to a window's length, and decoded for its own length. Sampling chains whole windows with fresh codes.
// Bones: the model predicts every joint's position freely, and over 50 autoregressive steps short
// bones (pelvis-hip, neck-head) drift in length (measured on the shipped model: up to ±50 %).
// With `rigid` (the default) each output frame is rebuilt from the pelvis outwards along the
// predicted bone directions with the target's bone lengths at its start posture; rigid = false
// returns the raw model output (what the evaluation scores).
// Inputs at another frame rate are resampled to the model's; invalid frames are filled by linear
// interpolation between the nearest valid ones. Error(kInput) for a non-H36M-17 sequence, a source
// of fewer than 2 frames, or a target frame out of range or without a pose.
//
//   BehaviorModel m = load_behavior_model("models/behavior/cmu.pt");
//   PoseSequence out = transfer(m, load_pose_sequence("dance.npz"), load_pose_sequence("me.npz"), 0);
#pragma once

#include <cstdint>
#include <vector>

#include "behavior/behavior_model.h"
#include "io/core/pose_sequence.h"

namespace reenact::behavior {

// Behavior code of one window: the posterior mean and log standard deviation, [latent_dim] each.
struct BehaviorCode {
  int64_t start_frame = 0;  // first frame of the window, at the model's frame rate
  std::vector<float> mu, logstd;
};

// The sequence as the model reads it: H36M-17 checked, resampled to model.fps, gaps filled.
PoseSequence prepare_sequence(const BehaviorModel& model, const PoseSequence& seq, const std::string& what);

// Codes of the windows starting at 0, stride, 2·stride, ... (stride 0 = seq_len) of a prepared sequence.
std::vector<BehaviorCode> encode(BehaviorModel& model, const PoseSequence& seq, int64_t stride = 0);

// The behavior of `source` performed from the posture of `target` at `target_frame` (frame index
// in the target's own frame rate).
PoseSequence transfer(BehaviorModel& model, const PoseSequence& source, const PoseSequence& target, int64_t target_frame,
                      bool rigid = true);

enum class SampleFrom { kPrior, kFlow };  // z ~ N(0, I), or z = T⁻¹(u), u ~ N(0, I) (needs a flow)

// `count` new behaviors from the posture of `target` at `target_frame`, each `windows` windows long.
std::vector<PoseSequence> sample(BehaviorModel& model, const PoseSequence& target, int64_t target_frame, int count,
                                 SampleFrom from, uint64_t seed, int windows = 1, bool rigid = true);

// Codes of the windows starting at the given frames of a prepared sequence.
std::vector<BehaviorCode> encode_at(BehaviorModel& model, const PoseSequence& prepared, const std::vector<int64_t>& starts);

// One decoded window: `length` frames of `code`, decoded from the output's posture at frame
// `from`, written to frames from + 1 .. from + length.
struct DecodeStep {
  std::vector<float> code;
  int64_t from = 0;
  int64_t length = 0;
};
// The steps in order from the target posture (frame 0 of the output).
PoseSequence decode_steps(BehaviorModel& model, const std::vector<DecodeStep>& steps, const PoseSequence& target,
                          int64_t target_frame, bool rigid = true);

// Decodes codes z (each [latent_dim]) one after another from the target posture (chaining as above).
PoseSequence decode_chain(BehaviorModel& model, const std::vector<std::vector<float>>& codes, const PoseSequence& target,
                          int64_t target_frame, bool rigid = true);

// Frames [first, first + count): each joint moved along its parent->joint direction so that the
// bone to its parent has lengths[joint] (the root stays). Parents must precede children.
void keep_bone_lengths(PoseSequence& seq, int64_t first, int64_t count, const std::vector<float>& lengths);

}  // namespace reenact::behavior
