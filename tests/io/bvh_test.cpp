// BVH reading and rig mapping on every BVH of ../shared/data (CMU cgspeed, salsa, iClone CC rig,
// Bandai Namco): forward kinematics must give rigid bones, human heights, feet on the ground and
// left on the left; malformed files must fail with a message naming the file.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/mocap/bvh.h"
#include "io/core/error.h"
#include "io/mocap/motion_file.h"
#include "io/mocap/rig_mapping.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> bvh_files() {
  std::vector<std::string> out;
  for (const char* dir : {"cmu_mocap/bvh_cgspeed", "cmu_mocap/bvh_salsa_60_61", "cmu_mocap/bvh_iclone_ccrig",
                          "bandai_namco/dataset-1/data", "bandai_namco/dataset-2_subset/data"}) {
    const fs::path p = test::data_dir() / dir;
    if (!fs::is_directory(p)) continue;
    for (const auto& e : fs::directory_iterator(p))
      if (e.path().extension() == ".bvh") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool is_salsa(const std::string& path) { return path.find("salsa") != std::string::npos; }

int header_frames(const std::string& path) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("Frames:", 0) == 0) return std::stoi(line.substr(7));
  return -1;
}

TEST(Bvh, AllRigsOfTheDataAreThere) {
  const auto files = bvh_files();
  EXPECT_GE(files.size(), 4u + 6u + 23u + 174u + 70u) << "BVH files missing from " << test::data_dir();
}

TEST(Bvh, EveryClipHasRigidBonesHumanHeightGroundedFeetAndCorrectSides) {
  int checked = 0;
  double worst_drift_m = 0, worst_knee_agreement = 1;
  for (const std::string& path : bvh_files()) {
    SCOPED_TRACE(path);
    const PoseSequence rig = io::read_bvh(path);
    EXPECT_EQ(rig.frames, header_frames(path));
    // Rigid bones: every bone's length varies by at most 1 mm over the clip.
    const auto lengths = bone_lengths(rig);
    const size_t bones = rig.skeleton.bones().size();
    for (size_t b = 0; b < bones; ++b) {
      const auto [parent, child] = rig.skeleton.bones()[b];
      // Bandai's joint_Root is a floor anchor; its child Hips carries the root motion.
      if (rig.skeleton.joint(parent) == "joint_Root") continue;
      float lo = 1e9f, hi = -1e9f;
      for (int64_t t = 0; t < rig.frames; ++t) {
        lo = std::min(lo, lengths[t * bones + b]);
        hi = std::max(hi, lengths[t * bones + b]);
      }
      worst_drift_m = std::max<double>(worst_drift_m, hi - lo);
      ASSERT_LE(hi - lo, 1e-3) << "bone " << rig.skeleton.joint(rig.skeleton.bones()[b].second);
    }
    const io::RigMapping mapping = io::find_rig_mapping(rig.skeleton);
    ASSERT_NE(mapping.name, "by_names") << "a table should fit every rig of the data";
    const PoseSequence body = io::map_to_h36m(rig, mapping);
    using namespace h36m;
    // Height: a standing frame's span from ankle to head top, plus the ankle's height.
    float stature = 0;
    for (int64_t t = 0; t < body.frames; t += 10) {
      const float leg = (body.at(t, kLHip) - body.at(t, kLKnee)).norm() + (body.at(t, kLKnee) - body.at(t, kLAnkle)).norm();
      stature = std::max(stature, leg + (body.at(t, kPelvis) - body.at(t, kThorax)).norm() +
                                      (body.at(t, kThorax) - body.at(t, kHeadTop)).norm());
    }
    if (is_salsa(path)) {  // rescaled by their redistributor (data README): about 1.2 m
      EXPECT_GT(stature, 1.05);
      EXPECT_LT(stature, 1.4);
    } else {
      EXPECT_GT(stature, 1.3);
      EXPECT_LT(stature, 2.1);
    }
    // Feet: in frames where both ankles are still, the lower ankle is near the clip's floor.
    float floor = 1e9f;
    for (int64_t t = 0; t < body.frames; ++t) floor = std::min({floor, body.at(t, kLAnkle).y(), body.at(t, kRAnkle).y()});
    int still = 0, grounded = 0;
    for (int64_t t = 1; t < body.frames; ++t) {
      const float v = std::max((body.at(t, kLAnkle) - body.at(t - 1, kLAnkle)).norm(),
                               (body.at(t, kRAnkle) - body.at(t - 1, kRAnkle)).norm()) * static_cast<float>(body.fps);
      if (v > 0.05f) continue;
      ++still;
      grounded += std::min(body.at(t, kLAnkle).y(), body.at(t, kRAnkle).y()) - floor < 0.15f;
    }
    if (still > 10) {
      EXPECT_GT(grounded, 0.8 * still) << grounded << " of " << still << " still frames grounded";
    }
    // Sides: facing from the hips, (l_hip - r_hip) x up, must agree with where the knees bend:
    // a knee sits in front of the line from its hip to its ankle (a mirrored rig fails this).
    int agree = 0, frames = 0;
    for (int64_t t = 0; t < body.frames; t += 2) {
      const Eigen::Vector3f facing =
          (body.at(t, kLHip) - body.at(t, kRHip)).cross(Eigen::Vector3f::UnitY()).normalized();
      for (const auto& [hip, knee, ankle] : {std::tuple{kLHip, kLKnee, kLAnkle}, std::tuple{kRHip, kRKnee, kRAnkle}}) {
        const float bend = facing.dot(body.at(t, knee) - 0.5f * (body.at(t, hip) + body.at(t, ankle)));
        if (std::abs(bend) < 0.01f) continue;  // straight leg: no cue
        ++frames;
        agree += bend > 0;
      }
    }
    if (frames > 20) {
      EXPECT_GT(agree, 0.8 * frames) << "left/right look swapped: knees bend backwards in " << frames - agree
                                     << " of " << frames << " leg-frames";
    }
    worst_knee_agreement = std::min(worst_knee_agreement, frames > 20 ? double(agree) / frames : 1.0);
    ++checked;
  }
  EXPECT_GE(checked, 277);
  std::cout << checked << " BVH clips; worst bone-length drift " << worst_drift_m * 1000
            << " mm; worst knee/facing agreement " << worst_knee_agreement << "\n";
}

TEST(Bvh, UnitsAreDetectedPerRig) {
  auto root_height = [](const std::string& rel, const io::BvhOptions& o = {}) {  // a length in metres
    const PoseSequence s = io::read_bvh(test::data_file(rel), o);
    return (s.at(10, s.joints() - 1) - s.at(10, 0)).norm();
  };
  io::BvhOptions cmu;
  cmu.unit = "cmu";
  EXPECT_FLOAT_EQ(root_height("cmu_mocap/bvh_cgspeed/01_01.bvh"), root_height("cmu_mocap/bvh_cgspeed/01_01.bvh", cmu));
  io::BvhOptions cm;
  cm.unit = "cm";
  const std::string bandai = "bandai_namco/dataset-1/data/dataset-1_walk_normal_001.bvh";
  EXPECT_FLOAT_EQ(root_height(bandai), root_height(bandai, cm));
  EXPECT_FLOAT_EQ(root_height("cmu_mocap/bvh_iclone_ccrig/002_01.bvh"),
                  root_height("cmu_mocap/bvh_iclone_ccrig/002_01.bvh", cm));
  io::BvhOptions inch;
  inch.unit = "0.0254";
  EXPECT_FLOAT_EQ(root_height(bandai, inch) / root_height(bandai, cm), 2.54f);
}

TEST(Bvh, FrameRateComesFromTheFileOrTheOption) {
  EXPECT_NEAR(io::read_bvh(test::data_file("cmu_mocap/bvh_cgspeed/131_01.bvh")).fps, 120.0, 0.01);
  io::BvhOptions o;
  o.fps = 60;  // salsa: the header says 120, CMU says 60
  EXPECT_EQ(io::read_bvh(test::data_file("cmu_mocap/bvh_salsa_60_61/60_01_scaled.bvh"), o).fps, 60.0);
}

TEST(Bvh, HandComputedForwardKinematics) {
  // Root at (1, 2, 3) rotated 90 deg about Z; child offset (10, 0, 0) cm -> root + (0, 10, 0) cm.
  test::TempDir tmp;
  const std::string path = tmp.file("tiny.bvh");
  std::ofstream(path) << "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
                         "Xrotation Yrotation\n JOINT knee\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation "
                         "Yrotation\n  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n"
                         "100 200 300 90 0 0 0 0 0\n100 200 300 0 0 0 0 0 90\n";
  io::BvhOptions o;
  o.unit = "cm";
  const PoseSequence s = io::read_bvh(path, o);
  ASSERT_EQ(s.joints(), 3);
  EXPECT_EQ(s.skeleton.joint(2), "knee_end");
  EXPECT_DOUBLE_EQ(s.fps, 25.0);
  EXPECT_TRUE(s.at(0, 0).isApprox(Eigen::Vector3f(1, 2, 3)));
  EXPECT_TRUE(s.at(0, 1).isApprox(Eigen::Vector3f(1, 2.1f, 3), 1e-5f));
  EXPECT_TRUE(s.at(0, 2).isApprox(Eigen::Vector3f(1.05f, 2.1f, 3), 1e-5f));  // (0,-5,0) turned by Rz(90)
  // Frame 1: knee rotates 90 deg about Y; its end site (0,-5,0) is on the Y axis: unchanged.
  EXPECT_TRUE(s.at(1, 1).isApprox(Eigen::Vector3f(1.1f, 2, 3), 1e-5f));
  EXPECT_TRUE(s.at(1, 2).isApprox(Eigen::Vector3f(1.1f, 1.95f, 3), 1e-5f));
}

// Malformed copies of a real file.
class BvhMalformed : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ifstream in(test::data_file("cmu_mocap/bvh_cgspeed/131_01.bvh"));
    std::stringstream ss;
    ss << in.rdbuf();
    text_ = ss.str();
  }
  std::string write(const std::string& name, const std::string& text) {
    const std::string p = tmp_.file(name);
    std::ofstream(p) << text;
    return p;
  }
  void expect_input_error(const std::string& path, const std::string& part) {
    try {
      io::read_bvh(path);
      FAIL() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInput);
      EXPECT_NE(std::string(e.what()).find(fs::path(path).filename().string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  }
  std::string text_;
  test::TempDir tmp_;
};

TEST_F(BvhMalformed, TruncatedFileNamesHowManyFramesArePresent) {
  expect_input_error(write("cut.bvh", text_.substr(0, text_.rfind('\n', text_.size() / 2) + 1)), "truncated");
  expect_input_error(write("cut_mid_line.bvh", text_.substr(0, text_.size() / 2)), "values");
}

TEST_F(BvhMalformed, WrongChannelCountNamesTheLine) {
  std::string t = text_;
  const size_t motion = t.find("Frame Time");
  const size_t line_start = t.find('\n', t.find('\n', motion) + 1) + 1;  // second frame line
  const size_t first_space = t.find(' ', line_start);
  t.erase(line_start, first_space - line_start + 1);  // drop one value
  expect_input_error(write("short.bvh", t), "channels");
}

TEST_F(BvhMalformed, NanValueIsRejected) {
  std::string t = text_;
  const size_t motion = t.find("Frame Time");
  const size_t line_start = t.find('\n', motion) + 1;
  t.replace(line_start, t.find(' ', line_start) - line_start, "nan");
  expect_input_error(write("nan.bvh", t), "NaN");
}

TEST_F(BvhMalformed, EmptyMotionIsRejected) {
  const size_t frames = text_.find("Frames:");
  expect_input_error(write("empty.bvh", text_.substr(0, frames) + "Frames: 0\nFrame Time: .0083333\n"), "Frames");
}

TEST_F(BvhMalformed, AbsurdFrameCountIsRejectedWithoutAllocatingIt) {
  const size_t frames = text_.find("Frames:");
  const size_t eol = text_.find('\n', frames);
  expect_input_error(write("huge.bvh", text_.substr(0, frames) + "Frames: 1e9" + text_.substr(eol)), "positive integer");
  expect_input_error(write("billion.bvh", text_.substr(0, frames) + "Frames: 1000000000" + text_.substr(eol)), "truncated");
}

TEST_F(BvhMalformed, NotABvhAndMissingFile) {
  expect_input_error(write("notes.bvh", "hello\n"), "HIERARCHY");
  expect_input_error(tmp_.file("absent.bvh"), "no such file");
}

TEST_F(BvhMalformed, UnknownChannelNamesTheLine) {
  std::string t = text_;
  t.replace(t.find("Xrotation"), 9, "Wrotation");
  expect_input_error(write("chan.bvh", t), "line");
}

TEST(RigMapping, FallbackByNamesMapsAStandardRigAndReportsGaps) {
  const PoseSequence rig = io::read_bvh(test::data_file("cmu_mocap/bvh_cgspeed/01_01.bvh"));
  const io::RigMapping by_names = io::map_by_names(rig.skeleton);
  const PoseSequence a = io::map_to_h36m(rig, by_names), b = io::map_to_h36m(rig, io::rig_mapping("cmu_cgspeed"));
  for (int j = 0; j < h36m::kCount; ++j) EXPECT_TRUE(a.at(100, j).isApprox(b.at(100, j), 1e-5f)) << j;
  const Skeleton partial("partial", {"Hips", "LeftUpLeg", "LeftLeg"}, {-1, 0, 1});
  try {
    io::map_by_names(partial);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("r_hip"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("l_wrist"), std::string::npos) << e.what();
  }
  EXPECT_THROW(io::rig_mapping("nonexistent"), Error);
}

}  // namespace
}  // namespace reenact

namespace reenact {
namespace {

// The same CMU take, 01_01, as Hahne's BVH conversion and as CMU's original ASF/AMC. Every bone of
// the H36M-17 body has the same length in both but the trunk: the BVH attaches the shoulders at the
// start of CMU's thorax bone, so pelvis-thorax is 11.4 cm shorter there (a property of that
// conversion, kept as the file says). So compare what does not depend on it: after the best frame
// offset and a rigid alignment of the pelvis trajectories, the pelvis paths and every bone's
// direction agree.
TEST(CrossFormat, CmuBvhAndAsfAmcOfOneTakeAgree) {
  const PoseSequence bvh = io::to_h36m(io::read_bvh(test::data_file("cmu_mocap/bvh_cgspeed/01_01.bvh")));
  const PoseSequence amc = io::to_h36m(io::read_motion_file(test::data_file("cmu_mocap/asf_amc/01/01_01.amc"), {})[0]);
  ASSERT_EQ(bvh.fps, amc.fps);
  using namespace h36m;
  struct Fit {
    double pelvis_error = 1e9;
    int offset = 0;
    Eigen::Matrix3d rotation;
    int64_t n = 0;
  } best;
  for (int offset = -5; offset <= 5; ++offset) {  // the BVH has one frame more (2752 vs 2751)
    const int64_t n = std::min(bvh.frames - std::max(offset, 0), amc.frames + std::min(offset, 0));
    Eigen::Matrix3Xd a(3, n), b(3, n);
    for (int64_t t = 0; t < n; ++t) {
      a.col(t) = bvh.at(t + std::max(offset, 0), kPelvis).cast<double>();
      b.col(t) = amc.at(t - std::min(offset, 0), kPelvis).cast<double>();
    }
    const Eigen::Matrix4d T = Eigen::umeyama(b, a, false);
    const Eigen::Matrix3Xd aligned = (T.topLeftCorner<3, 3>() * b).colwise() + T.topRightCorner<3, 1>();
    const double error = (aligned - a).colwise().norm().mean();
    if (error < best.pelvis_error) best = {error, offset, T.topLeftCorner<3, 3>(), n};
  }
  double angle_sum = 0;
  int count = 0;
  for (int64_t t = 0; t < best.n; t += 3)
    for (const auto& [p, c] : Skeleton::h36m17().bones()) {
      const Eigen::Vector3d u = (bvh.at(t + std::max(best.offset, 0), c) - bvh.at(t + std::max(best.offset, 0), p)).cast<double>();
      const Eigen::Vector3d v = best.rotation * (amc.at(t - std::min(best.offset, 0), c) - amc.at(t - std::min(best.offset, 0), p)).cast<double>();
      angle_sum += std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
      ++count;
    }
  const double mean_angle_deg = angle_sum / count * 180.0 / M_PI;
  std::cout << "01_01 BVH vs ASF/AMC: frame offset " << best.offset << ", pelvis paths " << best.pelvis_error * 100
            << " cm apart, bone directions " << mean_angle_deg << " deg apart (mean)\n";
  EXPECT_LT(best.pelvis_error, 0.02);
  EXPECT_LT(mean_angle_deg, 5.0);
  EXPECT_NEAR((bvh.at(0, kLHip) - bvh.at(0, kLKnee)).norm(), (amc.at(0, kLHip) - amc.at(0, kLKnee)).norm(), 1e-3);
  EXPECT_NEAR((bvh.at(0, kLElbow) - bvh.at(0, kLWrist)).norm(), (amc.at(0, kLElbow) - amc.at(0, kLWrist)).norm(), 1e-3);
}

}  // namespace
}  // namespace reenact
