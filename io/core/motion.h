// Motion maths on H36M-17 PoseSequences: resampling to another frame rate, body measures, and the
// canonical frame the behavior model sees (both ways).
//
// Canonical frame (why: poses from different captures and videos share no world frame, but the
// behavior model's z-scored input needs one): relative to a reference frame t0 of the sequence,
//   1. translate so the pelvis is above the origin at t0 and the floor is y = 0,
//   2. rotate about y so the person faces +z at t0 (facing = (l_hip - r_hip) x up),
//   3. scale about the origin so the body's stature is reference_stature_m.
// invert() maps model output back into the original world (a re-enactment lands where the target
// stood, facing where it faced, at its size). Mode kAbsolute is the paper's protocol: keep world
// coordinates as they are (Human3.6M shares one world frame), identity transform.
//
//   PoseSequence at25 = resample(seq, 25.0);
//   CanonicalTransform c = canonical_transform(at25, 0, {});
//   PoseSequence model_in = apply(c, at25);   ...   PoseSequence back = apply(c.inverse(), model_out);
#pragma once

#include <Eigen/Core>

#include "io/core/pose_sequence.h"

namespace reenact {

// Linear interpolation of joint positions at t = k / fps_out for every k with t <= the last
// source frame's time: duration is kept to within one output frame. Invalid source frames make
// the output frames next to them invalid. Error(kConfig) for fps_out <= 0.
PoseSequence resample(const PoseSequence& seq, double fps_out);

// Stature in metres of an H36M-17 body at frame t: leg (hip-knee-ankle, mean of both sides) +
// trunk (pelvis-thorax) + thorax-neck-head top, over 0.95 for the ankle's height above the floor.
// Pose-independent (bone lengths), so raised arms or crouching do not change it.
float stature_m(const PoseSequence& body, int64_t t);
// Median of stature_m over valid frames.
float median_stature_m(const PoseSequence& body);
// Height of the floor: the 5th percentile over valid frames of the lower ankle's height, minus a
// typical ankle height (0.08 m scaled by stature / 1.7 m).
float floor_height_m(const PoseSequence& body);
// Heading (radians about +y, 0 = facing +z, positive toward +x) from the hips at frame t.
float facing_heading_rad(const PoseSequence& body, int64_t t);

struct CanonicalOptions {
  enum class Mode { kCanonical, kAbsolute };
  Mode mode = Mode::kCanonical;
  bool normalize_scale = true;        // scale bodies to reference_stature_m (mixed capture sources)
  double reference_stature_m = 1.70;  // adult average; Human3.6M's subjects are 1.6-1.8 m
  void validate() const;              // Error(kConfig)
};

// p' = scale * R_y(-heading) * (p - origin). Composition and inverse are exact.
struct CanonicalTransform {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();  // world point that becomes (0, 0, 0)
  float heading_rad = 0.0f;                          // world heading that becomes 0 (facing +z)
  float scale = 1.0f;
  bool inverted = false;                             // true: the inverse map

  Eigen::Vector3f apply(const Eigen::Vector3f& p) const;
  CanonicalTransform inverse() const;
};

// Floor and stature of a whole sequence, measured once and shared by all its windows.
struct BodyMeasures {
  float floor_m = 0.0f;
  float stature_m = 1.7f;
};
BodyMeasures measure_body(const PoseSequence& body);

// The transform that puts frame t0 of an H36M-17 body into the canonical frame. The floor and
// stature are measured over the whole sequence, so every window of a clip shares them.
CanonicalTransform canonical_transform(const PoseSequence& body, int64_t t0, const CanonicalOptions& options);
CanonicalTransform canonical_transform(const PoseSequence& body, int64_t t0, const CanonicalOptions& options,
                                       const BodyMeasures& measures);
PoseSequence apply(const CanonicalTransform& transform, const PoseSequence& seq);

}  // namespace reenact
