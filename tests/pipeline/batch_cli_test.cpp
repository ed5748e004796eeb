// `reenact batch`: the CSV format and its errors, shard arithmetic (explicit and from Slurm's array
// variables), and real jobs on the demo clips — a job with a missing input fails alone (exit 9),
// finished jobs are skipped on a rerun, and after a `kill -9` of the batch in the middle of a job
// the rerun finishes the rest, redoes nothing, leaves no .part file, and every output is valid.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "io/core/error.h"
#include "io/core/pose_sequence.h"
#include "io/video/frame.h"
#include "io/video/video_reader.h"
#include "pipeline/batch/batch_jobs.h"
#include "pipeline/batch/batch_runner.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::shell_quote;

std::string demo(const std::string& name) { return (fs::path(REENACT_SOURCE_DIR) / "demo" / name).string(); }

std::string write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

std::vector<json> status_lines(const fs::path& out) {
  std::vector<json> lines;
  std::ifstream in(out / "status.jsonl");
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  return lines;
}

test::CommandResult batch(const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 batch " + args);
}

int64_t video_frames(const std::string& path) {
  io::VideoReader reader(path);
  io::Frame frame;
  while (reader.read(frame)) {
  }
  return reader.frames_read();
}

TEST(BatchCsv, ParsesQuotesAndBuildsCommandLines) {
  EXPECT_EQ(parse_csv("a,b\n\"x, y\",\"say \"\"hi\"\"\"\r\n\n"),
            (std::vector<std::vector<std::string>>{{"a", "b"}, {"x, y", "say \"hi\""}}));
  test::TempDir dir;
  const std::string csv = write(dir.path() / "jobs.csv",
                                "# comment line\n"
                                "id,command,source,target,video,at,seed,options,output\n"
                                "t1,transfer,src.mp4,/abs/tgt.mp4,,2.5s,,\"--crf 20 --audio none\",\n"
                                "s1,sample,,tgt.mp4,,,7,,samples/s1.mp4\n"
                                "p1,pose,,,clip.mp4,,,,\n"
                                "bad1,transfer,,tgt.mp4,,,,,\n"
                                "bad2,pose,,,clip.mp4,,3,,\n"
                                "bad3,pose,,,clip.mp4,,,,../outside.npz\n");
  const std::vector<BatchJob> jobs = read_batch_csv(csv, (dir.path() / "out").string());
  ASSERT_EQ(jobs.size(), 6u);
  const std::string base = dir.path().string();
  EXPECT_EQ(jobs[0].args, (std::vector<std::string>{"transfer", base + "/src.mp4", "/abs/tgt.mp4", "--at", "2.5s", "--crf",
                                                     "20", "--audio", "none", "-o", base + "/out/t1.mp4"}));
  EXPECT_EQ(jobs[0].error, "");
  EXPECT_EQ(jobs[1].output, base + "/out/samples/s1.mp4");
  EXPECT_NE(std::find(jobs[1].args.begin(), jobs[1].args.end(), "--seed"), jobs[1].args.end());
  EXPECT_EQ(jobs[2].output, base + "/out/p1.npz");
  EXPECT_NE(jobs[3].error.find("needs the 'source' column"), std::string::npos) << jobs[3].error;
  EXPECT_NE(jobs[4].error.find("'seed' is an option of transfer and sample"), std::string::npos) << jobs[4].error;
  EXPECT_NE(jobs[5].error.find("inside OUTDIR"), std::string::npos) << jobs[5].error;
  // The settings hash follows the command line and the inputs' content.
  BatchJob other = jobs[2];
  other.args.push_back("--model");
  EXPECT_NE(settings_hash(jobs[2]), settings_hash(other));
  EXPECT_EQ(settings_hash(jobs[2]), settings_hash(jobs[2]));

  auto fails = [&](const std::string& text, const std::string& needle) {
    try {
      read_batch_csv(write(dir.path() / "bad.csv", text), dir.file("out"));
      ADD_FAILURE() << "accepted: " << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  fails("", "needs a header row");
  fails("id,command,vidoe\np,pose,x.mp4\n", "unknown column 'vidoe'");
  fails("command,video\npose,x.mp4\n", "no 'id' column");
  fails("id,command,video\np,pose,a.mp4\np,pose,b.mp4\n", "'p' repeats");
  fails("id,command,video\nno/slash,pose,a.mp4\n", "must be letters");
  fails("id,command\n\"open,pose\n", "not closed");
}

TEST(BatchShard, ExplicitAndFromSlurmArrays) {
  EXPECT_EQ(parse_shard("2/4").index, 2);
  EXPECT_EQ(parse_shard("2/4").count, 4);
  for (const char* bad : {"4/4", "-1/2", "1", "a/2", "1/0"}) EXPECT_THROW(parse_shard(bad), Error) << bad;
  std::vector<BatchJob> jobs(10);
  for (int k = 0; k < 10; ++k) jobs[k].id = std::to_string(k);
  std::vector<std::string> seen;
  for (int i = 0; i < 3; ++i)
    for (const BatchJob& j : select_shard(jobs, {i, 3})) seen.push_back(j.id);
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen.size(), 10u) << "every row in exactly one shard";
  EXPECT_EQ(std::unique(seen.begin(), seen.end()), seen.end());
  EXPECT_EQ(select_shard(jobs, {1, 3}).size(), 3u);  // rows 1, 4, 7

  unsetenv("SLURM_ARRAY_TASK_ID");
  EXPECT_FALSE(shard_from_slurm_env().has_value());
  setenv("SLURM_ARRAY_TASK_ID", "3", 1);
  setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  setenv("SLURM_ARRAY_TASK_MIN", "1", 1);  // --array=1-4
  EXPECT_EQ(shard_from_slurm_env()->text(), "2/4");
  setenv("SLURM_ARRAY_TASK_ID", "9", 1);  // --array=1,9: not contiguous
  EXPECT_THROW(shard_from_slurm_env(), Error);
  unsetenv("SLURM_ARRAY_TASK_ID");
  unsetenv("SLURM_ARRAY_TASK_COUNT");
  unsetenv("SLURM_ARRAY_TASK_MIN");
}

TEST(BatchRun, BadJobFailsAloneFinishedJobsAreSkippedAndAKillIsFinishedByARerun) {
  test::TempDir dir;
  const fs::path out = dir.path() / "out";
  const std::string csv =
      write(dir.path() / "jobs.csv",
            "id,command,video,poses,appearance,model,output\n"
            "walk,pose,\"" + demo("source_walk.mp4") + "\",,,lite,tracks/walk.npz\n"
            "render,appearance render,,tracks_fixture.npz,\"" + demo("target_aerobics.mp4") + "\",\"" +
                (fs::path(REENACT_SOURCE_DIR) / "models/appearance/default.pt").string() + "\",render.mp4\n"
            "missing,pose,no_such_clip.mp4,,,,\n"
            "aero,pose,\"" + demo("target_aerobics.mp4") + "\",,,lite,\n");
  // The render job's poses: a pose track of the walk made beforehand (an input, not a batch output).
  ASSERT_EQ(test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 pose --model lite " +
                              shell_quote(demo("source_walk.mp4")) + " -o " + shell_quote(dir.file("tracks_fixture.npz")))
                .exit_code,
            0);

  // First run, killed with SIGKILL while the second job (the render) is under way.
  const pid_t pid = fork();
  if (pid == 0) {
    const int null = open("/dev/null", O_WRONLY);
    dup2(null, STDOUT_FILENO);
    dup2(null, STDERR_FILENO);
    execl(REENACT_BINARY, REENACT_BINARY, "-q", "--threads", "1", "batch", csv.c_str(), "-o", out.c_str(), nullptr);
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (status_lines(out).empty() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(status_lines(out).size(), 1u) << "the first job did not finish in time";
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // into the render
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(status_lines(out).size(), 1u) << "the render finished before the kill; the test did not test a kill";
  EXPECT_FALSE(fs::exists(out / "render.mp4"));

  // Rerun: the walk is skipped, the render is redone, the missing clip fails alone (exit 9).
  test::CommandResult r = batch(shell_quote(csv) + " -o " + shell_quote(out.string()) + " --json");
  EXPECT_EQ(r.exit_code, 9) << r.err;
  const json summary = json::parse(r.out);
  EXPECT_EQ(summary["skipped"], 1);
  EXPECT_EQ(summary["done"], 2);
  EXPECT_EQ(summary["failed"], 1);
  const std::vector<json> lines = status_lines(out);
  ASSERT_EQ(lines.size(), 5u);
  std::map<std::string, json> last;
  for (const json& l : lines) last[l["job"]] = l;
  EXPECT_EQ(last["walk"]["state"], "skipped");
  EXPECT_EQ(last["render"]["state"], "done");
  EXPECT_EQ(last["aero"]["state"], "done");
  EXPECT_EQ(last["missing"]["state"], "failed");
  EXPECT_EQ(last["missing"]["exit_code"], 3);
  EXPECT_NE(last["missing"]["message"].get<std::string>().find("no_such_clip.mp4"), std::string::npos) << last["missing"];
  EXPECT_TRUE(fs::exists(out / "logs" / "missing.log"));

  // Every output valid: the tracks have the clips' frames, the render decodes to the poses' frames.
  EXPECT_EQ(load_pose_sequence((out / "tracks/walk.npz").string()).frames, video_frames(demo("source_walk.mp4")));
  EXPECT_EQ(load_pose_sequence((out / "aero.npz").string()).frames, video_frames(demo("target_aerobics.mp4")));
  EXPECT_EQ(video_frames((out / "render.mp4").string()), video_frames(demo("source_walk.mp4")));
  for (const auto& e : fs::recursive_directory_iterator(out))
    EXPECT_EQ(e.path().string().find(".part"), std::string::npos) << "left behind: " << e.path();

  // A third run redoes nothing that finished.
  r = batch(shell_quote(csv) + " -o " + shell_quote(out.string()) + " --json");
  EXPECT_EQ(json::parse(r.out)["skipped"], 3);
  // Changed settings (the CSV's model column) make a job run again.
  std::string text;
  {
    std::ifstream in(csv);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t at = text.find(",,,lite,\n");
  ASSERT_NE(at, std::string::npos);
  write(csv, text.replace(at, 9, ",,,full,\n"));
  r = batch(shell_quote(csv) + " -o " + shell_quote(out.string()) + " --json --shard 1/2");  // rows render, aero
  const json s = json::parse(r.out);
  EXPECT_EQ(s["selected"], 2);
  EXPECT_EQ(s["skipped"], 1);
  EXPECT_EQ(s["done"], 1) << "the aerobics track, now with the full model";
}

}  // namespace
}  // namespace reenact::pipeline
