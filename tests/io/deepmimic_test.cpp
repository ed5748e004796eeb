// DeepMimic reading on every humanoid3d clip of ../shared/data: frame counts and rates as
// MANIFEST.tsv records them, rigid bones, human heights, feet lowest, left on the left; forward
// kinematics by hand on a four-joint character; one test per malformed-input path.
#include "io/mocap/deepmimic.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>

#include "io/core/error.h"
#include "tests/support/motion_checks.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

using namespace h36m;
using nlohmann::json;
using test::body_facts;
using test::BodyFacts;
using test::max_bone_drift_m;

struct Clip {
  const char* name;  // "walk" for humanoid3d_walk.txt
  int64_t frames;    // in the file (MANIFEST.tsv)
  double fps;        // MANIFEST.tsv
  bool stands;       // has upright frames with a planted, straight stance leg
};

std::string motion(const std::string& clip) { return test::data_file("deepmimic_motions/humanoid3d_" + clip + ".txt"); }
std::string character() { return test::data_file("deepmimic_motions/characters/humanoid3d.txt"); }

class DeepMimicClip : public ::testing::TestWithParam<Clip> {};

TEST_P(DeepMimicClip, RigidHumanUprightGroundedAndLeftOnTheLeft) {
  const Clip clip = GetParam();
  const PoseSequence rig = io::read_deepmimic(motion(clip.name), character());
  // humanoid3d_roll's frame 5 lasts two frame times: one interpolated pose is added (header).
  EXPECT_EQ(rig.frames, clip.frames + (std::string(clip.name) == "roll" ? 1 : 0));
  EXPECT_DOUBLE_EQ(rig.fps, clip.fps);
  EXPECT_EQ(rig.joints(), 15 + 3);  // 15 joints (characters/humanoid3d.txt) + head_top and toes
  EXPECT_EQ(rig.action, clip.name);
  EXPECT_EQ(rig.format, "deepmimic");
  const float drift = max_bone_drift_m(rig);
  EXPECT_LE(drift, 1e-3f);

  const PoseSequence body = io::map_to_h36m(rig, io::deepmimic_mapping());
  // Pose-independent stature: ankle height + leg + trunk + thorax to head top (rest ankle: 5 cm).
  auto len = [&](int a, int b) { return (body.at(0, a) - body.at(0, b)).norm(); };
  const float chain =
      0.05f + len(kLAnkle, kLKnee) + len(kLKnee, kLHip) + len(kPelvis, kThorax) + len(kThorax, kHeadTop);
  EXPECT_GT(chain, 1.4f);
  EXPECT_LT(chain, 2.1f);
  // Each foot: toe site, then ankle (a tie goes to the toe).
  const BodyFacts f =
      body_facts(rig, body, {{"left_toe", "left_ankle"}, {"right_toe", "right_ankle"}, "left_toe", "right_toe"});
  std::cout << clip.name << ": " << rig.frames << " frames at " << rig.fps << " fps, height " << f.height_m
            << " m over " << f.standing.size() << " standing frames (chain " << chain << " m), left on the left in "
            << f.left_on_left * 100 << "% of " << f.sided << ", max bone drift " << drift * 1e3f << " mm\n";
  if (clip.stands || f.sided >= 5) {  // crawl is on all fours: never upright
    EXPECT_GE(f.sided, 5);
    EXPECT_GT(f.left_on_left, 0.95f);
    EXPECT_GT(f.shoulders_on_left, 0.95f);
  }
  // crawl (on all fours), run (no frame with a planted straight leg at 30 fps) and stealthy_walk
  // (knees bent throughout) have no standing frame to measure; their chain height is checked above.
  if (!clip.stands) return;
  ASSERT_GE(f.standing.size(), 3u) << "no standing frames found";
  EXPECT_GT(f.height_m, 1.4f);
  EXPECT_LT(f.height_m, 2.1f);
  EXPECT_GT(f.lowest_is_foot, 0.95f) << "in standing frames a foot point should be the lowest (y up)";
}

INSTANTIATE_TEST_SUITE_P(Humanoid3d, DeepMimicClip,
                         ::testing::Values(Clip{"backflip", 29, 16, true}, Clip{"cartwheel", 164, 60, true},
                                           Clip{"crawl", 177, 60, false}, Clip{"dance_a", 98, 60, true},
                                           Clip{"dance_b", 153, 60, true}, Clip{"dance_spin", 122, 120, true},
                                           Clip{"getup_facedown", 183, 60, true}, Clip{"getup_faceup", 227, 60, true},
                                           Clip{"jog", 26, 30, true}, Clip{"jump", 107, 60, true},
                                           Clip{"kick", 47, 30, true}, Clip{"punch", 65, 30, true},
                                           Clip{"roll", 121, 60, true}, Clip{"run", 25, 30, false},
                                           Clip{"sideflip", 40, 16, true}, Clip{"spin", 107, 24, true},
                                           Clip{"spinkick", 78, 60, true}, Clip{"stealthy_walk", 97, 24, false},
                                           Clip{"walk", 39, 30, true}, Clip{"zombie_walk", 102, 60, true}),
                         [](const auto& info) { return std::string(info.param.name); });

// Where the character walks, it walks the way its toe sites point: confirms the facing used above
// (and which side of the foot box is its front).
TEST(DeepMimic, WalkersMoveTheWayTheirToesPoint) {
  for (const char* clip : {"walk", "zombie_walk", "stealthy_walk", "jog"}) {
    SCOPED_TRACE(clip);
    const PoseSequence rig = io::read_deepmimic(motion(clip), character());
    const int lt = rig.skeleton.index_of("left_toe"), rt = rig.skeleton.index_of("right_toe");
    const int la = rig.skeleton.index_of("left_ankle"), ra = rig.skeleton.index_of("right_ankle");
    Eigen::Vector3f travel = rig.at(rig.frames - 1, 0) - rig.at(0, 0);
    travel.y() = 0;
    ASSERT_GT(travel.norm(), 0.3f);
    int agree = 0;
    for (int64_t t = 0; t < rig.frames; ++t)
      agree += travel.dot((rig.at(t, lt) - rig.at(t, la)) + (rig.at(t, rt) - rig.at(t, ra))) > 0;
    EXPECT_GT(agree, 0.9 * rig.frames);
  }
}

// Four joints with hand-computed positions. Frame 0: root at (1, 2, 3); "neck" (spherical) at
// attach (0, 1, 0) turned Rz(90); "elbow" (revolute, about local z) at attach (1, 0, 0) turned
// 90 deg; "wrist" (fixed) at attach (0, 0.5, 0). Frame 1: everything zero but the root, turned
// Ry(90) by the quaternion (w, x, y, z) = (cos 45, 0, sin 45, 0). Frames last 0.5 s (2 fps) but
// frame 1, which lasts 1 s.
json tiny_character() {
  auto joint = [](int id, const char* name, const char* type, int parent, double x, double y, double z) {
    return json{{"ID", id},     {"Name", name}, {"Type", type},      {"Parent", parent},  {"AttachX", x},
                {"AttachY", y}, {"AttachZ", z}, {"AttachThetaX", 0}, {"AttachThetaY", 0}, {"AttachThetaZ", 0}};
  };
  json c;
  c["Skeleton"]["Joints"] = {joint(0, "root", "none", -1, 0, 0, 0), joint(1, "neck", "spherical", 0, 0, 1, 0),
                             joint(2, "elbow", "revolute", 1, 1, 0, 0), joint(3, "wrist", "fixed", 2, 0, 0.5, 0)};
  // The neck's body: a sphere of diameter 0.2 centred 0.1 above the joint → head_top 0.2 above it.
  c["BodyDefs"] = {json{{"ID", 0},
                        {"Name", "root"},
                        {"Shape", "sphere"},
                        {"AttachX", 0},
                        {"AttachY", 0},
                        {"AttachZ", 0},
                        {"Param0", 0.1},
                        {"Param1", 0.1},
                        {"Param2", 0.1}},
                   json{{"ID", 1},
                        {"Name", "neck"},
                        {"Shape", "sphere"},
                        {"AttachX", 0},
                        {"AttachY", 0.1},
                        {"AttachZ", 0},
                        {"Param0", 0.2},
                        {"Param1", 0.2},
                        {"Param2", 0.2}}};
  return c;
}

json tiny_motion() {
  const double h = std::sqrt(0.5);
  json m;
  m["Loop"] = "none";
  m["Frames"] = {{0.5, 1, 2, 3, 1, 0, 0, 0, h, 0, 0, h, 1.5707963267948966},
                 {1.0, 0, 0, 0, h, 0, h, 0, 1, 0, 0, 0, 0},  // lasts two frame times
                 {0.5, 2, 0, 0, h, 0, h, 0, 1, 0, 0, 0, 0},
                 {0.0, 2, 0, 0, h, 0, h, 0, 1, 0, 0, 0, 0}};
  return m;
}

class DeepMimicFiles : public test::MotionFilesTest {
 protected:
  void expect_input_error(const std::string& motion_path, const std::string& character_path,
                          std::initializer_list<std::string> parts) {
    test::expect_input_error([&] { io::read_deepmimic(motion_path, character_path); }, parts);
  }
  // A real clip with one frame changed by `edit`.
  std::string edited_walk(const std::string& name, const std::function<void(json&)>& edit) {
    json m = json::parse(slurp(motion("walk")));
    edit(m);
    return write(name, m.dump());
  }
};

TEST_F(DeepMimicFiles, HandComputedForwardKinematics) {
  const PoseSequence s =
      io::read_deepmimic(write("tiny_walk.txt", tiny_motion().dump()), write("tiny.txt", tiny_character().dump()));
  ASSERT_EQ(s.joints(), 5);
  EXPECT_EQ(s.skeleton.joints(), (std::vector<std::string>{"root", "neck", "elbow", "wrist", "head_top"}));
  EXPECT_EQ(s.skeleton.parents(), (std::vector<int>{-1, 0, 1, 2, 1}));
  EXPECT_DOUBLE_EQ(s.fps, 2.0);
  ASSERT_EQ(s.frames, 5);  // the 1 s frame is split in two
  EXPECT_EQ(s.action, "walk");
  auto near = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return (a - b).norm() < 1e-5f; };
  // Frame 0: neck = (1,2,3) + (0,1,0); elbow = neck + Rz(90)(1,0,0); wrist = elbow + Rz(180)(0,0.5,0);
  // head_top = neck + Rz(90)(0,0.2,0).
  EXPECT_TRUE(near(s.at(0, 0), {1, 2, 3}));
  EXPECT_TRUE(near(s.at(0, 1), {1, 3, 3}));
  EXPECT_TRUE(near(s.at(0, 2), {1, 4, 3})) << s.at(0, 2).transpose();
  EXPECT_TRUE(near(s.at(0, 3), {1, 3.5f, 3})) << s.at(0, 3).transpose();
  EXPECT_TRUE(near(s.at(0, 4), {0.8f, 3, 3})) << s.at(0, 4).transpose();
  // Frame 1: root Ry(90) maps x to -z.
  EXPECT_TRUE(near(s.at(1, 2), {0, 1, -1})) << s.at(1, 2).transpose();
  EXPECT_TRUE(near(s.at(1, 3), {0, 1.5f, -1}));
  EXPECT_TRUE(near(s.at(1, 4), {0, 1.2f, 0}));
  // Frame 2 is interpolated halfway to the last keyframe: root at (1, 0, 0), same rotation.
  EXPECT_TRUE(near(s.at(2, 0), {1, 0, 0})) << s.at(2, 0).transpose();
  EXPECT_TRUE(near(s.at(2, 2), {1, 1, -1}));
  EXPECT_TRUE(near(s.at(3, 0), {2, 0, 0}));
}

TEST_F(DeepMimicFiles, RealCharacterSitesSitOnItsBodies) {
  // humanoid3d: the head sphere (diameter 0.205) is 0.175 above the neck joint; the foot box
  // (0.177 x 0.055 x 0.09) is centred at (0.045, -0.0225, 0) from the ankle.
  const PoseSequence s = io::read_deepmimic(write("humanoid3d_rest.txt", R"({"Frames": [[0.1, 0, 1, 0, 1, 0, 0, 0,
      1, 0, 0, 0,  1, 0, 0, 0,  1, 0, 0, 0,  0,  1, 0, 0, 0,  1, 0, 0, 0,  0,
      1, 0, 0, 0,  0,  1, 0, 0, 0,  1, 0, 0, 0,  0]]})"),
                                        character());
  auto at = [&](const char* j) { return s.at(0, s.skeleton.index_of(j)); };
  EXPECT_NEAR((at("head_top") - at("neck")).y(), 0.175 + 0.1025, 1e-5);
  EXPECT_NEAR((at("right_toe") - at("right_ankle")).x(), 0.045 + 0.0885, 1e-5);
  EXPECT_NEAR((at("right_toe") - at("right_ankle")).y(), -0.0225 - 0.0275, 1e-5);
  EXPECT_GT(at("right_hip").z(), at("left_hip").z());                     // facing +x, the right side is +z
  EXPECT_NEAR(at("head_top").y() - at("right_toe").y(), 1.618961, 1e-5);  // rest-pose stature: sum of the offsets
}

TEST_F(DeepMimicFiles, MissingFilesAreInputErrorsNamingTheFile) {
  expect_input_error(tmp_.file("nope.txt"), character(), {"nope.txt", "no such file"});
  expect_input_error(motion("walk"), tmp_.file("nochar.txt"), {"nochar.txt", "no such file"});
}

TEST_F(DeepMimicFiles, TruncatedJsonNamesFileAndLine) {
  const std::string text = slurp(motion("walk"));
  expect_input_error(write("cut.txt", text.substr(0, text.size() / 2)), character(),
                     {"cut.txt", "not valid JSON", "line"});
}

TEST_F(DeepMimicFiles, NanIsNotValidJson) {
  std::string text = slurp(motion("walk"));
  text.replace(text.find("0.8475320000"), 12, "NaN");
  expect_input_error(write("nan.txt", text), character(), {"nan.txt", "not valid JSON", "line 5"});
}

TEST_F(DeepMimicFiles, WrongNumberOfValuesNamesFrame) {
  const std::string p = edited_walk("short.txt", [](json& m) { m["Frames"][3].erase(43); });
  expect_input_error(p, character(), {"short.txt", "frame 3 of 39", "has 43 values", "needs 44"});
}

TEST_F(DeepMimicFiles, NonNumberNamesFrameAndValue) {
  const std::string p = edited_walk("word.txt", [](json& m) { m["Frames"][7][12] = "abc"; });
  expect_input_error(p, character(), {"word.txt", "frame 7 of 39, value 12", "\"abc\" is not a number"});
}

TEST_F(DeepMimicFiles, EmptyMotionIsAnError) {
  expect_input_error(write("empty.txt", R"({"Loop": "wrap", "Frames": []})"), character(), {"empty.txt", "empty"});
  expect_input_error(write("noframes.txt", R"({"Loop": "wrap"})"), character(), {"noframes.txt", "no \"Frames\""});
}

TEST_F(DeepMimicFiles, ZeroQuaternionIsAnError) {
  const std::string p = edited_walk("zeroq.txt", [](json& m) {
    for (int k = 12; k < 16; ++k) m["Frames"][2][k] = 0.0;  // the neck's quaternion
  });
  expect_input_error(p, character(), {"zeroq.txt", "frame 2", "'neck'", "zero length"});
}

TEST_F(DeepMimicFiles, IrregularFrameDurationIsAnError) {
  const std::string p = edited_walk("uneven.txt", [](json& m) { m["Frames"][4][0] = 0.05; });  // 1.5 frame times
  expect_input_error(p, character(), {"uneven.txt", "frame 4 lasts 0.05", "not a whole number"});
}

TEST_F(DeepMimicFiles, MalformedCharacterIsAnError) {
  json c = json::parse(slurp(character()));
  c["Skeleton"]["Joints"][4]["Type"] = "planar";
  expect_input_error(motion("walk"), write("planar.txt", c.dump()),
                     {"planar.txt", "joint 4 ('right_knee')", "unsupported joint type 'planar'"});
  c = json::parse(slurp(character()));
  c["Skeleton"]["Joints"][5]["Parent"] = 7;
  expect_input_error(motion("walk"), write("parent.txt", c.dump()),
                     {"parent.txt", "joint 5 ('right_ankle')", "parent 7"});
  expect_input_error(motion("walk"), write("notchar.txt", R"({"Frames": []})"), {"notchar.txt", "no \"Skeleton\""});
}

TEST(DeepMimicMapping, TableNamesOnlyRigJointsAndWeightsSumToOne) {
  const PoseSequence rig = io::read_deepmimic(motion("walk"), character());
  const io::RigMapping m = io::deepmimic_mapping();
  ASSERT_NO_FATAL_FAILURE(test::expect_mapping_names_rig_joints(m, rig.skeleton));
  const PoseSequence b = io::map_to_h36m(rig, m);
  for (int64_t t = 0; t < b.frames; ++t) {  // upright walker: the head chain goes up
    EXPECT_GT(b.at(t, kNeckNose).y(), b.at(t, kThorax).y() + 0.05f);
    EXPECT_GT(b.at(t, kHeadTop).y(), b.at(t, kNeckNose).y() + 0.05f);
  }
}

}  // namespace
}  // namespace reenact
