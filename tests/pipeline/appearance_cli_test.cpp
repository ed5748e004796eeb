// The appearance stage as a user runs it, on a real clip (70 frames of the aerobics video): person
// dataset, a short training that lowers the held-out L1 and resumes exactly, rendering (crops and
// --paste), evaluation, and the error cases (nobody in the video, too few frames, unreadable model,
// a model of another resolution).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/npz.h"
#include "io/video_reader.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

test::CommandResult run(const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 " + args);
}

// A small network, no perceptual term: seconds per run on one thread.
std::string tiny_config(int resolution, int steps) {
  std::ostringstream y;
  y << "network: {resolution: " << resolution << ", base_channels: 8, max_channels: 16, blocks_per_scale: 1}\n"
    << "objective: {perceptual: none}\n"
    << "training: {steps: " << steps << ", batch: 4, lr: 2.0e-3, checkpoint_every: 10, grid_every: 20, eval_every: 10}\n";
  return y.str();
}

// One column of the training CSV.
std::vector<std::string> csv_column(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  std::string header, line;
  std::getline(in, header);
  int col = 0;
  {
    std::istringstream h(header);
    std::string c;
    for (int i = 0; std::getline(h, c, ','); ++i)
      if (c == name) col = i;
  }
  std::vector<std::string> out;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string c;
    for (int i = 0; std::getline(l, c, ','); ++i)
      if (i == col) out.push_back(c);
  }
  return out;
}

class AppearanceCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir;
    const std::string video = shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4"));
    for (int size : {32, 256}) {
      const auto r = run("appearance dataset " + video + " --max-frames 70 --size " + std::to_string(size) + " -o " +
                         shell_quote(tmp_->file("d" + std::to_string(size) + ".npz")) + (size == 32 ? " --json" : ""));
      ASSERT_EQ(r.exit_code, 0) << r.err;
      if (size == 32) summary_ = r.out;
    }
    std::ofstream(tmp_->file("tiny.yaml")) << tiny_config(32, 40);
    std::ofstream(tmp_->file("tiny128.yaml")) << tiny_config(128, 2);
    const std::string data = " --data " + shell_quote(tmp_->file("d32.npz")) + " --config " + shell_quote(tmp_->file("tiny.yaml"));
    const auto untrained = run("train appearance" + data + " --steps 1 -o " + shell_quote(tmp_->file("untrained.pt")));
    ASSERT_EQ(untrained.exit_code, 0) << untrained.err;
    const auto whole = run("train appearance" + data + " -o " + shell_quote(tmp_->file("whole.pt")));
    ASSERT_EQ(whole.exit_code, 0) << whole.err;
    const auto first = run("train appearance" + data + " --stop-after 20 -o " + shell_quote(tmp_->file("split.pt")));
    ASSERT_EQ(first.exit_code, 0) << first.err;
    checkpoint_after_stop_ = fs::exists(tmp_->file("split.pt.ckpt"));
    const auto second = run("train appearance" + data + " --resume -o " + shell_quote(tmp_->file("split.pt")));
    ASSERT_EQ(second.exit_code, 0) << second.err;
    const auto pose = run("pose " + video + " --max-frames 12 -o " + shell_quote(tmp_->file("poses.npz")));
    ASSERT_EQ(pose.exit_code, 0) << pose.err;
  }
  static void TearDownTestSuite() { delete tmp_; }
  static test::TempDir* tmp_;
  static std::string summary_;
  static bool checkpoint_after_stop_;
};
test::TempDir* AppearanceCli::tmp_ = nullptr;
std::string AppearanceCli::summary_;
bool AppearanceCli::checkpoint_after_stop_ = false;

TEST_F(AppearanceCli, DatasetHoldsNumpyReadableCropsSplitByTimeWithAGap) {
  const auto j = nlohmann::json::parse(summary_);
  EXPECT_EQ(j["crop_size"], 32);
  // 70 frames at 29.97 fps: the last 15 % (from 2.0 s) held out, the second before it dropped.
  EXPECT_EQ(j["videos"][0]["held_out"].get<int>() + j["videos"][0]["train"].get<int>(), 70 - 30);
  const auto py = test::run_command("/usr/bin/python3 -c " + shell_quote(
      "import numpy as np; d = np.load('" + tmp_->file("d32.npz") + "'); h = d['held_out']; t = d['pts_s'];"
      "print(d['images'].shape[1:], d['masks'].shape[1:], d['joints'].shape[1:], d['landmarks'].shape[1:],"
      " bool(t[h].min() - t[~h].max() >= 1.0), bool(d['masks'].mean() > 10))"));
  EXPECT_EQ(py.out, "(32, 32, 3) (32, 32) (17, 3) (33, 3) True True\n") << py.err;
}

TEST_F(AppearanceCli, TrainingLowersHeldOutL1AndResumesExactly) {
  const auto before = csv_column(tmp_->file("untrained.csv"), "test_l1");
  const auto after = csv_column(tmp_->file("whole.csv"), "test_l1");
  ASSERT_FALSE(before.empty());
  ASSERT_EQ(after.size(), 2u);  // records at steps 25 and 40 (the last one evaluated)
  EXPECT_LT(std::stod(after.back()), 0.8 * std::stod(before.back()));
  EXPECT_TRUE(checkpoint_after_stop_);
  EXPECT_FALSE(fs::exists(tmp_->file("split.pt.ckpt")));  // removed when training completed
  // Interrupted and resumed, the run is the uninterrupted one: same losses at every record.
  EXPECT_EQ(csv_column(tmp_->file("split.csv"), "loss"), csv_column(tmp_->file("whole.csv"), "loss"));
  EXPECT_GT(fs::file_size(tmp_->file("whole.png")), 1000u);
  EXPECT_GT(fs::file_size(tmp_->file("whole.grid.png")), 1000u);
}

TEST_F(AppearanceCli, FineTunesFromAPretrainedModel) {
  const auto r = run("train appearance --init " + shell_quote(tmp_->file("whole.pt")) + " --data " +
                     shell_quote(tmp_->file("d32.npz")) + " --steps 25 -o " + shell_quote(tmp_->file("tuned.pt")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Starts where the pre-trained model is: its first record is already below the fresh run's.
  const auto tuned = csv_column(tmp_->file("tuned.csv"), "l1"), fresh = csv_column(tmp_->file("whole.csv"), "l1");
  ASSERT_EQ(tuned.size(), 1u);
  EXPECT_LT(std::stod(tuned[0]), std::stod(fresh[0]));
}

TEST_F(AppearanceCli, RendersCropsAndPastesIntoTheFrame) {
  const std::string model = shell_quote(tmp_->file("whole.pt")), poses = shell_quote(tmp_->file("poses.npz"));
  const std::string video = test::data_file("videos/romp_sample_video2_aerobics.mp4");
  const auto dir = run("appearance render --model " + model + " --poses " + poses + " --appearance " +
                       shell_quote(video + ":5") + " -o " + shell_quote(tmp_->file("crops")));
  ASSERT_EQ(dir.exit_code, 0) << dir.err;
  EXPECT_TRUE(fs::exists(tmp_->file("crops/crop_00011.png")));
  EXPECT_TRUE(fs::exists(tmp_->file("crops/alpha_00011.png")));
  const auto pasted = run("appearance render --paste --model " + model + " --poses " + poses + " --appearance " +
                          shell_quote(video) + " -o " + shell_quote(tmp_->file("pasted.mp4")));
  ASSERT_EQ(pasted.exit_code, 0) << pasted.err;
  const io::VideoInfo info = io::probe_video(tmp_->file("pasted.mp4"));
  EXPECT_EQ(info.frame_count, 12);
  EXPECT_EQ(info.width, 1920);
  EXPECT_EQ(info.height, 1080);
}

TEST_F(AppearanceCli, EvalScoresModelAndBaselines) {
  const auto r = run("eval appearance --json --model " + shell_quote(tmp_->file("whole.pt")) + " --data " +
                     shell_quote(tmp_->file("d32.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_GE(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][0]["method"], "model");
  EXPECT_EQ(j["rows"][1]["method"], "nearest neighbour");
  EXPECT_GT(j["rows"][0]["psnr"].get<double>(), 10);
  EXPECT_GT(j["rows"][1]["ssim"].get<double>(), 0.3);
}

TEST_F(AppearanceCli, ModelOfAnotherResolutionIsExitCode5) {
  const auto train = run("train appearance --config " + shell_quote(tmp_->file("tiny128.yaml")) + " --data " +
                         shell_quote(tmp_->file("d256.npz")) + " -o " + shell_quote(tmp_->file("m128.pt")));
  EXPECT_EQ(train.exit_code, 5) << train.err;
  EXPECT_NE(train.err.find("128² crops"), std::string::npos) << train.err;
  EXPECT_NE(train.err.find("--size 128"), std::string::npos) << train.err;
  EXPECT_FALSE(fs::exists(tmp_->file("m128.pt")));
  const auto eval = run("eval appearance --model " + shell_quote(tmp_->file("whole.pt")) + " --data " +
                        shell_quote(tmp_->file("d256.npz")));
  EXPECT_EQ(eval.exit_code, 5) << eval.err;
}

TEST_F(AppearanceCli, BadInputsGiveExitCodesAndLeaveNothing) {
  const std::string clip = tmp_->file("pattern.mp4");
  test::ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=10 -t 1 -c:v libx264 -pix_fmt yuv420p " + shell_quote(clip));
  const auto nobody = run("appearance dataset " + shell_quote(clip) + " -o " + shell_quote(tmp_->file("x.npz")));
  EXPECT_EQ(nobody.exit_code, 6) << nobody.err;
  EXPECT_NE(nobody.err.find("pattern.mp4"), std::string::npos) << nobody.err;
  const auto few = run("appearance dataset " + shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
                       " --max-frames 15 -o " + shell_quote(tmp_->file("x.npz")));
  EXPECT_EQ(few.exit_code, 3) << few.err;
  EXPECT_NE(few.err.find("training frames"), std::string::npos) << few.err;
  EXPECT_FALSE(fs::exists(tmp_->file("x.npz")));
  EXPECT_FALSE(fs::exists(tmp_->file("x.npz.part")));
  std::ofstream(tmp_->file("junk.pt")) << "not a model";
  const auto junk = run("appearance render --model " + shell_quote(tmp_->file("junk.pt")) + " --poses " +
                        shell_quote(tmp_->file("poses.npz")) + " --appearance " +
                        shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) + " -o " +
                        shell_quote(tmp_->file("y.mp4")));
  EXPECT_EQ(junk.exit_code, 5) << junk.err;
  EXPECT_NE(junk.err.find("junk.pt"), std::string::npos) << junk.err;
  EXPECT_FALSE(fs::exists(tmp_->file("y.mp4")));
  const auto out = run("train appearance --config " + shell_quote(tmp_->file("tiny.yaml")) + " --data " +
                       shell_quote(tmp_->file("d32.npz")) + " -o /nonexistent/folder/m.pt");
  EXPECT_EQ(out.exit_code, 7) << out.err;
}

}  // namespace
}  // namespace reenact
