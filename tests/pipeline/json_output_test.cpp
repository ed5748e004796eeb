// Every command with --json prints exactly one JSON document on stdout at every log level, with
// progress bars on (no -q): logs, warnings and progress go to stderr, from every library alike
// (the pose library once logged to stdout through a second spdlog registry). The pose library's
// own info and debug lines must reach stderr at the levels that ask for them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "off"};

test::CommandResult run(const std::string& level, const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " --threads 1 --log-level " + level + " " + args);
}

void expect_json(const std::string& what, const test::CommandResult& r) {
  ASSERT_EQ(r.exit_code, 0) << what << "\n" << r.err;
  try {
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_FALSE(j.empty()) << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": stdout is not one JSON document (" << e.what() << "):\n" << r.out.substr(0, 400);
  }
}

TEST(JsonOutput, EveryJsonCommandPrintsOnlyJsonAtEveryLogLevel) {
  test::TempDir tmp;
  const std::string dumbbell = test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4");
  const std::string clip = tmp.file("aerobics.mp4"), source = tmp.file("dumbbell.mp4");
  test::ffmpeg("-i " + shell_quote(dumbbell) + " -t 2.6 -vf scale=-2:240 -c:v libx264 -crf 18 " + shell_quote(source));
  test::ffmpeg("-ss 1 -i " + shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
               " -t 3 -vf scale=-2:240 -c:v libx264 -crf 18 " + shell_quote(clip));
  std::string bvh;
  for (const auto& e : fs::directory_iterator(test::data_dir() / "cmu_mocap/bvh_cgspeed"))
    if (e.path().extension() == ".bvh" && (bvh.empty() || e.path().string() < bvh)) bvh = e.path().string();
  ASSERT_FALSE(bvh.empty());
  const std::string model = (fs::path(REENACT_SOURCE_DIR) / "models/appearance/default.pt").string();

  // The cheap ones at every level.
  for (const char* level : kLevels) {
    expect_json(std::string("info at ") + level, run(level, "info " + shell_quote(dumbbell) + " --json"));
    expect_json(std::string("motion info at ") + level, run(level, "motion info " + shell_quote(bvh) + " --json"));
    expect_json(std::string("pose at ") + level, run(level, "pose --model lite --max-frames 8 " + shell_quote(dumbbell) +
                                                               " -o " + shell_quote(tmp.file("p.npz")) + " --json"));
  }
  // The others at the most talkative level.
  const std::string data = tmp.file("person.npz");
  expect_json("appearance dataset", run("trace", "appearance dataset " + shell_quote(clip) + " -o " + shell_quote(data) +
                                                     " --model lite --json"));
  expect_json("eval appearance", run("trace", "eval appearance --json --model " + shell_quote(model) + " --data " +
                                                  shell_quote(data) + " --max-frames 2"));
  std::ofstream(tmp.file("jobs.csv")) << "id,command,video,model,options\ndumbbell,pose," << dumbbell << ",lite,--max-frames 8\n";
  expect_json("batch", run("trace", "batch " + shell_quote(tmp.file("jobs.csv")) + " -o " + shell_quote(tmp.file("batch")) +
                                        " --json"));
  std::ofstream(tmp.file("data.yaml"))
      << "data_root: " << test::data_dir().string() << "\ntest_fraction: 0.3\nsources:\n"
      << "  - {name: amc02, path: cmu_mocap/asf_amc/02, extension: .amc, fps: 120, licence: CMU, labels: cmu_index,"
         " split_by: clip}\n";
  expect_json("eval behavior",
              run("trace", "eval behavior --json --model " +
                               shell_quote((fs::path(REENACT_SOURCE_DIR) / "models/behavior/cmu.pt").string()) +
                               " --data " + shell_quote(tmp.file("data.yaml")) +
                               " --regressor-epochs 1 --classifier-epochs 1 --classifier-hidden 16 --realism-epochs 1 "
                               "--sample-starts 2"));
  expect_json("transfer", run("trace", "transfer " + shell_quote(source) + " " + shell_quote(clip) +
                                           " --appearance-model " + shell_quote(model) + " --json -o " +
                                           shell_quote(tmp.file("out.mp4"))));
}

// The walk loses its person at frame 344 (it leaves the picture): the pose library's info line says
// so on stderr, and its debug line (models loaded) appears at debug — stdout stays JSON.
TEST(JsonOutput, PoseLibraryLinesGoToStderr) {
  test::TempDir tmp;
  const auto r = run("debug", "pose --model lite " + shell_quote(test::data_file("videos/sports2d_demo4_walk_sideview.mp4")) +
                                  " -o " + shell_quote(tmp.file("walk.npz")) + " --json");
  expect_json("pose of the walk at debug", r);
  EXPECT_NE(r.err.find("track lost"), std::string::npos) << r.err.substr(0, 2000);
  EXPECT_NE(r.err.find("pose models"), std::string::npos) << r.err.substr(0, 2000);
  const auto quiet = run("error", "pose --model lite --max-frames 8 " +
                                      shell_quote(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) + " -o " +
                                      shell_quote(tmp.file("w.npz")) + " --json");
  expect_json("pose at error", quiet);
  EXPECT_EQ(quiet.err.find("pose models"), std::string::npos) << quiet.err;
}

}  // namespace
}  // namespace reenact
