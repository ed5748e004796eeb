// BVH export on real motion (CMU BVH, CMU ASF/AMC, a DeepMimic cartwheel): written, read back by
// reenact's own BVH reader and mapped to H36M-17, every joint must be where the bone-length
// normalised input has it (within 1 mm), rotations and Euler channels continuous, in every
// rotation order, unit and up axis; bad input fails with a message and writes nothing.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/mocap/bvh.h"
#include "io/mocap/bvh_writer.h"
#include "io/core/error.h"
#include "io/core/motion.h"
#include "io/mocap/motion_file.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;

PoseSequence body_of(const std::string& relative) {
  const std::vector<PoseSequence> seqs = io::read_motion_file(test::data_file(relative), {});
  return io::to_h36m(seqs.at(0));
}

// Largest and mean distance (m) between the joints of two H36M-17 sequences of equal length.
std::pair<double, double> position_error(const PoseSequence& a, const PoseSequence& b) {
  EXPECT_EQ(a.frames, b.frames);
  double worst = 0, sum = 0;
  int64_t n = 0;
  for (int64_t t = 0; t < std::min(a.frames, b.frames); ++t)
    for (int k = 0; k < h36m::kCount; ++k) {
      const double d = (a.at(t, k) - b.at(t, k)).cast<double>().norm();
      worst = std::max(worst, d), sum += d, ++n;
    }
  return {worst, n ? sum / static_cast<double>(n) : 0.0};
}

// The rotation channel values of every frame line of a written BVH: [frames][channels].
std::vector<std::vector<double>> channel_values(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && line.rfind("Frame Time:", 0) != 0) {
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::vector<double> row;
    for (double v; s >> v;) row.push_back(v);
    rows.push_back(row);
  }
  return rows;
}

Eigen::Matrix3d compose(const std::string& order, const double* deg) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (int k = 0; k < 3; ++k)
    r = r * Eigen::AngleAxisd(deg[k] * M_PI / 180, Eigen::Vector3d::Unit(order[k] - 'X')).toRotationMatrix();
  return r;
}

// Euler channels that jump more than the rotation they encode allows: between two frames an outer
// angle can change by at most about the rotation's own angle / cos(middle angle). A flip between
// the two equivalent Euler solutions (a + 180, 180 - b, c + 180) or by a whole turn breaks that
// bound by far; fast turns near gimbal lock (middle within 10 degrees of +-90) are not judged.
int euler_flips(const std::string& path, const std::string& order, double* worst_ratio) {
  const auto rows = channel_values(path);
  int flips = 0;
  *worst_ratio = 0;
  for (size_t t = 1; t < rows.size(); ++t)
    for (size_t c = 3; c + 2 < rows[t].size(); c += 3) {
      const double* a = &rows[t - 1][c];
      const double* b = &rows[t][c];
      const double cos_mid = std::min(std::abs(std::cos(a[1] * M_PI / 180)), std::abs(std::cos(b[1] * M_PI / 180)));
      if (cos_mid < std::sin(10 * M_PI / 180)) continue;
      const double turn = Eigen::AngleAxisd(compose(order, b) * compose(order, a).transpose()).angle() * 180 / M_PI;
      double jump = 0;
      for (int k = 0; k < 3; ++k) jump = std::max(jump, std::abs(b[k] - a[k]));
      const double allowed = 1.5 * turn / cos_mid + 1.0;
      *worst_ratio = std::max(*worst_ratio, jump / allowed);
      if (jump > allowed) ++flips;
    }
  return flips;
}

// Largest change of any bone direction of the input between consecutive frames (degrees).
double max_bone_turn(const PoseSequence& s) {
  double worst = 0;
  for (int64_t t = 1; t < s.frames; ++t)
    for (const auto& [p, c] : s.skeleton.bones()) {
      const Eigen::Vector3d a = (s.at(t - 1, c) - s.at(t - 1, p)).cast<double>().normalized();
      const Eigen::Vector3d b = (s.at(t, c) - s.at(t, p)).cast<double>().normalized();
      worst = std::max(worst, std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI);
    }
  return worst;
}

struct Case {
  const char* file;
  double fps;  // resample to (0 = keep): keeps the test quick
};

class BvhRoundTrip : public ::testing::TestWithParam<Case> {};

TEST_P(BvhRoundTrip, ReaderGetsEveryJointBackWithin1mmAndRotationsAreContinuous) {
  test::TempDir dir;
  PoseSequence body = body_of(GetParam().file);
  if (GetParam().fps > 0) body = resample(body, GetParam().fps);
  const PoseSequence expected = io::bvh_normalized(body);
  // Normalising moves joints (rigid mocap bones hardly; the rig mapping's derived joints more).
  const auto [moved_max, moved_mean] = position_error(body, expected);
  EXPECT_LT(moved_mean, 0.02) << "bone-length normalisation moved joints by " << moved_mean << " m on average";
  for (const char* order : {"ZXY", "XYZ", "YZX"}) {
    SCOPED_TRACE(order);
    const std::string path = dir.file(std::string("out_") + order + ".bvh");
    io::BvhWriteOptions options;
    options.rotation_order = order;
    const io::BvhWriteReport report = io::write_bvh(body, path, options);
    EXPECT_EQ(report.frames, body.frames);
    io::BvhOptions read;
    read.unit = "cm";
    const PoseSequence rig = io::read_bvh(path, read);
    EXPECT_EQ(rig.skeleton.size(), 21 + 5) << "17 joints, 4 links, 5 End Sites";
    EXPECT_NEAR(rig.fps, body.fps, 1e-6);
    const PoseSequence back = io::to_h36m(rig);
    const auto [worst, mean] = position_error(back, expected);
    RecordProperty(std::string("max_mm_") + order, std::to_string(worst * 1000));
    double ratio = 0;
    const int flips = euler_flips(path, order, &ratio);
    std::printf("[ round trip ] %s %s: %lld frames, max %.4f mm, mean %.4f mm, largest rotation step %.1f deg "
                "(largest bone turn %.1f deg), Euler jumps beyond the rotation: %d (worst %.2f of the bound)\n",
                GetParam().file, order, static_cast<long long>(body.frames), worst * 1000, mean * 1000,
                report.max_step_deg, max_bone_turn(expected), flips, ratio);
    EXPECT_LT(worst, 0.001);
    // Continuity: no joint turns by much more than the fastest bone of the motion, and no Euler
    // channel jumps by more than its rotation (a 180/360 degree flip would).
    EXPECT_LT(report.max_step_deg, 2.0 * max_bone_turn(expected) + 5.0);
    EXPECT_EQ(flips, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(RealMotion, BvhRoundTrip,
                         ::testing::Values(Case{"cmu_mocap/bvh_cgspeed/131_03.bvh", 30},
                                           Case{"cmu_mocap/asf_amc/02/02_05.amc", 30},
                                           Case{"deepmimic_motions/humanoid3d_cartwheel.txt", 0}));

TEST(BvhWriter, MetresAndZUpWriteTheSamePositions) {
  test::TempDir dir;
  const PoseSequence body = resample(body_of("cmu_mocap/bvh_cgspeed/131_03.bvh"), 10);
  const PoseSequence expected = io::bvh_normalized(body);
  io::BvhWriteOptions metres;
  metres.unit = "m";
  io::write_bvh(body, dir.file("m.bvh"), metres);
  io::BvhOptions read_m;
  read_m.unit = "m";
  EXPECT_LT(position_error(io::to_h36m(io::read_bvh(dir.file("m.bvh"), read_m)), expected).first, 0.001);

  io::BvhWriteOptions z_up;
  z_up.up = "z";
  io::write_bvh(body, dir.file("z.bvh"), z_up);
  io::BvhOptions read_cm;
  read_cm.unit = "cm";
  PoseSequence back = io::to_h36m(io::read_bvh(dir.file("z.bvh"), read_cm));
  // The file is z up: (x, y, z) in reenact's frame is (x, -z, y) there.
  for (int64_t t = 0; t < back.frames; ++t)
    for (int k = 0; k < h36m::kCount; ++k) {
      const Eigen::Vector3f p = back.at(t, k);
      back.set(t, k, {p.x(), p.z(), -p.y()});
    }
  EXPECT_LT(position_error(back, expected).first, 0.001);
}

TEST(BvhWriter, InvalidFramesAreInterpolatedOrHeldAndReported) {
  test::TempDir dir;
  PoseSequence body = resample(body_of("cmu_mocap/asf_amc/02/02_05.amc"), 30);
  body.valid.assign(body.frames, 1);
  body.valid[0] = body.valid[1] = 0;              // held from frame 2
  body.valid[10] = body.valid[11] = 0;            // between 9 and 12
  body.valid[body.frames - 1] = 0;                // held from the one before
  PoseSequence garbage = body;
  for (int k = 0; k < h36m::kCount; ++k) garbage.set(10, k, {100.f, 100.f, 100.f});  // must not be used
  const io::BvhWriteReport report = io::write_bvh(garbage, dir.file("gaps.bvh"));
  EXPECT_EQ(report.interpolated, 2);
  EXPECT_EQ(report.held, 3);
  io::BvhOptions read;
  read.unit = "cm";
  const PoseSequence back = io::to_h36m(io::read_bvh(dir.file("gaps.bvh"), read));
  EXPECT_LT((back.at(0, h36m::kPelvis) - back.at(2, h36m::kPelvis)).norm(), 1e-3);
  const Eigen::Vector3f mid = 0.5f * (back.at(9, h36m::kPelvis) + back.at(12, h36m::kPelvis));
  EXPECT_LT((back.at(10, h36m::kPelvis) - mid).norm(), 0.02);  // 1/3 of the way, so not the midpoint exactly
}

TEST(BvhWriter, BadInputFailsAndWritesNothing) {
  test::TempDir dir;
  const std::string out = dir.file("x.bvh");
  PoseSequence empty = resample(body_of("cmu_mocap/asf_amc/02/02_05.amc"), 10);
  empty.valid.assign(empty.frames, 0);
  try {
    io::write_bvh(empty, out);
    FAIL() << "no valid frame accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("no frame has a pose"), std::string::npos) << e.what();
  }
  const PoseSequence rig = io::read_motion_file(test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh"), {}).at(0);
  EXPECT_THROW(io::write_bvh(rig, out), Error) << "a 31-joint rig is not the 17-joint body";
  io::BvhWriteOptions bad;
  bad.rotation_order = "XXY";
  EXPECT_THROW(io::write_bvh(io::to_h36m(rig), out, bad), Error);
  bad = {};
  bad.unit = "inch";
  EXPECT_THROW(io::write_bvh(io::to_h36m(rig), out, bad), Error);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(test::part_files(fs::path(out).parent_path()).empty());
  EXPECT_THROW(io::write_bvh(io::to_h36m(rig), dir.file("no/such/dir/x.bvh")), Error);
}

}  // namespace
}  // namespace reenact
