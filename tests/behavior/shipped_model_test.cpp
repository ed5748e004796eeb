// The shipped default model (models/behavior/cmu.pt, trained on CMU clips only): it loads alone,
// and its transfers and flow samples of real motion are plausible bodies (bones keep their length,
// the body stays upright above the floor, it moves).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "behavior/reenactment.h"
#include "io/core/motion.h"
#include "io/mocap/motion_file.h"
#include "tests/support/test_support.h"

namespace reenact::behavior {
namespace {

struct Plausibility {
  double worst_bone_cv = 0;    // max over bones of std/mean of its length over frames
  double min_pelvis_m = 1e9, max_pelvis_m = 0;  // pelvis height above the target's floor
  double lowest_ankle_m = 1e9;
  double travel_m = 0;         // mean joint displacement between first and last frame
};

Plausibility check(const PoseSequence& s, float floor_m) {
  Plausibility p;
  const std::vector<float> len = bone_lengths(s);
  const int bones = static_cast<int>(len.size() / s.frames);
  for (int b = 0; b < bones; ++b) {
    double sum = 0, sq = 0;
    for (int64_t t = 0; t < s.frames; ++t) sum += len[t * bones + b], sq += len[t * bones + b] * len[t * bones + b];
    const double mean = sum / s.frames, var = std::max(0.0, sq / s.frames - mean * mean);
    p.worst_bone_cv = std::max(p.worst_bone_cv, std::sqrt(var) / mean);
  }
  for (int64_t t = 0; t < s.frames; ++t) {
    p.min_pelvis_m = std::min<double>(p.min_pelvis_m, s.at(t, h36m::kPelvis).y() - floor_m);
    p.max_pelvis_m = std::max<double>(p.max_pelvis_m, s.at(t, h36m::kPelvis).y() - floor_m);
    p.lowest_ankle_m = std::min<double>(
        p.lowest_ankle_m, std::min(s.at(t, h36m::kLAnkle).y(), s.at(t, h36m::kRAnkle).y()) - floor_m);
  }
  for (int j = 0; j < 17; ++j) p.travel_m += (s.at(s.frames - 1, j) - s.at(0, j)).norm() / 17;
  return p;
}

PoseSequence amc(const std::string& take) {
  return io::to_h36m(io::read_motion_file(test::data_file("cmu_mocap/asf_amc/" + take + ".amc"), {}).front());
}

TEST(ShippedBehaviorModel, TransfersAWalkToAnotherPersonPlausibly) {
  torch::set_num_threads(1);
  BehaviorModel m = load_behavior_model(default_model_path());
  ASSERT_TRUE(m.has_flow());
  const PoseSequence source = amc("02/02_01"), target = amc("01/01_01");
  const PoseSequence out = transfer(m, source, target, 40);
  const Plausibility p = check(out, floor_height_m(target));
  EXPECT_LT(p.worst_bone_cv, 1e-3);  // the target's bones, rigid (float32 rounding)
  // Raw output: bones drift (the model predicts joints freely), but stay human-sized on average.
  EXPECT_LT(check(transfer(m, source, target, 40, false), floor_height_m(target)).worst_bone_cv, 0.8);
  EXPECT_GT(p.min_pelvis_m, 0.5);
  EXPECT_LT(p.max_pelvis_m, 1.4);
  EXPECT_GT(p.lowest_ankle_m, -0.15);
  EXPECT_GT(p.travel_m, 0.2);  // a walk goes somewhere
}

TEST(ShippedBehaviorModel, FlowSamplesArePlausibleAndDiverse) {
  torch::set_num_threads(1);
  BehaviorModel m = load_behavior_model(default_model_path());
  const PoseSequence target = amc("01/01_01");
  const std::vector<PoseSequence> s = sample(m, target, 40, 5, SampleFrom::kFlow, 3);
  double spread = 0;
  for (const PoseSequence& x : s) {
    const Plausibility p = check(x, floor_height_m(target));
    EXPECT_LT(p.worst_bone_cv, 1e-3);
    EXPECT_GT(p.min_pelvis_m, 0.4);
    spread += (x.at(x.frames - 1, h36m::kRWrist) - s[0].at(s[0].frames - 1, h36m::kRWrist)).norm() / 4;
  }
  EXPECT_GT(spread, 0.05);  // different samples, different motions
}

}  // namespace
}  // namespace reenact::behavior
