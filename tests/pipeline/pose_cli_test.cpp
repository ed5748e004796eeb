// `reenact pose` as a user runs it: the .npz numpy reads, the overlay video, and the error cases
// (nobody in the video, models missing).
#include <gtest/gtest.h>

#include <filesystem>

#include "io/core/pose_sequence.h"
#include "io/video/video_reader.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

test::CommandResult reenact(const std::string& args) {
  // One thread: ctest runs tests side by side, where two spinning OpenMP threads would crawl.
  return test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 " + args);
}

TEST(PoseCli, WritesTrackAndOverlay) {
  test::TempDir tmp;
  const std::string out = tmp.file("dumbbell.npz"), overlay = tmp.file("overlay.mp4");
  const auto r = reenact("pose " + shell_quote(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) +
                         " --max-frames 40 --json -o " + shell_quote(out) + " --overlay " + shell_quote(overlay));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["frames"], 40);
  EXPECT_EQ(summary["frames_with_pose"], 40);
  // The dumbbell man stands still: no footprint path to estimate the lens from, so 60° is assumed and
  // --json says why.
  EXPECT_EQ(summary["focal"]["source"], "assumed");
  EXPECT_NEAR(summary["focal"]["horizontal_fov_deg"].get<double>(), 60.0, 1e-9);
  EXPECT_FALSE(summary["focal"]["floor_estimate"]["determined"].get<bool>());
  EXPECT_FALSE(summary["focal"]["floor_estimate"]["note"].get<std::string>().empty());
  // Nor do his feet, side by side, measure the floor: up comes from the room's vertical edges (the
  // windows, the wall's corners), not from his trunk, which the landmarks lean 8° towards the camera.
  EXPECT_EQ(summary["up"]["source"], "verticals") << summary["up"].dump();
  EXPECT_TRUE(summary["up"]["verticals"]["found"].get<bool>());
  EXPECT_GE(summary["up"]["verticals"]["inliers"].get<int>(), 20);
  EXPECT_GT(summary["up"]["lean_deg"].get<double>(), 4.0);
  const PoseSequence body = load_pose_sequence(out);
  EXPECT_EQ(body.frames, 40);
  EXPECT_EQ(body.joints(), 17);
  EXPECT_NEAR(body.fps, 30000.0 / 1001.0, 1e-9);
  // A standing man about 5 m from the camera, upright (head above pelvis) in the lifted frame.
  EXPECT_GT(body.at(20, 10).y(), body.at(20, 0).y() + 0.4f);
  EXPECT_LT(body.at(20, 0).z(), -1.0f);
  const auto py = test::run_command("/usr/bin/python3 -c " + shell_quote(
      "import numpy as np; d = np.load('" + out + "'); print(d['landmarks_image'].shape, d['roi'].shape, "
      "d['camera_up_from_camera'].shape, str(d['landmark_model']), str(d['camera_focal_source']))"));
  EXPECT_EQ(py.out, "(40, 33, 5) (40, 4) (3, 3) blazepose-full assumed\n") << py.err;
  EXPECT_EQ(io::probe_video(overlay).frame_count, 40);
}

TEST(PoseCli, VideoWithoutAPersonIsExitCode6AndWritesNothing) {
  test::TempDir tmp;
  const std::string clip = tmp.file("pattern.mp4");
  test::ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=10 -t 1 -c:v libx264 -pix_fmt yuv420p " + shell_quote(clip));
  const auto r = reenact("pose " + shell_quote(clip) + " -o " + shell_quote(tmp.file("p.npz")));
  EXPECT_EQ(r.exit_code, 6) << r.err;
  EXPECT_NE(r.err.find("no person"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("p.npz")));
}

TEST(PoseCli, BadPersonChoiceIsUsageError) {
  test::TempDir tmp;
  for (const char* person : {"index:x", "index:2x", "near:1", "tallest"}) {
    const auto r = reenact("pose " + shell_quote(test::data_file("videos/openpose_video.avi")) + " --person " + person +
                           " -o " + shell_quote(tmp.file("p.npz")));
    EXPECT_EQ(r.exit_code, 2) << person << ": " << r.err;
  }
}

TEST(PoseCli, MissingOutputFolderIsExitCode7BeforeAnyWork) {
  const auto r = reenact("pose " + shell_quote(test::data_file("videos/openpose_video.avi")) + " -o /nonexistent/p.npz");
  EXPECT_EQ(r.exit_code, 7) << r.err;
  EXPECT_NE(r.err.find("/nonexistent"), std::string::npos) << r.err;
}

TEST(PoseCli, MissingModelsAreExitCode5NamingTheFix) {
  test::TempDir tmp;
  const auto r = reenact("pose " + shell_quote(test::data_file("videos/openpose_video.avi")) + " --models " +
                         shell_quote(tmp.path().string()) + " -o " + shell_quote(tmp.file("p.npz")));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find("scripts/setup.sh"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace reenact

namespace reenact {
namespace {

// A truncated video: a warning and the numbers in --json; with --strict, exit 3 and no output.
TEST(PoseCli, TruncatedVideoIsReportedAndStrictRefusesIt) {
  test::TempDir tmp;
  const std::string whole = tmp.file("faststart.mp4"), cut = tmp.file("cut.mp4");
  test::ffmpeg("-i " + shell_quote(test::data_file("videos/sports2d_demo4_walk_sideview.mp4")) +
               " -c copy -movflags +faststart " + shell_quote(whole));
  ASSERT_EQ(test::run_command("dd if=" + shell_quote(whole) + " of=" + shell_quote(cut) + " bs=500000 count=1 status=none").exit_code, 0);
  auto r = reenact("pose --model lite --json " + shell_quote(cut) + " -o " + shell_quote(tmp.file("p.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["video_integrity"]["truncated"].get<bool>());
  EXPECT_EQ(j["video_integrity"]["frames_expected"], 401);
  EXPECT_NE(r.err.find("of the 401 its header announces"), std::string::npos) << r.err;
  r = reenact("pose --model lite --strict " + shell_quote(cut) + " -o " + shell_quote(tmp.file("q.npz")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("cut.mp4"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp.file("q.npz")));
}

}  // namespace
}  // namespace reenact
