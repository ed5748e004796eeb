// `reenact motion ...` and `reenact dataset ...` as a user runs them, on real mocap.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "io/core/pose_sequence.h"
#include "io/video/video_reader.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

test::CommandResult reenact(const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " -q " + args);
}

TEST(MotionCli, InfoJsonDescribesARealClip) {
  const auto r = reenact("motion info --json " + shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/01_01.bvh")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 2752);
  EXPECT_EQ(j["fps"], 120.0);
  EXPECT_EQ(j["format"], "bvh");
  EXPECT_GT(j["stature_m"].get<double>(), 1.4);
  EXPECT_LT(j["stature_m"].get<double>(), 2.1);
}

TEST(MotionCli, ConvertWritesA25HzH36mSequence) {
  test::TempDir tmp;
  const std::string out = tmp.file("salsa.npz");
  const auto r = reenact("motion convert " + shell_quote(test::data_file("cmu_mocap/bvh_salsa_60_61/60_01_scaled.bvh")) +
                         " --capture-fps 60 --fps 25 -o " + shell_quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PoseSequence s = load_pose_sequence(out);
  EXPECT_EQ(s.fps, 25.0);
  EXPECT_EQ(s.joints(), 17);
  EXPECT_EQ(s.frames, 934);  // 2242 frames at 60 fps = 37.35 s -> floor(2241 / 60 * 25) + 1
  EXPECT_EQ(s.skeleton.joint(10), "head_top");
}

TEST(MotionCli, RenderWritesAVideoOfEveryFrame) {
  test::TempDir tmp;
  const std::string out = tmp.file("hop.mp4");
  const auto r = reenact("motion render " + shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh")) +
                         " --fps 25 --width 320 --height 240 -o " + shell_quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::VideoInfo info = io::probe_video(out);
  EXPECT_EQ(info.frame_count, 230);  // 1102 frames at 120 fps -> 230 at 25
  EXPECT_EQ(info.fps, (io::Rational{25, 1}));
  EXPECT_EQ(info.width, 320);
}

TEST(MotionCli, BadInputsGiveExitCodesAndNames) {
  test::TempDir tmp;
  const auto missing = reenact("motion info /nonexistent/walk.bvh");
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("/nonexistent/walk.bvh"), std::string::npos);
  std::ofstream(tmp.file("model.fbx")) << "x";
  const auto fbx = reenact("motion info " + shell_quote(tmp.file("model.fbx")));
  EXPECT_EQ(fbx.exit_code, 3);
  EXPECT_NE(fbx.err.find("unknown motion format"), std::string::npos) << fbx.err;
  const auto unit = reenact("motion info --unit furlong " + shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/01_01.bvh")));
  EXPECT_EQ(unit.exit_code, 4);
  const auto config = reenact("dataset build --config /nonexistent.yaml -o " + shell_quote(tmp.file("d.npz")));
  EXPECT_EQ(config.exit_code, 4);
  EXPECT_FALSE(fs::exists(tmp.file("d.npz")));
}

TEST(DatasetCli, BuildPrintsTheSummaryAndWritesTheFile) {
  test::TempDir tmp;
  const std::string config = tmp.file("small.yaml");
  std::ofstream(config) << "sources:\n  - {name: cgspeed, path: cmu_mocap/bvh_cgspeed, extension: .bvh, licence: CMU, "
                           "labels: cmu_index, split_by: subject}\n";
  const auto r = reenact("dataset build --config " + shell_quote(config) + " --data-root " +
                         shell_quote(test::data_dir().string()) + " -o " + shell_quote(tmp.file("d.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| cgspeed | CMU | 4 ("), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(tmp.file("d.npz")));
  const auto info = reenact("dataset info " + shell_quote(tmp.file("d.npz")));
  EXPECT_EQ(info.exit_code, 0);
  EXPECT_EQ(info.out, r.out);
}

}  // namespace
}  // namespace reenact
