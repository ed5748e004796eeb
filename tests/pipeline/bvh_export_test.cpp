// BVH export end to end: `reenact motion convert X -o Y.bvh` on a video pose track (the demo walk
// through `reenact pose`), CMU mocap and a DeepMimic cartwheel; `behavior transfer|sample --bvh`.
// Read back by reenact, every joint must be within 1 mm of the normalised sequence; imported by
// Blender's own BVH importer (a real client, headless), every joint head within 1 cm at every frame.
// The Blender part skips, saying so, where Blender is not installed (scripts/setup.sh --blender).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "io/mocap/bvh.h"
#include "io/mocap/bvh_writer.h"
#include "io/core/motion.h"
#include "io/mocap/motion_file.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::shell_quote;

std::string binary() { return shell_quote(REENACT_BINARY); }

test::CommandResult reenact(const std::string& args) {
  return test::run_command(binary() + " -q --threads 2 " + args);
}

bool have_blender() { return test::run_command("command -v blender").exit_code == 0; }

struct Errors {
  double max_m = 0, mean_m = 0;
};

// Distances between the 17 named joints of `expected` (reenact's axes, y up) and Blender's bone
// heads (z up: reenact's (x, y, z) is Blender's (x, -z, y)) at every frame.
Errors blender_errors(const std::string& bvh, const PoseSequence& expected, double scale, const std::string& up,
                      const std::string& render_png = "") {
  test::TempDir dir;
  const std::string out = dir.file("heads.json");
  const std::string script = (fs::path(REENACT_SOURCE_DIR) / "scripts/blender/bvh_heads.py").string();
  std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python " + shell_quote(script) + " -- " +
                    shell_quote(bvh) + " " + shell_quote(out) + " --scale " + std::to_string(scale) + " --up " + up;
  if (!render_png.empty()) cmd += " --render 40 " + shell_quote(render_png);
  const test::CommandResult r = test::run_command(cmd);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  std::ifstream in(out);
  EXPECT_TRUE(in.good()) << "Blender wrote no " << out << "\n" << r.out << r.err;
  if (!in.good()) return {1e9, 1e9};
  const json j = json::parse(in);
  const auto names = j.at("joints").get<std::vector<std::string>>();
  const auto& heads = j.at("heads");
  EXPECT_EQ(static_cast<int64_t>(heads.size()), expected.frames);
  Errors e;
  int64_t n = 0;
  for (int64_t t = 0; t < std::min<int64_t>(expected.frames, heads.size()); ++t)
    for (int k = 0; k < h36m::kCount; ++k) {
      const auto it = std::find(names.begin(), names.end(), expected.skeleton.joint(k));
      EXPECT_NE(it, names.end()) << "Blender has no bone " << expected.skeleton.joint(k);
      if (it == names.end()) return {1e9, 1e9};
      const auto& h = heads[t][it - names.begin()];
      const Eigen::Vector3f p = expected.at(t, k);
      const Eigen::Vector3f blender(h[0].get<float>(), h[1].get<float>(), h[2].get<float>());
      // Either way Blender ends with z up: a y-up file is turned on import, a z-up one already is.
      const Eigen::Vector3f mine(p.x(), -p.z(), p.y());
      const double d = (blender - mine).cast<double>().norm();
      e.max_m = std::max(e.max_m, d), e.mean_m += d, ++n;
    }
  e.mean_m /= std::max<int64_t>(n, 1);
  return e;
}

Errors reader_errors(const std::string& bvh, const PoseSequence& expected) {
  io::BvhOptions read;
  read.unit = "cm";
  const PoseSequence back = io::to_h36m(io::read_bvh(bvh, read));
  Errors e;
  for (int64_t t = 0; t < expected.frames; ++t)
    for (int k = 0; k < h36m::kCount; ++k) {
      const double d = (back.at(t, k) - expected.at(t, k)).cast<double>().norm();
      e.max_m = std::max(e.max_m, d), e.mean_m += d;
    }
  e.mean_m /= static_cast<double>(expected.frames * h36m::kCount);
  return e;
}

// The sequence `motion convert` reads for an input, as the writer normalises it.
PoseSequence normalized_input(const std::string& file, double fps) {
  PoseSequence body = io::to_h36m(io::read_motion_file(file, {}).at(0));
  if (fps > 0) body = resample(body, fps);
  return io::bvh_normalized(body);
}

struct Sequences {
  test::TempDir dir;
  std::string track = dir.file("walk_track.npz");
  Sequences() {
    const auto r = reenact("pose " + shell_quote((fs::path(REENACT_SOURCE_DIR) / "demo/source_walk.mp4").string()) +
                           " -o " + shell_quote(track));
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
};

Sequences& sequences() {
  static Sequences s;
  return s;
}

struct Input {
  std::string name, file;
  double fps;
};

std::vector<Input> inputs() {
  return {{"video track (demo walk)", sequences().track, 0},
          {"CMU BVH 131_03", test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh"), 30},
          {"DeepMimic cartwheel", test::data_file("deepmimic_motions/humanoid3d_cartwheel.txt"), 0}};
}

TEST(BvhExport, MotionConvertRoundTripsThroughReenactAndBlender) {
  test::TempDir dir;
  const bool blender = have_blender();
  for (const Input& in : inputs()) {
    SCOPED_TRACE(in.name);
    const std::string bvh = dir.file("out.bvh");
    std::string args = "motion convert " + shell_quote(in.file) + " -o " + shell_quote(bvh);
    if (in.fps > 0) args += " --fps " + std::to_string(in.fps);
    const auto r = reenact(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const PoseSequence expected = normalized_input(in.file, in.fps);
    const Errors mine = reader_errors(bvh, expected);
    std::printf("[ bvh export ] %s: %lld frames; reenact's reader max %.4f mm mean %.4f mm\n", in.name.c_str(),
                static_cast<long long>(expected.frames), mine.max_m * 1000, mine.mean_m * 1000);
    EXPECT_LT(mine.max_m, 0.001);
    if (!blender) continue;
    const char* keep = std::getenv("REENACT_BLENDER_RENDER_DIR");  // for the README's picture
    const std::string png =
        keep && in.fps == 0 && in.file == sequences().track ? (fs::path(keep) / "blender_frame40.png").string() : "";
    const Errors theirs = blender_errors(bvh, expected, 0.01, "y", png);
    std::printf("[ bvh export ] %s: Blender import max %.3f mm mean %.3f mm\n", in.name.c_str(), theirs.max_m * 1000,
                theirs.mean_m * 1000);
    EXPECT_LT(theirs.max_m, 0.01);
  }
  if (!blender) GTEST_SKIP() << "reenact's reader checked; Blender is not installed, so its import was not "
                                "(apt install blender, or scripts/setup.sh --blender)";
}

TEST(BvhExport, ZUpInMetresImportsInBlenderAsIs) {
  if (!have_blender()) GTEST_SKIP() << "Blender is not installed (apt install blender, or scripts/setup.sh --blender)";
  test::TempDir dir;
  const std::string bvh = dir.file("z.bvh");
  const std::string file = test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh");
  ASSERT_EQ(reenact("motion convert " + shell_quote(file) + " --fps 10 --up z --bvh-unit m --rotation-order XYZ -o " +
                    shell_quote(bvh)).exit_code, 0);
  const Errors e = blender_errors(bvh, normalized_input(file, 10), 1.0, "z");
  EXPECT_LT(e.max_m, 0.01);
}

TEST(BvhExport, BehaviorTransferAndSampleWriteBvhBesideTheNpz) {
  test::TempDir dir;
  const std::string& track = sequences().track;
  const std::string source = dir.file("source.npz");
  ASSERT_EQ(reenact("motion convert " + shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh")) +
                    " --fps 25 -o " + shell_quote(source)).exit_code, 0);
  auto r = reenact("behavior transfer --source " + shell_quote(source) + " --target " + shell_quote(track) + " -o " +
                   shell_quote(dir.file("t.npz")) + " --bvh " + shell_quote(dir.file("t.bvh")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PoseSequence result = load_pose_sequence(dir.file("t.npz"));
  EXPECT_LT(reader_errors(dir.file("t.bvh"), io::bvh_normalized(result)).max_m, 0.001);

  r = reenact("behavior sample --target " + shell_quote(track) + " -n 2 -o " + shell_quote(dir.file("s.npz")) +
              " --bvh " + shell_quote(dir.file("s.bvh")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir.file("s_0.bvh")));
  EXPECT_TRUE(fs::exists(dir.file("s_1.bvh")));
  EXPECT_LT(reader_errors(dir.file("s_0.bvh"), io::bvh_normalized(load_pose_sequence(dir.file("s.npz")))).max_m, 0.001);

  // A --bvh that is not a .bvh fails before any work, writing nothing.
  r = reenact("behavior transfer --source " + shell_quote(source) + " --target " + shell_quote(track) + " -o " +
              shell_quote(dir.file("u.npz")) + " --bvh " + shell_quote(dir.file("u.txt")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("must end in .bvh"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("u.npz")));
  // --raw with a .bvh output, and an unknown output extension, are usage errors.
  EXPECT_EQ(reenact("motion convert " + shell_quote(source) + " --raw -o " + shell_quote(dir.file("r.bvh"))).exit_code, 2);
  EXPECT_EQ(reenact("motion convert " + shell_quote(source) + " -o " + shell_quote(dir.file("r.csv"))).exit_code, 2);
  EXPECT_EQ(reenact("motion convert " + shell_quote(source) + " --up x -o " + shell_quote(dir.file("r.bvh"))).exit_code,
            2);
}

}  // namespace
}  // namespace reenact
