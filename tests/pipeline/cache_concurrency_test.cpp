// Many processes, one cache (io/file_lock.h): `reenact transfer` runs started together onto one
// target share one pose track and one appearance fit — exactly one process fits, the others wait
// and reuse its model, and all outputs are the same; a fit killed with -9 frees its lock and the
// next process resumes it from the checkpoint; a part file left in the cache is never read; and
// `reenact batch --jobs 2` with four rows onto one target fits the person once. Real clips, a tiny
// appearance model (tests/pipeline/transfer_clips.h), a second or two of fitting.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "tests/pipeline/transfer_clips.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::Clips;
using test::shell_quote;

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<fs::path> files_ending(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() >= suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
      found.push_back(it->path());
  }
  return found;
}

// The decoded frames of a video, as ffmpeg's per-frame MD5s (stream timing lines dropped).
std::string frame_md5s(const std::string& video) {
  const auto r = test::run_command("ffmpeg -v error -i " + shell_quote(video) + " -f framemd5 - | grep -v '^#'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

struct Transfers {
  Clips clips;
  std::string tiny = clips.tiny_model();
  // fit_whole.yaml: the whole network trains, so a fit lasts long enough that processes started
  // together meet it under way (the default fit.yaml's frozen encoders finish the tiny model's steps
  // before the others arrive).
  std::string args(const std::string& out, const std::string& minutes = "0.1", const std::string& extra = "") const {
    return "--log-level info transfer " + shell_quote(clips.source) + " " + shell_quote(clips.target) +
           " --fit-appearance " + minutes + " --fit-config " +
           shell_quote(std::string(REENACT_SOURCE_DIR) + "/configs/appearance/fit_whole.yaml") +
           " --base-appearance-model " + shell_quote(tiny) + extra + " --json -o " + shell_quote(out);
  }
  // The command line without -q: the info lines (waiting, resumed) reach stderr.
  std::string loud(const std::string& reenact_args) const {
    std::string cmd = clips.command(reenact_args);
    return cmd.replace(cmd.find(" -q "), 4, " ");
  }
};

TEST(CacheConcurrency, FourTransfersOntoOneTargetFitItOnceAndAgree) {
  Transfers t;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const int n = 4;
  std::string script;
  for (int k = 0; k < n; ++k) {
    const std::string stem = t.clips.dir.file("run" + std::to_string(k));
    // 2 minutes at 2.5 s a step: 48 steps of the tiny model (a second or two), so the processes
    // that were waiting on the plate's lock meet the fit under way even on a loaded machine (10
    // steps were over before they arrived). Lossless (--crf 0): the decoded frames are the rendered
    // ones. At the default CRF x264 encodes the same frames a little differently in one process
    // out of a few (one macroblock, ±1 grey level; it follows the process's heap, not the frames).
    script += "(" + t.loud(t.args(stem + ".mp4", "2", " --crf 0")) + " > " + shell_quote(stem + ".json") + " 2> " + shell_quote(stem + ".log") + "; echo $? > " +
              shell_quote(stem + ".rc") + ") &\n";
  }
  script += "wait\n";
  std::ofstream(t.clips.dir.file("all.sh")) << script;
  ASSERT_EQ(test::run_command("bash " + shell_quote(t.clips.dir.file("all.sh"))).exit_code, 0);

  int fitted = 0, waited = 0, cached = 0, said_waiting = 0;
  std::string first_frames;
  for (int k = 0; k < n; ++k) {
    const std::string stem = t.clips.dir.file("run" + std::to_string(k));
    const std::string log = read(stem + ".log");
    ASSERT_EQ(read(stem + ".rc"), "0\n") << log;
    const json j = json::parse(read(stem + ".json"));
    const std::string how = j["appearance"]["fit"].get<std::string>();
    fitted += how == "fitted", waited += how == "waited", cached += how == "cached";
    if (how == "waited") {
      EXPECT_FALSE(j["appearance"]["fitted_by"].get<std::string>().empty());
      EXPECT_NE(log.find("waiting for the appearance fit"), std::string::npos) << log;
    }
    said_waiting += log.find("waiting for") != std::string::npos;
    const std::string frames = frame_md5s(stem + ".mp4");
    if (k == 0) first_frames = frames;
    EXPECT_EQ(frames, first_frames) << "output " << k << " (" << how << ") differs from output 0";
  }
  EXPECT_EQ(fitted, 1);
  EXPECT_EQ(fitted + waited + cached, n);
  EXPECT_GE(waited, 1) << "started together, some must have waited for the fit";
  EXPECT_GE(said_waiting, 1);
  // One model in the cache, no part file anywhere.
  EXPECT_EQ(files_ending(fs::path(t.clips.cache) / "reenact" / "appearance", ".pt").size(), 1u);
  EXPECT_TRUE(test::part_files(t.clips.cache).empty());
}

TEST(CacheConcurrency, AFitKilledMidwayIsResumedAndAPlantedPartIsNeverRead) {
  Transfers t;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const fs::path fits = fs::path(t.clips.cache) / "reenact" / "appearance";
  // A 10-minute budget at fit_whole.yaml's 2.5 s per step: 240 steps of the tiny model (seconds), a
  // checkpoint every 60; killed with -9 once the first checkpoint is written.
  const std::string first = t.clips.dir.file("first");
  const auto started = test::run_command(t.loud(t.args(first + ".mp4", "10")) + " > /dev/null 2> " +
                                         shell_quote(first + ".log") + " & echo $!");
  const pid_t pid = std::stoi(started.out);
  const auto t0 = std::chrono::steady_clock::now();
  while (files_ending(fits, ".pt.ckpt").empty() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(240))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_FALSE(files_ending(fits, ".pt.ckpt").empty()) << read(first + ".log");
  kill(pid, SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const fs::path checkpoint = files_ending(fits, ".pt.ckpt").front();
  const std::string model = checkpoint.string().substr(0, checkpoint.string().size() - 5);  // <key>.pt
  // What a writer killed mid-write leaves: part files of the model, one old-style; neither may be read.
  for (const std::string& part : {model + ".4242-deadbeef.part", model + ".part", checkpoint.string() + ".77-1.part"})
    std::ofstream(part) << "half a model";

  const auto second = test::run_command(t.loud(t.args(t.clips.dir.file("second.mp4"), "10")));
  ASSERT_EQ(second.exit_code, 0) << second.err;
  const json j = json::parse(second.out);
  EXPECT_EQ(j["appearance"]["fit"], "fitted");
  EXPECT_EQ(j["appearance"]["steps"], 240);
  // It went on from the killed fit's checkpoint (step 60, or 120 or 180 if the kill came late), not
  // from the start, and removed what was planted (and whatever part the kill itself left).
  const std::string resumed = "resumed from '" + checkpoint.string() + "' at step ";
  const size_t at = second.err.find(resumed);
  ASSERT_NE(at, std::string::npos) << second.err;
  const int step = std::stoi(second.err.substr(at + resumed.size()));
  EXPECT_TRUE(step == 60 || step == 120 || step == 180) << step;
  const size_t removed = second.err.find("removed ");
  ASSERT_NE(removed, std::string::npos) << second.err;
  EXPECT_GE(std::stoi(second.err.substr(removed + 8)), 3) << second.err;
  EXPECT_TRUE(fs::exists(model));
  EXPECT_FALSE(fs::exists(checkpoint));
  EXPECT_TRUE(test::part_files(t.clips.cache).empty()) << "planted parts are removed under the lock";
}

// Rows a1, a2 onto one person and b1 onto another, two jobs at once: a2 would fit what a1 fits, so
// b1 starts beside a1, and a2 only when a slot frees. If a1 frees it, a2 finds a1's model in the
// cache ("cached"); if b1 finishes first, a2 is the only job left and starts beside a1's fit by
// design, waiting on its lock ("waited"). Started before b1 it would have "waited" with b1 last.
TEST(CacheConcurrency, BatchStartsAnotherPersonsJobBeforeASecondFitOfTheSame) {
  Transfers t;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string csv = t.clips.dir.file("jobs.csv"), out = t.clips.dir.file("out");
  const std::string fit = ",0.1,--base-appearance-model " + t.tiny + "\n";
  std::ofstream(csv) << "id,command,source,target,fit_appearance,options\n"
                     << "a1,transfer," << t.clips.source << "," << t.clips.target << fit
                     << "a2,transfer," << t.clips.source << "," << t.clips.target << fit
                     << "b1,transfer," << t.clips.target << "," << t.clips.source << fit;
  const auto r = test::run_command("XDG_CACHE_HOME=" + shell_quote(t.clips.cache) + " " + shell_quote(REENACT_BINARY) +
                                   " -q --threads 2 batch " + shell_quote(csv) + " -o " + shell_quote(out) + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::map<std::string, std::string> how;
  std::map<std::string, int> finished;  // the order in which the jobs finished
  std::ifstream status(out + "/status.jsonl");
  for (std::string line; std::getline(status, line);) {
    const json s = json::parse(line);
    EXPECT_EQ(s["state"], "done") << line;
    const std::string id = s["job"].get<std::string>();
    how[id] = s.value("appearance_fit", "");
    finished[id] = static_cast<int>(finished.size());
  }
  ASSERT_EQ(finished.size(), 3u);
  EXPECT_EQ(how["a1"], "fitted");
  EXPECT_EQ(how["b1"], "fitted");
  if (finished["b1"] < finished["a1"])
    EXPECT_TRUE(how["a2"] == "cached" || how["a2"] == "waited") << how["a2"];  // b1's slot went to a2
  else
    EXPECT_EQ(how["a2"], "cached") << "a2 may start only once a1 has fitted";
}

TEST(CacheConcurrency, BatchWithTwoJobsAtOnceFitsOneTargetOnce) {
  Transfers t;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string csv = t.clips.dir.file("jobs.csv"), out = t.clips.dir.file("out");
  std::ofstream(csv) << "id,command,source,target,fit_appearance,options\n"
                     << "a,transfer," << t.clips.source << "," << t.clips.target << ",0.1,--base-appearance-model " << t.tiny << "\n"
                     << "b,transfer," << t.clips.source << "," << t.clips.target << ",0.1,--base-appearance-model " << t.tiny << "\n"
                     << "c,transfer," << t.clips.source << "," << t.clips.target << ",0.1,--base-appearance-model " << t.tiny << "\n"
                     << "d,transfer," << t.clips.source << "," << t.clips.target << ",0.1,--base-appearance-model " << t.tiny << "\n";
  const auto r = test::run_command("XDG_CACHE_HOME=" + shell_quote(t.clips.cache) + " " + shell_quote(REENACT_BINARY) +
                                   " -q --threads 2 batch " + shell_quote(csv) + " -o " + shell_quote(out) + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream status(out + "/status.jsonl");
  int done = 0, fitted = 0;
  for (std::string line; std::getline(status, line);) {
    const json s = json::parse(line);
    done += s["state"] == "done";
    ASSERT_TRUE(s.contains("appearance_fit")) << line;
    fitted += s["appearance_fit"] == "fitted";
  }
  EXPECT_EQ(done, 4);
  EXPECT_EQ(fitted, 1);
  EXPECT_EQ(files_ending(fs::path(t.clips.cache) / "reenact" / "appearance", ".pt").size(), 1u);
}

}  // namespace
}  // namespace reenact
