// The appearance stage as a user runs it, on a real clip (70 frames of the aerobics video): person
// dataset, a short training that lowers the held-out L1 and resumes exactly, rendering (crops and
// --paste), evaluation, and the error cases (nobody in the video, too few frames, unreadable model,
// a model of another resolution).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>

#include "appearance/person_dataset.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/appearance_fit.h"
#include "pipeline/transfer/tracked_video.h"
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

const std::string kVideo = "videos/romp_sample_video2_aerobics.mp4";

// A 32 px person dataset of the clip's first 70 frames; the JSON summary in `summary`.
void build_dataset(const test::TempDir& tmp, std::string* summary = nullptr) {
  const auto r = run("appearance dataset " + shell_quote(test::data_file(kVideo)) + " --max-frames 70 --size 32 --json -o " +
                     shell_quote(tmp.file("d32.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  if (summary) *summary = r.out;
}

TEST(AppearanceCli, DatasetHoldsNumpyReadableCropsSplitByTimeWithAGap) {
  test::TempDir tmp;
  std::string summary;
  build_dataset(tmp, &summary);
  const auto j = nlohmann::json::parse(summary);
  EXPECT_EQ(j["crop_size"], 32);
  // 70 frames at 29.97 fps: the last 15 % (from 2.0 s) held out, the second before it dropped.
  EXPECT_EQ(j["videos"][0]["held_out"].get<int>() + j["videos"][0]["train"].get<int>(), 70 - 30);
  const auto py = test::run_command("/usr/bin/python3 -c " + shell_quote(
      "import numpy as np; d = np.load('" + tmp.file("d32.npz") + "'); h = d['held_out']; t = d['pts_s'];"
      "print(d['images'].shape[1:], d['masks'].shape[1:], d['joints'].shape[1:], d['landmarks'].shape[1:],"
      " bool(t[h].min() - t[~h].max() >= 1.0), bool(d['masks'].mean() > 10))"));
  EXPECT_EQ(py.out, "(32, 32, 3) (32, 32) (17, 3) (33, 3) True True\n") << py.err;
}

// One track for every stage: the dataset command tracks the target as the transfer does (the
// transfer finds that track in the cache), and the fit's crops along it are the command's crops;
// with --pose-model lite the fit's crops follow the lite track.
TEST(AppearanceCli, TheFitCropsAlongTheTransfersOwnTrackAsTheDatasetCommandDoes) {
  test::TempDir tmp;
  setenv("XDG_CACHE_HOME", tmp.file("cache").c_str(), 1);  // this process and the command it runs
  const std::string target = std::string(REENACT_SOURCE_DIR) + "/demo/target_aerobics.mp4";
  const auto r = run("appearance dataset " + shell_quote(target) + " --size 32 --held-out 0.1 --gap 0.3 -o " +
                     shell_quote(tmp.file("d.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  pipeline::TrackingRequest request;
  request.clean_plate = true;
  request.what = "target";
  const pipeline::TrackedVideo full = pipeline::track_video(target, request);
  EXPECT_TRUE(full.pose.from_cache) << "the transfer's target track is the one the dataset command made";
  const appearance::PersonDataset command = appearance::load_person_dataset(tmp.file("d.npz"));
  const appearance::PersonDataset fit = pipeline::fit_dataset(full.pose, 32);
  ASSERT_EQ(fit.frames.size(), command.frames.size());
  ASSERT_GT(fit.frames.size(), 60u);
  for (size_t i = 0; i < fit.frames.size(); ++i) {
    const appearance::PersonFrame &a = fit.frames[i], &b = command.frames[i];
    ASSERT_EQ(a.frame, b.frame);
    EXPECT_EQ(a.held_out, b.held_out);
    EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0) << "crop " << i;
    EXPECT_EQ(cv::norm(a.mask, b.mask, cv::NORM_INF), 0) << "mask " << i;
    for (int j = 0; j < 17; ++j) EXPECT_NEAR((a.joints.px[j] - b.joints.px[j]).norm(), 0, 1e-4);
  }

  request.landmark_model = "lite";
  const pipeline::TrackedVideo lite = pipeline::track_video(target, request);
  EXPECT_FALSE(lite.pose.from_cache);
  EXPECT_EQ(lite.pose.track.landmark_model, "blazepose-lite");
  const appearance::PersonDataset fit_lite = pipeline::fit_dataset(lite.pose, 32);
  ASSERT_FALSE(fit_lite.frames.empty());
  double moved = 0;
  for (const appearance::PersonFrame& f : fit_lite.frames) {
    ASSERT_TRUE(lite.joints[f.frame].has_value());
    const appearance::BodyKeypoints expected = appearance::to_crop(*lite.joints[f.frame], f.box, 32);
    for (int j = 0; j < 17; ++j) EXPECT_NEAR((f.joints.px[j] - expected.px[j]).norm(), 0, 1e-3) << f.frame << " " << j;
    for (const appearance::PersonFrame& g : fit.frames)
      if (g.frame == f.frame) moved = std::max(moved, double((f.joints.px[0] - g.joints.px[0]).norm()));
  }
  EXPECT_GT(moved, 0.05) << "the lite track's crops are not the full track's";
}

// RVM's matte instead of BlazePose's mask: another mask of the same person (close in area and
// overlap, not the same pixels), and a clear usage error for an unknown source.
TEST(AppearanceCli, RvmMaskCoversTheTrackedPerson) {
  test::TempDir tmp;
  build_dataset(tmp);
  const auto r = run("appearance dataset " + shell_quote(test::data_file(kVideo)) +
                     " --max-frames 70 --size 32 --mask rvm -o " + shell_quote(tmp.file("rvm.npz")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto py = test::run_command("/usr/bin/python3 -c " + shell_quote(
      "import numpy as np; b = np.load('" + tmp.file("d32.npz") + "')['masks'] / 255.0;"
      " m = np.load('" + tmp.file("rvm.npz") + "')['masks'] / 255.0;"
      " ratio = m.sum() / b.sum(); iou = ((m > 0.5) & (b > 0.5)).sum() / ((m > 0.5) | (b > 0.5)).sum();"
      " print(m.shape == b.shape, 0.7 < ratio < 1.4, 0.7 < iou < 0.999, ratio, iou)"));
  EXPECT_EQ(py.out.substr(0, 15), "True True True ") << py.out << py.err;
  const auto bad = run("appearance dataset " + shell_quote(test::data_file(kVideo)) + " --mask matte -o " +
                       shell_quote(tmp.file("x.npz")));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("blazepose or rvm"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(tmp.file("x.npz")));
}

// One test for the whole chain (each ctest process would otherwise rebuild the data and models).
TEST(AppearanceCli, TrainsResumesFineTunesRendersAndEvaluates) {
  test::TempDir tmp;
  build_dataset(tmp);
  std::ofstream(tmp.file("tiny.yaml")) << tiny_config(32, 40);
  std::ofstream(tmp.file("tiny128.yaml")) << tiny_config(128, 2);
  const std::string data = " --data " + shell_quote(tmp.file("d32.npz")) + " --config " + shell_quote(tmp.file("tiny.yaml"));
  ASSERT_EQ(run("train appearance" + data + " --steps 1 -o " + shell_quote(tmp.file("untrained.pt"))).exit_code, 0);
  const auto whole = run("train appearance" + data + " -o " + shell_quote(tmp.file("whole.pt")));
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  ASSERT_EQ(run("train appearance" + data + " --stop-after 20 -o " + shell_quote(tmp.file("split.pt"))).exit_code, 0);
  EXPECT_TRUE(fs::exists(tmp.file("split.pt.ckpt")));
  ASSERT_EQ(run("train appearance" + data + " --resume -o " + shell_quote(tmp.file("split.pt"))).exit_code, 0);

  // Training lowers the held-out L1, and a stopped + resumed run logs what the uninterrupted one does.
  const auto before = csv_column(tmp.file("untrained.csv"), "test_l1");
  const auto after = csv_column(tmp.file("whole.csv"), "test_l1");
  ASSERT_FALSE(before.empty());
  // Records every 25 steps and at every evaluation (eval_every 10): steps 10, 20, 25, 30, 40.
  EXPECT_EQ(csv_column(tmp.file("whole.csv"), "step"), (std::vector<std::string>{"10", "20", "25", "30", "40"}));
  ASSERT_EQ(after.size(), 5u);
  EXPECT_EQ(after[2], "-1");  // step 25: not an evaluation
  EXPECT_LT(std::stod(after.back()), 0.8 * std::stod(before.back()));
  EXPECT_FALSE(fs::exists(tmp.file("split.pt.ckpt")));  // removed when training completed
  EXPECT_EQ(csv_column(tmp.file("split.csv"), "loss"), csv_column(tmp.file("whole.csv"), "loss"));
  EXPECT_GT(fs::file_size(tmp.file("whole.png")), 1000u);
  EXPECT_GT(fs::file_size(tmp.file("whole.grid.png")), 1000u);

  // Fine-tuning starts where the pre-trained model is: its first record is below the fresh run's.
  const auto tuned = run("train appearance --init " + shell_quote(tmp.file("whole.pt")) + " --data " +
                         shell_quote(tmp.file("d32.npz")) + " --steps 25 -o " + shell_quote(tmp.file("tuned.pt")));
  ASSERT_EQ(tuned.exit_code, 0) << tuned.err;
  const auto tuned_l1 = csv_column(tmp.file("tuned.csv"), "l1"), fresh_l1 = csv_column(tmp.file("whole.csv"), "l1");
  ASSERT_EQ(tuned_l1.size(), 3u);  // steps 10, 20, 25; the first covers the same 10 steps as the fresh run's
  EXPECT_LT(std::stod(tuned_l1[0]), std::stod(fresh_l1[0]));

  // Rendering: crops and alphas in a folder, and pasted into the appearance video's frame size.
  const std::string video = test::data_file(kVideo);
  ASSERT_EQ(run("pose " + shell_quote(video) + " --max-frames 12 -o " + shell_quote(tmp.file("poses.npz"))).exit_code, 0);
  const std::string model = shell_quote(tmp.file("whole.pt")), poses = shell_quote(tmp.file("poses.npz"));
  const auto dir = run("appearance render --model " + model + " --poses " + poses + " --appearance " +
                       shell_quote(video + ":5") + " -o " + shell_quote(tmp.file("crops")));
  ASSERT_EQ(dir.exit_code, 0) << dir.err;
  EXPECT_TRUE(fs::exists(tmp.file("crops/crop_00011.png")));
  EXPECT_TRUE(fs::exists(tmp.file("crops/alpha_00011.png")));
  const auto pasted = run("appearance render --paste --model " + model + " --poses " + poses + " --appearance " +
                          shell_quote(video) + " -o " + shell_quote(tmp.file("pasted.mp4")));
  ASSERT_EQ(pasted.exit_code, 0) << pasted.err;
  const io::VideoInfo info = io::probe_video(tmp.file("pasted.mp4"));
  EXPECT_EQ(info.frame_count, 12);
  EXPECT_EQ(info.width, 1920);
  EXPECT_EQ(info.height, 1080);

  // Evaluation: the model and the nearest-neighbour baseline by the same code.
  const auto eval = run("eval appearance --json --model " + model + " --data " + shell_quote(tmp.file("d32.npz")));
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  const auto j = nlohmann::json::parse(eval.out);
  ASSERT_GE(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][0]["method"], "model");
  EXPECT_EQ(j["rows"][1]["method"], "nearest neighbour");
  EXPECT_GT(j["rows"][0]["psnr"].get<double>(), 10);
  EXPECT_GT(j["rows"][1]["ssim"].get<double>(), 0.3);
  // The judge against itself on the real frames is 0 by definition, wherever it finds keypoints.
  const auto& real = j["rows"].back();
  EXPECT_EQ(real["method"], "real frames");
  if (!real["pose_error_vs_real"].is_null()) {
    EXPECT_EQ(real["pose_error_vs_real"].get<double>(), 0.0);
  }
  EXPECT_TRUE(j["rows"][0].contains("pose_error_vs_real"));
  // The pose numbers per part: six pairs of keypoints, each with its error and missed share.
  ASSERT_TRUE(j["rows"][0].contains("pose_by_part"));
  EXPECT_EQ(j["rows"][0]["pose_by_part"].size(), 6u);
  for (const char* part : {"shoulders", "elbows", "wrists", "hips", "knees", "ankles"}) {
    ASSERT_TRUE(j["rows"][0]["pose_by_part"].contains(part)) << part;
    const auto& missed = j["rows"][0]["pose_by_part"][part]["missed"];
    if (!missed.is_null()) {
      EXPECT_LE(missed.get<double>(), 1.0) << part;
    }
  }

  // A model from a 128² config refuses 32² data: exit code 5 naming the fix, nothing written.
  const auto size = run("train appearance --config " + shell_quote(tmp.file("tiny128.yaml")) + " --data " +
                        shell_quote(tmp.file("d32.npz")) + " -o " + shell_quote(tmp.file("m128.pt")));
  EXPECT_EQ(size.exit_code, 5) << size.err;
  EXPECT_NE(size.err.find("128² crops"), std::string::npos) << size.err;
  EXPECT_NE(size.err.find("--size 128"), std::string::npos) << size.err;
  EXPECT_FALSE(fs::exists(tmp.file("m128.pt")));
  const auto unet = run("eval appearance --model " + model + " --baseline-unet " + model + " --data " +
                        shell_quote(tmp.file("d32.npz")));
  EXPECT_EQ(unet.exit_code, 2) << unet.err;  // --baseline-unet must be a model without appearance branch
}

TEST(AppearanceCli, BadInputsGiveExitCodesAndLeaveNothing) {
  test::TempDir tmp;
  const std::string clip = tmp.file("pattern.mp4");
  test::ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=10 -t 1 -c:v libx264 -pix_fmt yuv420p " + shell_quote(clip));
  const auto nobody = run("appearance dataset " + shell_quote(clip) + " -o " + shell_quote(tmp.file("x.npz")));
  EXPECT_EQ(nobody.exit_code, 6) << nobody.err;
  EXPECT_NE(nobody.err.find("pattern.mp4"), std::string::npos) << nobody.err;
  const auto few = run("appearance dataset " + shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
                       " --max-frames 15 -o " + shell_quote(tmp.file("x.npz")));
  EXPECT_EQ(few.exit_code, 3) << few.err;
  EXPECT_NE(few.err.find("training frames"), std::string::npos) << few.err;
  // A damaged video: --strict refuses it (exit 3).
  const std::string whole = tmp.file("faststart.mp4"), cut = tmp.file("cut.mp4");
  test::ffmpeg("-i " + shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
               " -t 4 -vf scale=-2:240 -c:v libx264 -movflags +faststart " + shell_quote(whole));
  ASSERT_EQ(test::run_command("(head -c " + std::to_string(fs::file_size(whole) * 2 / 3) + " " + shell_quote(whole) +
                              " > " + shell_quote(cut) + ")").exit_code, 0);
  const auto strict = run("appearance dataset --strict " + shell_quote(cut) + " -o " + shell_quote(tmp.file("x.npz")));
  EXPECT_EQ(strict.exit_code, 3) << strict.err;
  EXPECT_NE(strict.err.find("--strict"), std::string::npos) << strict.err;
  EXPECT_FALSE(fs::exists(tmp.file("x.npz")));
  EXPECT_TRUE(test::part_files(tmp.path()).empty());
  std::ofstream(tmp.file("junk.pt")) << "not a model";
  const auto junk = run("appearance render --model " + shell_quote(tmp.file("junk.pt")) + " --poses " +
                        shell_quote(tmp.file("junk.pt")) + " --appearance " +
                        shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) + " -o " +
                        shell_quote(tmp.file("y.mp4")));
  EXPECT_EQ(junk.exit_code, 5) << junk.err;
  EXPECT_NE(junk.err.find("junk.pt"), std::string::npos) << junk.err;
  EXPECT_FALSE(fs::exists(tmp.file("y.mp4")));
  std::ofstream(tmp.file("tiny.yaml")) << tiny_config(32, 40);
  const auto out = run("train appearance --config " + shell_quote(tmp.file("tiny.yaml")) + " --data " +
                       shell_quote(tmp.file("junk.pt")) + " -o /nonexistent/folder/m.pt");
  EXPECT_EQ(out.exit_code, 7) << out.err;
}

}  // namespace
}  // namespace reenact
