// Checks shared by the motion-reader tests (asf_amc_test, deepmimic_test): rigid bones, standing
// frames with height, grounding and left/right facts, the H36M mapping table, and the file fixture
// with its expected-error check.
//
//   const BodyFacts f = body_facts(rig, map_to_h36m(rig, mapping), {{"ltibia", "lfoot"}, {"rtibia", "rfoot"},
//                                                                   "ltoes", "rtoes"});
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "io/core/pose_sequence.h"
#include "io/mocap/rig_mapping.h"
#include "io/core/skeleton.h"
#include "tests/support/test_support.h"

namespace reenact::test {

// The largest change of any bone's length over the clip, metres (0 for a rigid skeleton).
float max_bone_drift_m(const PoseSequence& seq);

// Standing frames: trunk upright (thorax above pelvis within 25 deg), and the lower foot is a
// planted stance foot: it moves < 0.5 m/s and its leg is nearly straight. The ground is that
// foot's lowest point, so uneven terrain (CMU 03_xx) and single support (running) count too. Facing
// comes from the feet (ankle -> toe tip), independent of the left/right labels it checks.
struct BodyFacts {
  std::vector<int64_t> standing;
  float height_m = 0;        // median head_top above the stance foot's lowest point
  float lowest_is_foot = 0;  // fraction of standing frames whose lowest joint is a foot joint
  float left_on_left = 0;    // fraction with (l_hip - r_hip)·(facing × up) < 0, i.e. left of the right
  float shoulders_on_left = 0;
  int sided = 0;  // upright frames whose feet agree on the facing (the side checks use these)
};

struct FootJoints {
  std::vector<std::string> left, right;  // rig joints of each foot; the lowest is its contact (ties: the first)
  std::string left_toe, right_toe;       // toe tips, for facing (from the H36M ankle)
};

// rig: the reader's own skeleton; body: map_to_h36m of it.
BodyFacts body_facts(const PoseSequence& rig, const PoseSequence& body, const FootJoints& feet);

// Every term of the mapping names a joint of `rig` and each H36M joint's weights sum to one. Fatal
// (ASSERT) when the table does not have 17 entries: call it inside ASSERT_NO_FATAL_FAILURE.
void expect_mapping_names_rig_joints(const io::RigMapping& mapping, const Skeleton& rig);

// Runs `read`, expects Error(kInput) whose message has every part.
void expect_input_error(const std::function<void()>& read, std::initializer_list<std::string> parts);

// A fixture with a temporary folder to write (broken) input files into.
class MotionFilesTest : public ::testing::Test {
 protected:
  // Writes `text` to `name` in the temporary folder; returns its path.
  std::string write(const std::string& name, const std::string& text);
  // The whole file, as bytes.
  static std::string slurp(const std::string& path);
  TempDir tmp_;
};

}  // namespace reenact::test
