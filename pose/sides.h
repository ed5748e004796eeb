// Left/right labels and depth over a whole track. The landmark model sometimes swaps the person's
// left and right, for the whole body or for one limb group (the legs of a person walking in
// profile, as they cross), and often together with its 3D interpretation mirrored in depth (at an
// oblique view the mirror pose explains the picture almost as well: the hip axis then turns
// 60–120°, not 180°). A body can do neither between two frames: true turns are continuous. So
// the decision is made offline over the whole track, not frame by frame. For each unbroken
// stretch of the track, Viterbi chooses per frame whether the model's labels are swapped and
// whether its depth is mirrored, minimising
//   Σ_t limb_motion(t-1 → t, given both frames' choices) + override_cost · #frames overridden,
// where limb_motion is the mean movement of a group's landmarks between consecutive frames in
// torso lengths, in the image and in 3D (world) alike, weighted by visibility and capped (one
// wild hand cannot decide), summed over the trunk (face, shoulders, hips), the arms and the legs:
// 16 states per frame (each group's labels, and the depth, which all share; one price per frame,
// since the model's mirror interpretation is one mistake). No early decision rules the rest: a
// choice is overridden only where that makes the whole stretch more continuous than trusting the
// model, and the model wins back
// wherever the evidence is even. (The earlier rule — swap when the hip and shoulder axes turn more
// than 120° in one frame, relative to the last corrected frame — missed flips at oblique angles
// and could lock a mirror in for the rest of the video.)
//
// The metric that sees both failures: a *side jump* is a pair of consecutive frames where a group
// is more continuous with one frame's labels swapped (by more than jump_margin torso lengths per
// landmark, for the left and the right landmarks alike — a limb that jumps alone onto the other
// one is a glitch a swap cannot mend); a *depth flip* likewise with the depth mirrored. Counted on
// the model's output and on the result.
//
//   SideReport r = finish_track(frames, tracker_options);  // decide on p.raw, re-smooth into p.landmarks
#pragma once

#include <cstdint>
#include <vector>

#include "pose/tracker.h"

namespace reenact::pose {

// BlazePose's left/right pairs (the person's left has the odd index from 1 on).
inline constexpr std::pair<int, int> kSidePairs[] = {{1, 4},   {2, 5},   {3, 6},   {7, 8},   {9, 10},  {11, 12},
                                                     {13, 14}, {15, 16}, {17, 18}, {19, 20}, {21, 22}, {23, 24},
                                                     {25, 26}, {27, 28}, {29, 30}, {31, 32}};

// The three groups decided on their own.
enum SideGroup : int { kTrunk = 0, kArms = 1, kLegs = 2, kSideGroupCount = 3 };
SideGroup side_group(int pair_index);  // of kSidePairs[pair_index]: trunk = face, shoulders, hips
const char* to_string(SideGroup g);

// Every pair of the groups in `groups` (bit g = group g) exchanged: image, world, visibility, presence.
void swap_sides(PoseLandmarks& landmarks, unsigned groups = (1u << kSideGroupCount) - 1);
// The depth mirror: world z and image z (both relative to the hip centre) negated.
void mirror_depth(PoseLandmarks& landmarks);

// Motion of one group (all landmarks when group < 0) from frame a to frame b, under the four
// hypotheses about b relative to a: labels swapped or not, depth mirrored or not.
struct LimbMotion {
  double cost[2][2] = {{0, 0}, {0, 0}};  // [swapped][depth mirrored], torso lengths per landmark
  bool each_side_closer_swapped = false; // the left and the right landmarks both closer swapped
  bool valid = false;                    // enough visible landmarks in both frames
  double same() const { return cost[0][0]; }
  double swapped() const { return std::min(cost[1][0], cost[1][1]); }
  double unswapped() const { return std::min(cost[0][0], cost[0][1]); }
};
LimbMotion limb_motion(const PoseLandmarks& a, const PoseLandmarks& b, int group = -1);

struct SideContinuity {
  int64_t pairs = 0;            // consecutive found frames compared
  int64_t jumps = 0;            // side jumps (see above)
  int64_t depth_flips = 0;      // depth flips
  double mean_motion = 0.0;     // mean limb motion as labelled (torso lengths per frame)
  double mean_mirrored = 0.0;   // the same with one frame's labels swapped
};
// landmarks[t] is used where not null; null (no pose) breaks the chain.
SideContinuity side_continuity(const std::vector<const PoseLandmarks*>& landmarks, double jump_margin);

struct SideDecision {
  unsigned swapped = 0;         // bit g: swap the labels of group g
  bool depth_mirrored = false;  // mirror the depth back
};
// Per frame, from frames[t].raw where frames[t].found.
std::vector<SideDecision> decide_sides(const std::vector<FramePose>& frames, double override_cost);

struct SideReport {
  int64_t swapped_frames = 0;     // frames where reenact swapped some of the model's labels
  int64_t swapped[kSideGroupCount] = {0, 0, 0};  // per group
  int64_t depth_mirrored_frames = 0;  // frames whose depth reenact mirrored back
  SideContinuity model;           // on the model's labels (raw)
  SideContinuity output;          // on the result
};

// The offline end of tracking: with options.keep_sides, the side and depth decision on every
// frame's raw landmarks (applied to raw); then, with options.smoothing, the smoothing run again
// on raw into landmarks (without smoothing, landmarks = raw). Frames without a pose are left alone.
SideReport finish_track(std::vector<FramePose>& frames, const TrackerOptions& options);

}  // namespace reenact::pose
