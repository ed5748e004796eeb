// `reenact transfer --root`: a travelling source (4 s of the side-view walk, 5.8 m across the
// street) onto a tightly framed target (a UBC-Fashion woman filling a portrait frame), with the
// shipped appearance model. scene (the default): the whole body in the picture on >= 98 % of the
// frames, the whole source re-enacted (output duration = source duration), the feet not sliding
// more than the source's + 10 %; source: today's physical metres, which walk out of the picture;
// an unknown mode is a usage error naming the choices.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::shell_quote;

struct Pair {
  test::TempDir dir;
  std::string source = dir.file("walk.mp4"), target = dir.file("fashion.mp4"), cache = dir.file("cache");
  Pair() {
    test::ffmpeg("-i " + shell_quote(test::data_file("videos/sports2d_demo4_walk_sideview.mp4")) +
                 " -t 4 -vf scale=-2:360 -c:v libx264 -crf 18 " + shell_quote(source));
    test::ffmpeg("-i " + shell_quote(test::data_file("videos/ubc_fashion/91BjuE6irxS.mp4")) +
                 " -t 4 -c:v libx264 -crf 18 " + shell_quote(target));
  }
  test::CommandResult run(const std::string& args) const {
    return test::run_command("XDG_CACHE_HOME=" + shell_quote(cache) + " " + shell_quote(REENACT_BINARY) +
                             " -q --threads 2 transfer " + shell_quote(source) + " " + shell_quote(target) +
                             " --appearance-model " +
                             shell_quote((fs::path(REENACT_SOURCE_DIR) / "models/appearance/default.pt").string()) +
                             " --json " + args);
  }
};

json parse(const test::CommandResult& r) {
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0 ? json::parse(r.out) : json::object();
}

TEST(PlacementCli, SceneKeepsATravellingSourceInsideATightTargetForTheWholeSource) {
  Pair p;
  const json scene = parse(p.run("-o " + shell_quote(p.dir.file("scene.mp4"))));
  ASSERT_FALSE(scene.empty());
  EXPECT_EQ(scene["placement"]["root"], "scene");
  const int64_t frames = scene["frames"];
  const double fps = scene["fps"], source_s = scene["source"]["duration_s"];
  EXPECT_NEAR(frames, source_s * fps, 2) << "every source frame is re-enacted";
  const int64_t leaving = scene["frames_leaving_picture"];
  EXPECT_LE(leaving, 0.02 * frames) << scene["placement"].dump();
  const json& feet = scene["placement"]["feet"];
  EXPECT_LT(feet["output"]["skate_mm_per_frame"].get<double>(), feet["placed"]["skate_mm_per_frame"].get<double>())
      << "planting the feet stops them sliding: " << feet.dump();
  if (feet["source"]["contact_fraction"].get<double>() > 0.1)
    EXPECT_LE(feet["output"]["skate_mm_per_frame"].get<double>(),
              1.1 * feet["source"]["skate_mm_per_frame"].get<double>() + 0.5) << feet.dump();
  EXPECT_EQ(scene["start"]["chosen_by"], "default");
  EXPECT_FALSE(scene["start"]["why"].get<std::string>().empty());

  const json source = parse(p.run("--root source -o " + shell_quote(p.dir.file("source.mp4"))));
  ASSERT_FALSE(source.empty());
  EXPECT_EQ(source["frames"], frames);
  EXPECT_GT(source["frames_leaving_picture"].get<int64_t>(), 0.3 * frames) << "the source's metres walk out";

  const auto bad = p.run("--root floor -o " + shell_quote(p.dir.file("bad.mp4")));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("scene"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("in-place"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(p.dir.file("bad.mp4")));
}

}  // namespace
}  // namespace reenact
