// The bad-input matrix (issue 12): every command given what strangers give it — missing, empty,
// truncated, wrong-type, corrupt and degenerate files, NaN in data, wrong models and configs,
// outputs that cannot be written. For each case: the exit code of the README's table, one message
// naming the file (or field) in question, nothing left in the output folder, no crash. The test
// writes the table of what it saw to docs/bad-inputs.md (temporary paths normalised) and fails
// when the committed table differs, so the table cannot go stale (REENACT_UPDATE_DOCS=1 rewrites it).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

struct Case {
  std::string what;     // the case, for the table
  std::string args;     // reenact arguments; {D} = fixture folder, {O} = the (empty) output folder
  int code;             // expected exit code
  std::string mention;  // the message must contain this ({D} expanded)
};

std::string expand(std::string s, const std::string& d, const std::string& o) {
  for (const auto& [k, v] : {std::pair<std::string, std::string>{"{D}", d}, {"{O}", o}})
    for (size_t at; (at = s.find(k)) != std::string::npos;) s.replace(at, k.size(), v);
  return s;
}

// Fixtures: made from ../shared/data and generated, in one folder.
struct Fixtures {
  test::TempDir dir;
  std::string d = dir.path().string();
  Fixtures() {
    const std::string aerobics = test::data_file("videos/romp_sample_video2_aerobics.mp4");
    std::ofstream(dir.file("empty.mp4")).close();
    std::ofstream(dir.file("text.mp4")) << "this is not a video\n";
    test::ffmpeg("-i " + shell_quote(aerobics) + " -t 1 -vf scale=-2:240 -c:v libx264 " + shell_quote(dir.file("good.mp4")));
    {
      std::ifstream in(dir.file("good.mp4"), std::ios::binary);
      std::string bytes((std::istreambuf_iterator<char>(in)), {});
      std::ofstream(dir.file("truncated.mp4"), std::ios::binary) << bytes.substr(0, bytes.size() / 3);
    }
    test::ffmpeg("-f lavfi -i sine=frequency=440:duration=1 " + shell_quote(dir.file("audio.m4a")));
    test::ffmpeg("-f lavfi -i testsrc=size=320x240:rate=25:duration=1 -c:v libx264 " + shell_quote(dir.file("nobody.mp4")));
    test::ffmpeg("-f lavfi -i color=c=gray:size=2x2:rate=25:duration=0.4 -c:v libx264 " + shell_quote(dir.file("tiny.mp4")));
    test::ffmpeg("-f lavfi -i color=c=gray:size=16x16:rate=25:duration=0.4 -vf scale=1:1 -c:v libx264 -pix_fmt yuv444p " +
                 shell_quote(dir.file("one_pixel.mp4")));
    test::ffmpeg("-f lavfi -i testsrc=size=7680x4320:rate=25:duration=0.2 -c:v libx264 -preset ultrafast " +
                 shell_quote(dir.file("8k.mp4")));
    test::ffmpeg("-f lavfi -i testsrc=size=320x240:rate=25:duration=1 -frames:v 0 -c:v libx264 " +
                 shell_quote(dir.file("zero_frames.mp4")));
    {
      // The container's header (ftyp and the start of what follows) overwritten with zeros.
      std::ifstream in(dir.file("good.mp4"), std::ios::binary);
      std::string bytes((std::istreambuf_iterator<char>(in)), {});
      std::fill(bytes.begin(), bytes.begin() + 512, '\0');
      std::ofstream(dir.file("bad_header.mp4"), std::ios::binary) << bytes;
    }
    std::ofstream(dir.file("garbage.pt"), std::ios::binary) << std::string(4096, '\x5a');
    std::ofstream(dir.file("bad.bvh")) << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition\n";
    std::ofstream(dir.file("nan.bvh")) << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition "
                                          "Zposition Zrotation Xrotation Yrotation\n End Site\n {\n OFFSET 0 1 0\n }\n}\n"
                                          "MOTION\nFrames: 2\nFrame Time: 0.0333\n0 0 0 0 0 0\nnan 0 0 0 0 0\n";
    std::ofstream(dir.file("jobs.csv")) << "id,command,output,video,bogus\na,pose,a.npz,good.mp4,1\n";
    std::ofstream(dir.file("noheader.csv")) << "a,pose,a.npz,good.mp4\n";
    std::ofstream(dir.file("bad_value.yaml")) << "network: {resolution: 100}\n";
    std::ofstream(dir.file("unknown_key.yaml")) << "network: {resolution: 128, widht: 3}\n";
    std::ofstream(dir.file("not_yaml.yaml")) << "network: [unclosed\n";
    std::ofstream(dir.file("behavior_bad.yaml")) << "training: {epochs: -3}\n";
    std::ofstream(dir.file("pose_bad.yaml")) << "tracker: {min_pose_score: 7}\n";
    std::ofstream(dir.file("a_file")) << "x";
    // A real pose sequence (CMU 131_03 through reenact), then damaged copies of it.
    fs::copy_file(test::data_file("cmu_mocap/bvh_cgspeed/131_03.bvh"), dir.file("walk.bvh"));
    const auto conv = test::run_command(shell_quote(REENACT_BINARY) + " -q motion convert " + shell_quote(dir.file("walk.bvh")) +
                                        " -o " + shell_quote(dir.file("seq.npz")));
    EXPECT_EQ(conv.exit_code, 0) << conv.err;
    const auto py = test::run_command(
        "/usr/bin/python3 -c \"import numpy as n; z = dict(n.load('" + dir.file("seq.npz") + "')); p = z['positions'].copy(); "
        "p[5, 3] = n.nan; n.savez('" + dir.file("nan.npz") + "', **dict(z, positions=p)); "
        "n.savez('" + dir.file("joints5.npz") + "', **dict(z, positions=z['positions'][:, :5])); "
        "n.savez('" + dir.file("nofps.npz") + "', something=n.zeros(3))\"");
    EXPECT_EQ(py.exit_code, 0) << py.err;
  }
};

const std::string kAppearance = "{S}/models/appearance/default.pt", kBehavior = "{S}/models/behavior/cmu.pt";

std::vector<Case> cases() {
  return {
      {"info: missing video", "info {D}/missing.mp4", 3, "{D}/missing.mp4"},
      {"info: empty file", "info {D}/empty.mp4", 3, "{D}/empty.mp4"},
      {"info: a folder", "info {D}", 3, "{D}"},
      {"info: text named .mp4", "info {D}/text.mp4", 3, "{D}/text.mp4"},
      {"info: audio only", "info {D}/audio.m4a", 3, "no video"},
      {"pose: missing video", "pose {D}/missing.mp4 -o {O}/p.npz", 3, "{D}/missing.mp4"},
      {"pose: text named .mp4", "pose {D}/text.mp4 -o {O}/p.npz", 3, "{D}/text.mp4"},
      {"pose: audio only", "pose {D}/audio.m4a -o {O}/p.npz", 3, "{D}/audio.m4a"},
      {"pose: truncated mp4 (moov lost)", "pose {D}/truncated.mp4 -o {O}/p.npz", 3, "{D}/truncated.mp4"},
      {"pose: nobody in the video", "pose {D}/nobody.mp4 -o {O}/p.npz", 6, "{D}/nobody.mp4"},
      {"pose: 2x2 video", "pose {D}/tiny.mp4 -o {O}/p.npz", 6, "{D}/tiny.mp4"},
      {"pose: 1x1 video", "pose {D}/one_pixel.mp4 -o {O}/p.npz", 6, "{D}/one_pixel.mp4"},
      {"pose: 8K video (7680x4320), nobody in it", "pose {D}/8k.mp4 -o {O}/p.npz", 6, "{D}/8k.mp4"},
      {"pose: mp4 without a frame", "pose {D}/zero_frames.mp4 -o {O}/p.npz", 3, "{D}/zero_frames.mp4"},
      {"pose: container header overwritten", "pose {D}/bad_header.mp4 -o {O}/p.npz", 3, "{D}/bad_header.mp4"},
      {"pose: output folder missing", "pose {D}/good.mp4 -o {O}/no/such/p.npz", 7, "{O}/no/such"},
      {"pose: disk full (ulimit -f 8)", "ULIMIT_F=8 pose {D}/good.mp4 -o {O}/p.npz --overlay {O}/o.mp4", 7, "disk is full"},
      {"motion convert: disk full (ulimit -f 8)", "ULIMIT_F=8 motion convert {D}/walk.bvh -o {O}/w.npz", 7, "disk is full"},
      {"pose: output folder is a file", "pose {D}/good.mp4 -o {D}/a_file/p.npz", 7, "{D}/a_file"},
      {"pose: bad config value", "pose {D}/good.mp4 --config {D}/pose_bad.yaml -o {O}/p.npz", 4, "min_pose_score"},
      {"pose: config not YAML", "pose {D}/good.mp4 --config {D}/not_yaml.yaml -o {O}/p.npz", 4, "{D}/not_yaml.yaml"},
      {"pose: unknown option", "pose {D}/good.mp4 --frobnicate -o {O}/p.npz", 2, "--frobnicate"},
      {"frames: missing video", "frames {D}/missing.mp4 -o {O}/f", 3, "{D}/missing.mp4"},
      {"motion info: missing file", "motion info {D}/missing.bvh", 3, "{D}/missing.bvh"},
      {"motion info: malformed BVH", "motion info {D}/bad.bvh", 3, "{D}/bad.bvh"},
      {"motion info: NaN in a BVH", "motion info {D}/nan.bvh", 3, "{D}/nan.bvh"},
      {"motion info: video given as motion", "motion info {D}/good.mp4", 3, "{D}/good.mp4"},
      {"motion convert: NaN positions in npz", "motion convert {D}/nan.npz -o {O}/m.bvh", 3, "{D}/nan.npz"},
      {"motion convert: 5 joints in npz", "motion convert {D}/joints5.npz -o {O}/m.npz", 3, "{D}/joints5.npz"},
      {"motion convert: npz without positions", "motion convert {D}/nofps.npz -o {O}/m.npz", 3, "{D}/nofps.npz"},
      {"motion convert: output = input", "motion convert {D}/walk.bvh -o {D}/walk.bvh", 2, "{D}/walk.bvh"},
      {"transfer: output = the target", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                            " -o {D}/good.mp4", 2, "{D}/good.mp4"},
      {"behavior transfer: model is garbage", "behavior transfer --model {D}/garbage.pt --source {D}/joints5.npz "
                                              "--target {D}/joints5.npz -o {O}/t.npz", 5, "{D}/garbage.pt"},
      {"behavior transfer: appearance model as behavior model",
       "behavior transfer --model " + kAppearance + " --source {D}/nan.npz --target {D}/nan.npz -o {O}/t.npz", 5,
       "default.pt"},
      {"train behavior: bad config value", "train behavior --config {D}/behavior_bad.yaml --data {D}/nan.npz -o {O}/b.pt",
       4, "epochs"},
      {"train appearance: bad config value (resolution)",
       "train appearance --config {D}/bad_value.yaml --data {D}/nan.npz -o {O}/a.pt", 4, "resolution"},
      {"train appearance: unknown config key",
       "train appearance --config {D}/unknown_key.yaml --data {D}/nan.npz -o {O}/a.pt", 4, "widht"},
      {"appearance dataset: nobody in the video", "appearance dataset {D}/nobody.mp4 -o {O}/d.npz", 6, "{D}/nobody.mp4"},
      {"appearance render: behavior model as appearance model",
       "appearance render --model " + kBehavior + " --poses {D}/nan.npz --appearance {D}/good.mp4 -o {O}/r.mp4", 5,
       "cmu.pt"},
      {"appearance render: garbage model", "appearance render --model {D}/garbage.pt --poses {D}/nan.npz --appearance "
                                           "{D}/good.mp4 -o {O}/r.mp4", 5, "{D}/garbage.pt"},
      {"transfer: missing target", "transfer {D}/good.mp4 {D}/missing.mp4 --appearance-model " + kAppearance +
                                       " -o {O}/t.mp4", 3, "{D}/missing.mp4"},
      {"transfer: nobody in the target", "transfer {D}/good.mp4 {D}/nobody.mp4 --appearance-model " + kAppearance +
                                             " -o {O}/t.mp4", 6, "{D}/nobody.mp4"},
      {"transfer: text file as source", "transfer {D}/text.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                            " -o {O}/t.mp4", 3, "{D}/text.mp4"},
      {"transfer: garbage appearance model", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model {D}/garbage.pt -o "
                                             "{O}/t.mp4", 5, "{D}/garbage.pt"},
      // The behavior model loads beside the tracking: its errors are still its own, named.
      {"transfer: garbage behavior model", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                               " --behavior-model {D}/garbage.pt -o {O}/t.mp4", 5, "{D}/garbage.pt"},
      {"transfer: missing behavior model", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                               " --behavior-model {D}/missing.pt -o {O}/t.mp4", 5, "{D}/missing.pt"},
      {"sample: appearance model as behavior model", "sample {D}/good.mp4 --appearance-model " + kAppearance +
                                                         " --behavior-model " + kAppearance + " -o {O}/t.mp4", 5,
       "default.pt"},
      {"transfer: --detail neither auto nor a number", "transfer {D}/good.mp4 {D}/good.mp4 --detail sharp -o {O}/t.mp4",
       2, "auto or a number"},
      {"transfer: output folder missing", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                              " -o {O}/no/t.mp4", 7, "{O}/no"},
      {"transfer: --at past the end", "transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " + kAppearance +
                                          " --at 9999 -o {O}/t.mp4", 3, "9999"},
      {"batch: unknown column", "batch {D}/jobs.csv -o {O}/b", 3, "bogus"},
      {"batch: no header", "batch {D}/noheader.csv -o {O}/b", 3, "{D}/noheader.csv"},
      {"batch: missing job list (checked by the command line)", "batch {D}/missing.csv -o {O}/b", 2, "{D}/missing.csv"},
      {"read-only cache (XDG_CACHE_HOME is a file)", "CACHE=a_file transfer {D}/good.mp4 {D}/good.mp4 --appearance-model " +
                                                         kAppearance + " -o {O}/t.mp4", 7, "cache"},
  };
}

TEST(BadInputMatrix, EveryCaseFailsWithItsCodeAMessageAndNoOutput) {
  Fixtures f;
  const std::string source = REENACT_SOURCE_DIR;
  std::ostringstream table;
  table << "# Bad-input matrix\n\nGenerated by `tests/pipeline/bad_input_matrix_test.cpp` (do not edit: the test fails "
           "when this table differs from what the commands do; `REENACT_UPDATE_DOCS=1` rewrites it). `{D}`: the "
           "fixtures folder, `{O}`: an empty output folder. Exit codes as in the README's table.\n\n"
        << "| # | case | command | exit | message |\n|---|---|---|---|---|\n";
  int n = 0;
  for (const Case& c : cases()) {
    ++n;
    test::TempDir out;
    const std::string o = out.path().string();
    std::string args = expand(c.args, f.d, o);
    for (size_t at; (at = args.find("{S}")) != std::string::npos;) args.replace(at, 3, source);
    std::string env = "XDG_CACHE_HOME=" + shell_quote(f.dir.file("cache")) + " ";
    if (args.rfind("CACHE=a_file ", 0) == 0) args = args.substr(13), env = "XDG_CACHE_HOME=" + shell_quote(f.dir.file("a_file")) + "/sub ";
    std::string limit;  // "ULIMIT_F=8 ...": a disk full after 4 kB per file (ulimit -f in sh's 512-byte blocks; unprivileged)
    if (args.rfind("ULIMIT_F=8 ", 0) == 0) args = args.substr(11), limit = "ulimit -f 8 && ";
    const auto r = test::run_command("(cd " + shell_quote(f.d) + " && " + limit + env + shell_quote(REENACT_BINARY) +
                                     " -q --threads 1 " + args + ")");
    SCOPED_TRACE(c.what + ": reenact " + args);
    EXPECT_EQ(r.exit_code, c.code) << r.err;
    const std::string mention = expand(c.mention, f.d, o);
    EXPECT_NE(r.err.find(mention), std::string::npos) << "the message should name '" << mention << "':\n" << r.err;
    // One line (spdlog's error), no crash report, nothing in the output folder.
    EXPECT_EQ(r.err.find("internal"), std::string::npos) << r.err;
    std::vector<std::string> left;
    for (const auto& e : fs::recursive_directory_iterator(out.path())) left.push_back(e.path().string());
    EXPECT_TRUE(left.empty()) << "left behind: " << left.front();
    // The message for the table: the error line (warnings may come first), paths normalised.
    std::string msg;
    {
      std::istringstream lines(r.err);
      for (std::string line; std::getline(lines, line);)
        if (msg.empty() || line.rfind("reenact: ", 0) == 0) msg = line;
    }
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{{f.d, "{D}"}, {o, "{O}"}, {source, "{S}"}})
      for (size_t at; (at = msg.find(from)) != std::string::npos;) msg.replace(at, from.size(), to);
    for (char& ch : msg)
      if (ch == '|') ch = '/';
    std::string shown = c.args;
    for (char& ch : shown)
      if (ch == '|') ch = '/';
    table << "| " << n << " | " << c.what << " | `reenact " << shown << "` | " << r.exit_code << " | " << msg << " |\n";
  }
  const fs::path doc = fs::path(source) / "docs" / "bad-inputs.md";
  std::string committed;
  {
    std::ifstream in(doc);
    committed.assign(std::istreambuf_iterator<char>(in), {});
  }
  if (std::getenv("REENACT_UPDATE_DOCS")) {
    fs::create_directories(doc.parent_path());
    std::ofstream(doc) << table.str();
  } else {
    EXPECT_EQ(committed, table.str()) << "docs/bad-inputs.md is stale: run this test with REENACT_UPDATE_DOCS=1";
  }
  std::printf("[ bad input ] %d cases\n", n);
}

}  // namespace
}  // namespace reenact
