// ASF/AMC reading on every CMU clip of ../shared/data: frame counts as MANIFEST.tsv records them,
// rigid bones, human heights, feet on the floor, y up, left on the left; forward kinematics by hand
// on a two-bone rig; one test per malformed-input path.
#include "io/mocap/asf_amc.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>

#include "io/core/error.h"
#include "tests/support/motion_checks.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using namespace h36m;
using test::body_facts;
using test::BodyFacts;
using test::max_bone_drift_m;

struct Clip {
  const char* name;  // "01_01"
  int64_t frames;    // MANIFEST.tsv (counted outside reenact)
};

std::string asf_of(const std::string& clip) {
  const std::string s = clip.substr(0, 2);
  return test::data_file("cmu_mocap/asf_amc/" + s + "/" + s + ".asf");
}
std::string amc_of(const std::string& clip) {
  return test::data_file("cmu_mocap/asf_amc/" + clip.substr(0, 2) + "/" + clip + ".amc");
}

class AsfAmcClip : public ::testing::TestWithParam<Clip> {};

TEST_P(AsfAmcClip, RigidHumanUprightGroundedAndLeftOnTheLeft) {
  const Clip clip = GetParam();
  const PoseSequence rig = io::read_asf_amc(asf_of(clip.name), amc_of(clip.name));
  EXPECT_EQ(rig.frames, clip.frames);
  EXPECT_EQ(rig.joints(), 31);  // root + 30 bones (data README)
  EXPECT_EQ(rig.format, "asf/amc");
  EXPECT_EQ(rig.subject, std::string(clip.name).substr(0, 2));
  EXPECT_DOUBLE_EQ(rig.fps, 120.0);
  const float drift = max_bone_drift_m(rig);
  EXPECT_LE(drift, 1e-3f);

  const PoseSequence body = io::map_to_h36m(rig, io::cmu_asf_mapping());
  const BodyFacts f =
      body_facts(rig, body, {{"ltibia", "lfoot", "ltoes"}, {"rtibia", "rfoot", "rtoes"}, "ltoes", "rtoes"});
  ASSERT_GE(f.standing.size(), 5u) << "no standing frames found";
  EXPECT_GT(f.height_m, 1.4f);
  EXPECT_LT(f.height_m, 2.1f);
  EXPECT_GT(f.lowest_is_foot, 0.95f) << "in standing frames a foot joint should be the lowest (y up)";
  EXPECT_GE(f.sided, 50);
  EXPECT_GT(f.left_on_left, 0.95f);
  EXPECT_GT(f.shoulders_on_left, 0.95f);
  // y up: the mean standing body is ordered head > thorax > pelvis > knee > ankle along +y.
  float head = 0, thorax = 0, pelvis = 0, knee = 0, ankle = 0;
  for (int64_t t : f.standing) {
    head += body.at(t, kHeadTop).y(), thorax += body.at(t, kThorax).y(), pelvis += body.at(t, kPelvis).y();
    knee += body.at(t, kLKnee).y() + body.at(t, kRKnee).y(), ankle += body.at(t, kLAnkle).y() + body.at(t, kRAnkle).y();
  }
  EXPECT_TRUE(head > thorax && thorax > pelvis && 2 * pelvis > knee && knee > ankle);
  // Sides are paired: left and right femur, tibia and humerus lengths agree within 2 cm.
  for (const auto& [l, r] : {std::pair{"lfemur", "rfemur"}, {"ltibia", "rtibia"}, {"lhumerus", "rhumerus"}}) {
    const int li = rig.skeleton.index_of(l), ri = rig.skeleton.index_of(r);
    const float dl = (rig.at(0, li) - rig.at(0, rig.skeleton.parent(li))).norm();
    const float dr = (rig.at(0, ri) - rig.at(0, rig.skeleton.parent(ri))).norm();
    EXPECT_NEAR(dl, dr, 0.02f) << l << " vs " << r;
  }
  std::cout << clip.name << ": " << rig.frames << " frames, height " << f.height_m << " m over " << f.standing.size()
            << " standing frames, left on the left in " << f.left_on_left * 100 << "% of " << f.sided
            << ", max bone drift " << drift * 1e3f << " mm\n";
}

INSTANTIATE_TEST_SUITE_P(Cmu, AsfAmcClip,
                         ::testing::Values(Clip{"01_01", 2751}, Clip{"02_01", 343}, Clip{"02_02", 298},
                                           Clip{"02_03", 173}, Clip{"02_04", 483}, Clip{"02_05", 1854},
                                           Clip{"02_06", 2235}, Clip{"02_07", 2251}, Clip{"02_08", 1500},
                                           Clip{"02_09", 1033}, Clip{"02_10", 2645}, Clip{"03_01", 432},
                                           Clip{"03_02", 365}),
                         [](const auto& info) { return std::string("c") + info.param.name; });

// Where people walk, they walk the way their toes point: confirms the facing used above.
TEST(AsfAmc, WalkersMoveTheWayTheirToesPoint) {
  for (const char* clip : {"02_01", "02_02", "02_03", "03_01", "03_02"}) {
    SCOPED_TRACE(clip);
    const PoseSequence rig = io::read_asf_amc(asf_of(clip), amc_of(clip));
    const int root = 0, lt = rig.skeleton.index_of("ltoes"), rt = rig.skeleton.index_of("rtoes");
    const int la = rig.skeleton.index_of("ltibia"), ra = rig.skeleton.index_of("rtibia");
    int agree = 0, moving = 0;
    for (int64_t t = 30; t + 30 < rig.frames; t += 10) {
      Eigen::Vector3f v = rig.at(t + 30, root) - rig.at(t - 30, root);
      v.y() = 0;
      if (v.norm() < 0.2f) continue;  // < 0.4 m/s
      ++moving;
      agree += v.dot((rig.at(t, lt) - rig.at(t, la)) + (rig.at(t, rt) - rig.at(t, ra))) > 0;
    }
    ASSERT_GT(moving, 5);
    EXPECT_GT(agree, 0.9 * moving);
  }
}

// The unit factor: 1 / 0.45 inches per ASF unit, i.e. 5.644 cm. 01's lfemur has length 7.1578.
TEST(AsfAmc, LengthUnitIsInchesOverTheUnitsFactor) {
  const PoseSequence rig = io::read_asf_amc(asf_of("01_01"), amc_of("01_01"));
  const int femur = rig.skeleton.index_of("lfemur");
  EXPECT_NEAR((rig.at(0, femur) - rig.at(0, rig.skeleton.parent(femur))).norm(), 7.1578 / 0.45 * 0.0254, 1e-5);
  EXPECT_EQ(rig.skeleton.joint(0), "root");
  EXPECT_EQ(rig.skeleton.joint(rig.skeleton.parent(femur)), "lhipjoint");
}

// A two-bone rig with hand-computed positions (units: 0.45 → one unit = 0.0254 / 0.45 m).
const char* kTinyAsf = R"(:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
  two bones
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 9
     axis 0 0 90 XYZ
    dof rx
    limits (-180.0 180.0)
  end
  begin
     id 2
     name lower
     direction 0 2 0
     length 4.5
     axis 0 0 0 XYZ
    dof rz ry
    limits (-180.0 180.0)
           (-180.0 180.0)
  end
:hierarchy
  begin
    root upper
    upper lower
  end
)";
const char* kTinyAmc =
    ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 4.5 9 0 0 90 0\nupper 90\nlower 90 90\n"
    "2\nroot 0 0 0 0 0 0\nupper 0\nlower 0 0\n";

class AsfAmcFiles : public test::MotionFilesTest {
 protected:
  // Runs the reader, expects Error(kInput) whose message has every part.
  void expect_input_error(const std::string& asf, const std::string& amc, std::initializer_list<std::string> parts) {
    test::expect_input_error([&] { io::read_asf_amc(asf, amc); }, parts);
  }
};

TEST_F(AsfAmcFiles, HandComputedForwardKinematics) {
  const PoseSequence s = io::read_asf_amc(write("tiny.asf", kTinyAsf), write("tiny.amc", kTinyAmc), 30.0);
  const float u = 0.0254f / 0.45f;  // metres per unit
  ASSERT_EQ(s.joints(), 3);
  ASSERT_EQ(s.frames, 2);
  EXPECT_EQ(s.skeleton.parents(), (std::vector<int>{-1, 0, 1}));
  // Frame 1: root at (4.5, 9, 0) units turned Ry(90). upper: C = Rz(90), M = Rx(90), so
  // L = C·M·C⁻¹ = Ry(90) and G = Ry(180): end = root + 9·(-1, 0, 0). lower: M = Ry(90)·Rz(90) (rz
  // first), so its direction (0, 1, 0) → Rz → (-1, 0, 0) → Ry(90) → (0, 0, 1) → Ry(180) → (0, 0, -1).
  EXPECT_TRUE(s.at(0, 0).isApprox(Eigen::Vector3f(4.5f, 9, 0) * u, 1e-5f)) << s.at(0, 0).transpose();
  EXPECT_TRUE(s.at(0, 1).isApprox(Eigen::Vector3f(-4.5f, 9, 0) * u, 1e-5f)) << s.at(0, 1).transpose();
  EXPECT_TRUE(s.at(0, 2).isApprox(Eigen::Vector3f(-4.5f, 9, -4.5f) * u, 1e-5f)) << s.at(0, 2).transpose();
  // Frame 2, rest pose: bones along their directions (the unnormalised (0, 2, 0) is a unit y).
  EXPECT_TRUE(s.at(1, 1).isApprox(Eigen::Vector3f(9, 0, 0) * u, 1e-5f));
  EXPECT_TRUE(s.at(1, 2).isApprox(Eigen::Vector3f(9, 4.5f, 0) * u, 1e-5f));
}

TEST_F(AsfAmcFiles, RadiansHeaderAndCrlfGiveTheSamePose) {
  const std::string rad =
      "#!OML:ASF tiny\r\n:FULLY-SPECIFIED\r\n:RADIANS\r\n1\r\nroot 4.5 9 0 0 1.5707963 0\r\n"
      "upper 1.5707963\r\nlower 1.5707963 1.5707963\r\n";
  const PoseSequence a = io::read_asf_amc(write("tiny.asf", kTinyAsf), write("deg.amc", kTinyAmc));
  const PoseSequence b = io::read_asf_amc(write("tiny.asf", kTinyAsf), write("rad.amc", rad));
  for (int j = 0; j < 3; ++j) EXPECT_TRUE(a.at(0, j).isApprox(b.at(0, j), 1e-5f)) << j;
}

TEST_F(AsfAmcFiles, MissingFilesAreInputErrorsNamingTheFile) {
  const std::string amc = write("tiny.amc", kTinyAmc);
  expect_input_error(tmp_.file("nope.asf"), amc, {"nope.asf", "no such file"});
  expect_input_error(write("tiny.asf", kTinyAsf), tmp_.file("nope.amc"), {"nope.amc", "no such file"});
}

TEST_F(AsfAmcFiles, UnknownBoneInAmcNamesBoneAndLine) {
  const std::string amc = ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0\nelbow 5\nlower 0 0\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("bad.amc", amc), {"bad.amc", "line 5", "unknown bone 'elbow'"});
}

TEST_F(AsfAmcFiles, FewerValuesThanDofsIsAnError) {
  std::string amc = slurp(amc_of("01_01"));
  const size_t at = amc.find("lfemur 4.00236 1.20472 -13.8412");
  ASSERT_NE(at, std::string::npos);
  amc.replace(at, 31, "lfemur 4.00236 1.20472");
  expect_input_error(asf_of("01_01"), write("short.amc", amc),
                     {"short.amc", "line 30", "'lfemur' has 2 values", "3 DOFs"});
}

TEST_F(AsfAmcFiles, MoreValuesThanDofsIsAnError) {
  const std::string amc = ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0 1\nlower 0 0\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("long.amc", amc), {"long.amc", "line 4", "2 values", "1 DOFs"});
}

TEST_F(AsfAmcFiles, NanAndNonNumbersAreErrors) {
  const std::string nan = ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper nan\nlower 0 0\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("nan.amc", nan), {"nan.amc", "line 4", "not a finite number"});
  const std::string word = ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0\nlower 0 1.2.3\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("word.amc", word),
                     {"word.amc", "line 5", "'1.2.3' is not a number"});
}

TEST_F(AsfAmcFiles, EmptyMotionIsAnError) {
  expect_input_error(write("tiny.asf", kTinyAsf), write("empty.amc", "#!OML:ASF x\n:FULLY-SPECIFIED\n:DEGREES\n"),
                     {"empty.amc", "no frames"});
}

TEST_F(AsfAmcFiles, TruncatedAmcNamesTheIncompleteFrame) {
  const std::string amc = slurp(amc_of("01_01"));
  const std::string cut = amc.substr(0, amc.find("rtibia", amc.find("\n2\r\n")));  // frame 2 stops before rtibia
  expect_input_error(asf_of("01_01"), write("cut.amc", cut), {"cut.amc", "frame 2", "'rtibia'", "truncated"});
}

TEST_F(AsfAmcFiles, TruncatedAsfIsAnError) {
  const std::string asf = slurp(asf_of("01_01"));
  expect_input_error(write("cut.asf", asf.substr(0, asf.find("name lfemur") + 11)), amc_of("01_01"),
                     {"cut.asf", "no 'end'", "truncated"});
  expect_input_error(write("nohier.asf", asf.substr(0, asf.find(":hierarchy"))), amc_of("01_01"),
                     {"nohier.asf", "no :hierarchy"});
}

TEST_F(AsfAmcFiles, MalformedAsfEntriesNameTheLine) {
  std::string asf = kTinyAsf;
  asf.replace(asf.find("direction 1 0 0"), 15, "direction 1 0");
  expect_input_error(write("dir.asf", asf), write("tiny.amc", kTinyAmc),
                     {"dir.asf", "line 18", "direction needs 3 numbers"});
  asf = kTinyAsf;
  asf.replace(asf.find("upper lower"), 11, "upper elbow");
  expect_input_error(write("hier.asf", asf), write("tiny.amc", kTinyAmc), {"hier.asf", "bone 'elbow'"});
  asf = kTinyAsf;
  asf.replace(asf.find("(-180.0 180.0)\n  end"), 14, "(-180.0)");
  expect_input_error(write("lim.asf", asf), write("tiny.amc", kTinyAmc), {"lim.asf", "1 limit values for 1 DOFs"});
  asf = kTinyAsf;
  asf.replace(asf.find("dof rx"), 6, "dof rq");
  expect_input_error(write("dof.asf", asf), write("tiny.amc", kTinyAmc), {"dof.asf", "unsupported DOF 'rq'"});
}

TEST_F(AsfAmcFiles, RepeatedBoneAndFrameGapAreErrors) {
  const std::string twice = ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0\nupper 0\nlower 0 0\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("twice.amc", twice), {"twice.amc", "line 5", "twice"});
  const std::string gap =
      ":DEGREES\n1\nroot 0 0 0 0 0 0\nupper 0\nlower 0 0\n3\nroot 0 0 0 0 0 0\nupper 0\nlower 0 0\n";
  expect_input_error(write("tiny.asf", kTinyAsf), write("gap.amc", gap),
                     {"gap.amc", "line 6", "frame number 3 follows 1"});
}

TEST_F(AsfAmcFiles, NonPositiveFrameRateIsAnError) {
  try {
    io::read_asf_amc(write("tiny.asf", kTinyAsf), write("tiny.amc", kTinyAmc), 0.0);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("frame rate"), std::string::npos) << e.what();
  }
}

TEST(AsfAmcMapping, TableNamesOnlyRigJointsAndWeightsSumToOne) {
  const PoseSequence rig = io::read_asf_amc(asf_of("01_01"), amc_of("01_01"));
  const io::RigMapping m = io::cmu_asf_mapping();
  ASSERT_NO_FATAL_FAILURE(test::expect_mapping_names_rig_joints(m, rig.skeleton));
  // Mapped bones have human proportions (m): thigh, shin, upper arm, hip width, thorax-head.
  const PoseSequence b = io::map_to_h36m(rig, m);
  auto len = [&](int a, int c) { return (b.at(0, a) - b.at(0, c)).norm(); };
  EXPECT_NEAR(len(kLHip, kLKnee), 0.42, 0.08);
  EXPECT_NEAR(len(kLKnee, kLAnkle), 0.42, 0.08);
  EXPECT_NEAR(len(kLShoulder, kLElbow), 0.28, 0.06);
  EXPECT_NEAR(len(kLHip, kRHip), 0.2, 0.08);
  EXPECT_GT(b.at(0, kHeadTop).y(), b.at(0, kNeckNose).y());
  EXPECT_GT(b.at(0, kNeckNose).y(), b.at(0, kThorax).y());
}

}  // namespace
}  // namespace reenact
