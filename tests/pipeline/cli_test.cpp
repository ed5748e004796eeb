// The `reenact` binary as a user runs it: results on stdout, one clear error line on stderr,
// exit codes from the README's table, frames dumped where asked.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>
#include <opencv2/imgcodecs.hpp>

#include "io/video/video_reader.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/progress.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;
using test::TempDir;

test::CommandResult reenact(const std::string& args) {
  return run_command(shell_quote(REENACT_BINARY) + " " + args);
}

int count_lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(Cli, InfoJsonEqualsTheLibraryProbe) {
  const std::string video = test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4");
  const auto r = reenact("info --json " + shell_quote(video));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const io::VideoInfo info = io::probe_video(video);
  EXPECT_EQ(j["width"], info.width);
  EXPECT_EQ(j["height"], info.height);
  EXPECT_EQ(j["fps"], "30000/1001");
  EXPECT_EQ(j["frame_count"], info.frame_count);
  EXPECT_EQ(j["codec"], "h264");
  EXPECT_EQ(j["audio_codec"], "aac");
  EXPECT_TRUE(r.err.empty()) << "stderr must stay quiet on success: " << r.err;
}

TEST(Cli, InfoOfSeveralFilesPrintsAnArray) {
  const auto r = reenact("info --json " + shell_quote(test::vtest_avi()) + " " +
                         shell_quote(test::data_file("videos/openpose_video.avi")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  EXPECT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["frame_count"], 795);
  EXPECT_EQ(j[1]["fps"], "50/1");
}

TEST(Cli, RunsAtensAvx512KernelsWhereTheCpuHasThemUnlessTold) {
  // Debian's libtorch 1.13 would run its AVX2 kernels there (pipeline/process/process_settings.h).
  const std::string cmd = shell_quote(REENACT_BINARY) + " --log-level debug info " + shell_quote(test::vtest_avi());
  const auto chosen = run_command("env -u ATEN_CPU_CAPABILITY " + cmd);
  ASSERT_EQ(chosen.exit_code, 0) << chosen.err;
  __builtin_cpu_init();
  const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
  EXPECT_EQ(chosen.err.find("ATen kernels: AVX512") != std::string::npos, avx512) << chosen.err;
  const auto told = run_command("ATEN_CPU_CAPABILITY=avx2 " + cmd);
  ASSERT_EQ(told.exit_code, 0) << told.err;
  EXPECT_NE(told.err.find("ATen kernels: AVX2"), std::string::npos) << told.err;
}

TEST(Cli, MissingVideoIsExitCode3WithOneLineNamingIt) {
  const auto r = reenact("info /nonexistent/dance.mp4");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/dance.mp4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
}

TEST(Cli, UnknownOptionIsUsageErrorExitCode2) {
  const auto r = reenact("info --frobnicate x.mp4");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos) << r.err;
  EXPECT_EQ(reenact("").exit_code, 2);  // a subcommand is required
}

TEST(Cli, HelpListsCommandsAndEndsWithAnExample) {
  const auto top = reenact("--help");
  EXPECT_EQ(top.exit_code, 0);
  for (const char* word : {"info", "frames", "--threads", "--log-level", "--quiet", "Exit codes"})
    EXPECT_NE(top.out.find(word), std::string::npos) << word;
  const auto frames = reenact("frames --help");
  EXPECT_EQ(frames.exit_code, 0);
  EXPECT_NE(frames.out.find("Example:"), std::string::npos);
  EXPECT_NE(frames.out.find("--every"), std::string::npos);
}

TEST(Cli, VersionReportsTheBlasInUse) {
  const auto r = reenact("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("OpenBLAS"), std::string::npos) << "scripts/setup.sh selects OpenBLAS-OpenMP: " << r.out;
}

// The data folder is found from the binary (build/share/reenact beside build/pipeline/reenact,
// io/data_dir.h), never compiled in; REENACT_DATA_DIR overrides it, and a folder without the
// models makes the error of a command that needs one name the file there.
TEST(Cli, DataFolderIsFoundFromTheBinaryOrTheEnvironment) {
  const fs::path beside = fs::path(REENACT_BINARY).parent_path().parent_path() / "share" / "reenact";
  const auto r = run_command("env -u REENACT_DATA_DIR " + shell_quote(REENACT_BINARY) + " --version");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("  data:   " + beside.string() + "\n"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(beside / "models" / "behavior" / "cmu.pt"));

  TempDir tmp;
  const auto moved = run_command("REENACT_DATA_DIR=" + shell_quote(tmp.path().string()) + " " +
                                 shell_quote(REENACT_BINARY) + " --version");
  EXPECT_NE(moved.out.find("  data:   " + tmp.path().string() + "\n"), std::string::npos) << moved.out;
  const auto missing = run_command("env -u REENACT_BEHAVIOR_MODEL REENACT_DATA_DIR=" + shell_quote(tmp.path().string()) +
                                   " " + shell_quote(REENACT_BINARY) + " behavior sample --target " +
                                   shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/01_01.bvh")) + " -n 1 -o " +
                                   shell_quote(tmp.file("s.npz")));
  EXPECT_EQ(missing.exit_code, 5) << missing.err;
  EXPECT_NE(missing.err.find((tmp.path() / "models/behavior/cmu.pt").string()), std::string::npos) << missing.err;
}

TEST(Cli, FramesDumpsTheRequestedFramesAsPng) {
  TempDir tmp;
  const std::string video = test::vtest_avi();
  const std::string out = tmp.file("frames");
  const auto r = reenact("-q frames " + shell_quote(video) + " -o " + shell_quote(out) +
                         " --every 10 --start 1.5 --count 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(out)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  const std::vector<std::string> expected = {"frame_000015.png", "frame_000025.png", "frame_000035.png",
                                             "frame_000045.png"};
  EXPECT_EQ(names, expected);
  // Pixels are exactly the decoded frame 25.
  io::VideoReader reader(video);
  reader.seek_frame(25);
  io::Frame frame;
  ASSERT_TRUE(reader.read(frame));
  const cv::Mat png = cv::imread((fs::path(out) / "frame_000025.png").string());
  EXPECT_EQ(cv::norm(png, frame.bgr, cv::NORM_INF), 0.0);
}

TEST(Cli, FramesIntoAFileIsOutputErrorExitCode7) {
  TempDir tmp;
  const std::string file = tmp.file("not_a_dir");
  std::ofstream(file) << "x";
  const auto r = reenact("frames " + shell_quote(test::vtest_avi()) + " -o " + shell_quote(file) + " --count 1");
  EXPECT_EQ(r.exit_code, 7);
  EXPECT_NE(r.err.find("not_a_dir"), std::string::npos) << r.err;
}

TEST(Cli, FramesOfACorruptFileIsExitCode3AndWritesNothing) {
  TempDir tmp;
  const std::string bad = tmp.file("broken.mp4");
  std::ofstream(bad) << "not a video";
  const auto r = reenact("frames " + shell_quote(bad) + " -o " + shell_quote(tmp.file("out")));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("broken.mp4"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("out")));
}

TEST(Progress, FormatsBarRateAndEta) {
  using pipeline::format_progress;
  EXPECT_EQ(format_progress("pose", 50, 200, 2.0, "fps", 10),
            "pose  [##........]  25%  50/200  25.0 fps  ETA 0:06");
  EXPECT_EQ(format_progress("pose", 200, 200, 4.0, "fps", 10),
            "pose  [##########] 100%  200/200  50.0 fps  ETA 0:00");
  EXPECT_EQ(format_progress("count", 30, 0, 3.0, "fps", 10), "count  30  10.0 fps  0:03");
  EXPECT_EQ(format_progress("x", 0, 10, 0.0, "fps", 4), "x  [....]   0%  0/10  0.0 fps  ETA ?");
}

// progress_wanted(quiet) in a child whose stdout and stderr are a fresh pseudo-terminal (tty) or
// /dev/null, whatever this test's own are: 1 = wanted, 0 = not, -1 = the child failed.
int progress_wanted_with(bool tty, bool quiet) {
  int master = -1, slave = -1;
  if (tty && openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = tty ? slave : ::open("/dev/null", O_WRONLY);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    _exit(pipeline::progress_wanted(quiet) ? 1 : 0);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (tty) ::close(master), ::close(slave);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Progress, ShownOnATerminalOnlyAndNeverWhenQuiet) {
  EXPECT_EQ(progress_wanted_with(true, false), 1);
  EXPECT_EQ(progress_wanted_with(true, true), 0);
  EXPECT_EQ(progress_wanted_with(false, false), 0);
  EXPECT_EQ(progress_wanted_with(false, true), 0);
}

}  // namespace
}  // namespace reenact

namespace reenact {
namespace {

// With every core kept busy by other processes, a model command left to choose its thread count
// runs torch on the cores that are free (at least one) instead of spinning threads against the
// load; an explicit --threads is kept, with a warning.
TEST(Cli, DefaultThreadCountFollowsTheFreeCores) {
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  if (cores > 8) GTEST_SKIP() << cores << " cores: the busy loops of this test cannot fill them reliably";
  std::string loops;
  for (unsigned k = 0; k < cores; ++k) loops += "timeout 30 sh -c 'while :; do :; done' & pids=\"$pids $!\"; ";
  const std::string video = (std::filesystem::path(REENACT_SOURCE_DIR) / "demo/source_walk.mp4").string();
  TempDir tmp;
  // In ( ): run_command redirects the whole line's output.
  const auto r = run_command("(" + loops + shell_quote(REENACT_BINARY) + " --log-level info pose --model lite " +
                             shell_quote(video) + " -o " + shell_quote(tmp.file("t.npz")) +
                             "; status=$?; kill $pids; exit $status)");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cores busy: using 1 thread"), std::string::npos) << r.err;
  const auto chosen = run_command("(" + loops + shell_quote(REENACT_BINARY) + " --threads 2 --log-level info pose --model lite " +
                                  shell_quote(video) + " -o " + shell_quote(tmp.file("u.npz")) +
                                  "; status=$?; kill $pids; exit $status)");
  ASSERT_EQ(chosen.exit_code, 0) << chosen.err;
  if (cores >= 2) EXPECT_NE(chosen.err.find("use --threads 1"), std::string::npos) << chosen.err;
}

// Only other processes count: a thread of this one busy while the load is sampled (the behavior
// model loads beside the tracking) leaves the thread count alone. It took a warm transfer's render
// to one thread (the network 7.0 -> 10.0 s).
TEST(Cli, ThisProcesssOwnBusyThreadIsNoOtherLoad) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one core: nothing to leave alone";
  const int before = at::get_num_threads();
  at::set_num_threads(2);
  pipeline::fit_threads_to_load();
  if (at::get_num_threads() != 2) {  // other processes keep the machine busy: the case this is not
    at::set_num_threads(before);
    GTEST_SKIP() << "the machine is busy without us";
  }
  std::atomic<bool> stop{false};
  std::thread spin([&stop] {
    volatile uint64_t n = 0;
    while (!stop) n = n + 1;
  });
  pipeline::fit_threads_to_load();
  stop = true;
  spin.join();
  EXPECT_EQ(at::get_num_threads(), 2);
  at::set_num_threads(before);
}

}  // namespace
}  // namespace reenact

namespace reenact {
namespace {

// stdout carries the result only: with every log level, the --json output of the commands parses
// (the pose library once logged to stdout). `pose` on every shared video (its first 90 frames: the walker enters late).
TEST(Cli, JsonOnStdoutParsesAtEveryLogLevel) {
  TempDir tmp;
  std::vector<std::string> videos;
  for (const auto& e : std::filesystem::recursive_directory_iterator(test::data_dir() / "videos"))
    if (e.is_regular_file() && (e.path().extension() == ".mp4" || e.path().extension() == ".avi"))
      videos.push_back(e.path().string());
  std::sort(videos.begin(), videos.end());
  ASSERT_GE(videos.size(), 7u);
  auto parses = [](const test::CommandResult& r, const std::string& what) {
    EXPECT_EQ(r.exit_code, 0) << what << "\n" << r.err;
    try {
      (void)nlohmann::json::parse(r.out);
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": stdout is not JSON (" << e.what() << "):\n" << r.out.substr(0, 500);
    }
  };
  for (const std::string& v : videos)
    parses(reenact("--threads 1 --log-level debug pose --model lite --max-frames 90 --json " + shell_quote(v) + " -o " +
                   shell_quote(tmp.file("p.npz"))),
           "pose " + v);
  const std::string clip = videos.front();
  for (const char* level : {"trace", "debug", "info", "warn", "error", "off"}) {
    const std::string l = std::string("--log-level ") + level + " ";
    parses(reenact(l + "info --json " + shell_quote(clip)), std::string("info at ") + level);
    parses(reenact(l + "motion info --json " + shell_quote(test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh"))),
           std::string("motion info at ") + level);
    parses(reenact(l + "--threads 1 pose --model lite --max-frames 5 --json " + shell_quote(clip) + " -o " +
                   shell_quote(tmp.file("q.npz"))),
           std::string("pose at ") + level);
  }
  // -q with a JSON-printing batch: the summary alone on stdout.
  std::ofstream(tmp.file("jobs.csv")) << "id,command,video,model,options\nj,pose," << clip << ",lite,--max-frames 5\n";
  parses(reenact("-q --threads 1 batch --json " + shell_quote(tmp.file("jobs.csv")) + " -o " + shell_quote(tmp.file("out"))),
         "batch");
}

}  // namespace
}  // namespace reenact
