// Stops from outside: SIGINT and SIGTERM during the long commands (pose, train behavior, train
// appearance, batch) — exit 130 / 143 within 2 s, the outputs in progress removed, a training's
// checkpoint kept and resumable (transfer: tests/pipeline/transfer_cli_test.cpp) — and a full disk
// (the file size limit, ulimit -f, which works unprivileged): exit 7, "disk is full", nothing left.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;

// The stop must come within 2 s (issue 12). Under ASan + UBSan (make test-asan) everything runs 2-4x
// slower, model loading included, so the same test allows 3x there: it checks memory, not speed.
#ifdef REENACT_SANITIZED
constexpr double kStopLimit_s = 6.0;
#else
constexpr double kStopLimit_s = 2.0;
#endif
using Clock = std::chrono::steady_clock;
using test::shell_quote;

test::CommandResult run(const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 " + args);
}

// Starts reenact with `args` (its output to `log`), waits until `ready` holds, sends `sig`, and
// returns the exit code and the seconds from the signal to the exit.
std::pair<int, double> interrupt(const std::vector<std::string>& args, const std::function<bool()>& ready, int sig,
                                 const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<std::string> all = {REENACT_BINARY, "-q", "--threads", "1"};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (FILE* f = std::freopen(log.c_str(), "w", stderr)) (void)f;
    execv(REENACT_BINARY, argv.data());
    _exit(127);
  }
  const auto t0 = Clock::now();
  while (!ready() && Clock::now() - t0 < std::chrono::seconds(180)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(ready()) << "the command never got there";
  const auto sent = Clock::now();
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  const double seconds = std::chrono::duration<double>(Clock::now() - sent).count();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), seconds};
}

// A dataset config of the CMU subject 02 clips, as data.yaml in `tmp`.
void write_cmu02_dataset(const test::TempDir& tmp) {
  std::ofstream(tmp.file("data.yaml"))
      << "data_root: " << test::data_dir().string() << "\ntest_fraction: 0.3\nsources:\n"
      << "  - {name: amc02, path: cmu_mocap/asf_amc/02, extension: .amc, fps: 120, licence: CMU, labels: cmu_index,"
         " split_by: clip}\n";
}

std::string read(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

TEST(Signals, PoseStopsAtTheNextFrameAndWritesNothing) {
  test::TempDir tmp;
  const std::string walk = test::data_file("videos/sports2d_demo4_walk_sideview.mp4");
  for (const auto& [sig, code] : {std::pair{SIGINT, 130}, std::pair{SIGTERM, 143}}) {
    const std::string out = tmp.file("walk.npz"), overlay = tmp.file("overlay.mp4");
    const auto [exit_code, seconds] = interrupt({"pose", "--model", "lite", walk, "-o", out, "--overlay", overlay},
                                                [&] { return fs::exists(overlay + ".part"); }, sig, tmp.file("log"));
    EXPECT_EQ(exit_code, code) << read(tmp.file("log"));
    EXPECT_LT(seconds, kStopLimit_s);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(overlay));
    EXPECT_FALSE(fs::exists(overlay + ".part"));
    EXPECT_NE(read(tmp.file("log")).find(sig == SIGINT ? "interrupted" : "terminated"), std::string::npos);
  }
}

TEST(Signals, TrainBehaviorKeepsItsCheckpointAndResumes) {
  test::TempDir tmp;
  write_cmu02_dataset(tmp);
  std::ofstream(tmp.file("tiny.yaml"))
      << "network: {latent_dim: 16, posture_hidden: [32], posture_frame_embed: 8}\n"
         "objective: {posture_steps: 2, dual_lr: 1.0e-3, info_budget_nats: 20}\n"
         "training: {epochs: 400, batch: 32, lr: 3.0e-3, lr_decay_epochs: [], freeze_last_epochs: 0}\n";
  const std::string model = tmp.file("m.pt");
  const auto [code, seconds] = interrupt({"train", "behavior", "--config", tmp.file("tiny.yaml"), "--data",
                                          tmp.file("data.yaml"), "-o", model},
                                         [&] { return fs::exists(model + ".ckpt"); }, SIGTERM, tmp.file("log"));
  EXPECT_EQ(code, 143) << read(tmp.file("log"));
  EXPECT_LT(seconds, kStopLimit_s);
  EXPECT_FALSE(fs::exists(model));
  ASSERT_TRUE(fs::exists(model + ".ckpt"));
  EXPECT_NE(read(tmp.file("log")).find("--resume"), std::string::npos);
  const auto resumed = run("train behavior --config " + shell_quote(tmp.file("tiny.yaml")) + " --data " +
                           shell_quote(tmp.file("data.yaml")) + " -o " + shell_quote(model) + " --resume --stop-after 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(fs::exists(model + ".ckpt"));
}

TEST(Signals, TrainAppearanceCheckpointsAtTheStopAndResumes) {
  test::TempDir tmp;
  ASSERT_EQ(run("appearance dataset " + shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
                " --max-frames 70 --size 32 -o " + shell_quote(tmp.file("d.npz")))
                .exit_code,
            0);
  std::ofstream(tmp.file("tiny.yaml"))
      << "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1}\n"
         "objective: {perceptual: none}\n"
         "training: {steps: 100000, batch: 4, lr: 2.0e-3, checkpoint_every: 100000, grid_every: 0, eval_every: 25}\n";
  const std::string model = tmp.file("a.pt");
  const auto [code, seconds] = interrupt({"train", "appearance", "--data", tmp.file("d.npz"), "--config",
                                          tmp.file("tiny.yaml"), "-o", model},
                                         [&] { return fs::exists(tmp.file("a.csv")); }, SIGINT, tmp.file("log"));
  EXPECT_EQ(code, 130) << read(tmp.file("log"));
  EXPECT_LT(seconds, kStopLimit_s);
  EXPECT_FALSE(fs::exists(model));
  ASSERT_TRUE(fs::exists(model + ".ckpt")) << "written at the stop, long before checkpoint_every";
  const auto resumed = run("train appearance --data " + shell_quote(tmp.file("d.npz")) + " --config " +
                           shell_quote(tmp.file("tiny.yaml")) + " -o " + shell_quote(model) + " --resume --stop-after 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(fs::exists(model));
}

TEST(Signals, BatchStopsItsJobsAndExits143OnSigterm) {
  test::TempDir tmp;
  const std::string walk = test::data_file("videos/sports2d_demo4_walk_sideview.mp4");
  std::ofstream(tmp.file("jobs.csv")) << "id,command,video,model\na,pose," << walk << ",lite\nb,pose," << walk << ",lite\n";
  const std::string out = tmp.file("out");
  const auto [code, seconds] = interrupt({"batch", tmp.file("jobs.csv"), "-o", out, "--jobs", "2"},
                                         [&] { return fs::exists(out + "/.batch/logs/a.log") || fs::exists(out + "/logs/a.log"); },
                                         SIGTERM, tmp.file("log"));
  EXPECT_EQ(code, 143) << read(tmp.file("log"));
  EXPECT_LT(seconds, kStopLimit_s);
  EXPECT_FALSE(fs::exists(out + "/a.npz"));
  EXPECT_FALSE(fs::exists(out + "/b.npz"));
  for (const auto& e : fs::recursive_directory_iterator(out)) EXPECT_NE(e.path().extension(), ".part") << e.path();
}

// ulimit -f 64: 32 kB per file (sh counts 512-byte blocks). The overlay video, and a behavior model's checkpoint, outgrow it.
TEST(DiskFull, WritersSayTheDiskIsFullAndLeaveNothing) {
  test::TempDir tmp;
  const std::string out = tmp.file("d.npz"), overlay = tmp.file("ov.mp4");
  const auto pose = test::run_command("(ulimit -f 64 && exec " + shell_quote(REENACT_BINARY) + " -q --threads 1 pose --model lite " +
                                      shell_quote(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) +
                                      " --max-frames 40 -o " + shell_quote(out) + " --overlay " + shell_quote(overlay) + ")");
  EXPECT_EQ(pose.exit_code, 7) << pose.err;
  EXPECT_NE(pose.err.find("disk is full"), std::string::npos) << pose.err;
  write_cmu02_dataset(tmp);
  std::ofstream(tmp.file("tiny.yaml"))
      << "network: {latent_dim: 16, posture_hidden: [32], posture_frame_embed: 8}\n"
         "training: {epochs: 1, batch: 32, lr_decay_epochs: [], freeze_last_epochs: 0}\n";
  const std::string model = tmp.file("m.pt");
  const auto train = test::run_command("(ulimit -f 64 && exec " + shell_quote(REENACT_BINARY) +
                                       " -q --threads 1 train behavior --config " + shell_quote(tmp.file("tiny.yaml")) +
                                       " --data " + shell_quote(tmp.file("data.yaml")) + " -o " + shell_quote(model) + ")");
  EXPECT_EQ(train.exit_code, 7) << train.err;
  EXPECT_NE(train.err.find("disk is full"), std::string::npos) << train.err;
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_TRUE(e.path().extension() == ".yaml" || e.path().filename() == "log" || e.path().extension() == ".csv" ||
                e.path().extension() == ".png")
        << "left behind: " << e.path();
}

}  // namespace
}  // namespace reenact
