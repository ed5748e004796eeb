// `reenact transfer` and `reenact sample` end to end on short real clips (2.6 s of the dumbbell
// video as the source, 2 s of the aerobics video as the target, both at 240 px height), with the
// shipped appearance model: output size, rate and length; the person re-detected in the output
// follows the rendered poses; the background is the clean plate; a second run takes both pose
// tracks from the cache; --debug writes its panels and its viewer works in headless Chromium; a
// fitted appearance model is cached; bad inputs and Ctrl-C leave nothing behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "appearance/native_render.h"
#include "appearance/person_crop.h"
#include "io/core/error.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pipeline/transfer/appearance_fit.h"
#include "pipeline/transfer/reenactment_video.h"
#include "tests/pipeline/transfer_clips.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::shell_quote;

std::string shipped_model() { return (fs::path(REENACT_SOURCE_DIR) / "models/appearance/default.pt").string(); }

using test::Clips;

json parse(const test::CommandResult& r) {
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0 ? json::parse(r.out) : json::object();
}

// window.REENACT_DEBUG = {...}; -> the object.
json debug_data(const fs::path& dir) {
  std::ifstream in(dir / "data.js");
  std::string s((std::istreambuf_iterator<char>(in)), {});
  const size_t a = s.find('{'), b = s.rfind('}');
  return json::parse(s.substr(a, b - a + 1));
}

appearance::BodyKeypoints joints_of(const json& frame) {
  appearance::BodyKeypoints k;
  for (int j = 0; j < 17; ++j) k.px[j] = {frame[j][0].get<float>(), frame[j][1].get<float>()}, k.visibility[j] = 1;
  return k;
}

TEST(TransferCli, RendersTheTargetPersonDoingTheSourceBehaviourOverTheCleanPlate) {
  Clips c;
  const std::string out = c.dir.file("out.mp4"), dbg = c.dir.file("dbg");
  const std::string args = "transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + " --appearance-model " +
                           shell_quote(shipped_model()) + " --json -o " + shell_quote(out);
  const json j = parse(c.run(args + " --check-pose --debug " + shell_quote(dbg)));
  ASSERT_FALSE(j.empty());

  // 2.6 s at 30 fps -> 65 frames at 25 Hz, every one re-enacted (a window and the one ending at the
  // source's end): 66 poses = 2.6 s -> 78 frames at 29.97, the source's duration.
  EXPECT_EQ(j["frames"], 78);
  io::VideoReader reader(out);
  EXPECT_EQ(reader.info().fps, (io::Rational{30000, 1001}));
  EXPECT_EQ(reader.frame_width(), 426);
  EXPECT_EQ(reader.frame_height(), 240);
  EXPECT_FALSE(fs::exists(out + ".part"));
  std::vector<cv::Mat> frames;
  for (io::Frame f; reader.read(f);) frames.push_back(f.bgr.clone());
  EXPECT_EQ(frames.size(), 78u);

  // Pose consistency: BlazePose finds the rendered person on every frame, close to the poses it
  // was drawn from, far closer than a renderer that ignored the poses would be.
  const json& pc = j["pose_consistency"];
  EXPECT_GE(pc["found_fraction"].get<double>(), 0.9);
  EXPECT_LT(pc["error_torso"].get<double>(), 0.3);
  EXPECT_LT(pc["error_torso"].get<double>(), 0.5 * pc["frozen_baseline_torso"].get<double>());
  // Each frame's nearer of the two side labellings: never further, and not nothing.
  EXPECT_LE(pc["error_torso_either_side"].get<double>(), pc["error_torso"].get<double>());
  EXPECT_GT(pc["error_torso_either_side"].get<double>(), 0.01);
  // The shipped model is the aerobics woman's: at the start posture it gives her frame back, so
  // her frames' detail is pasted onto it.
  EXPECT_LT(j["appearance"]["start_render_l1"].get<double>(), 0.08) << j["appearance"].dump();
  EXPECT_FALSE(j["appearance"].contains("detail_off"));
  // --detail auto (the default): the strength the rule gives for the sharpness measured at 1.
  const json& automatic = j["appearance"]["detail_auto"];
  ASSERT_TRUE(automatic["sharpness_at_1"].is_number()) << j["appearance"].dump();
  const double strength = j["appearance"]["detail"].get<double>();
  EXPECT_NEAR(strength, appearance::detail_strength_for(automatic["sharpness_at_1"].get<double>(),
                                                        automatic["goal"].get<double>(), automatic["most"].get<double>()),
              1e-3);
  EXPECT_GE(strength, 1.0);
  EXPECT_LE(strength, automatic["most"].get<double>());
  // Behavior codes of the one window, and its distance to the source's.
  ASSERT_EQ(j["windows"].size(), 1u);
  EXPECT_GT(j["windows"][0]["d_beta"].get<double>(), 0);

  // Background: the clean plate, exactly in the debug composites (lossless) outside the person's
  // crop, and within the encoder's noise in the video.
  const fs::path cache_tracks = fs::path(c.cache) / "reenact" / "tracks";
  std::string plate_path;
  for (const auto& e : fs::directory_iterator(cache_tracks))
    if (e.path().string().find(".plate-") != std::string::npos && e.path().extension() == ".png" &&
        e.path().string().find(".holes.") == std::string::npos)
      plate_path = e.path().string();
  ASSERT_FALSE(plate_path.empty());
  const cv::Mat plate = cv::imread(plate_path);
  const json data = debug_data(dbg);
  ASSERT_EQ(data["frames"], 78);
  for (int t : {0, 30, 59}) {
    char name[64];
    std::snprintf(name, sizeof name, "%05d_composite.png", t);
    const cv::Mat composite = cv::imread((fs::path(dbg) / "frames" / name).string());
    ASSERT_EQ(composite.size(), plate.size());
    appearance::CropBox box = appearance::crop_box_for(joints_of(data["result_joints"][t]), {});
    box.side_px *= 1.25;  // the boxes are smoothed over time
    cv::Mat outside(plate.size(), CV_8U, cv::Scalar(255));
    cv::rectangle(outside, cv::Point(int(box.cx - box.side_px / 2), int(box.cy - box.side_px / 2)),
                  cv::Point(int(box.cx + box.side_px / 2), int(box.cy + box.side_px / 2)), cv::Scalar(0), cv::FILLED);
    cv::Mat diff, gray, changed;
    cv::absdiff(composite, plate, diff);
    cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
    cv::bitwise_and(gray > 0, outside, changed);
    EXPECT_EQ(cv::countNonZero(changed), 0) << "frame " << t;
    EXPECT_GT(cv::countNonZero(gray > 20), 500) << "frame " << t << ": no person pasted";
    cv::absdiff(frames[t], plate, diff);
    EXPECT_LT(cv::mean(diff, outside)[0], 3.0) << "frame " << t;
  }

  // The debug folder: every panel of every frame, run.json with timings and codes, the viewer.
  for (const char* p : {"source", "skeleton", "stickman", "crop", "alpha", "composite"})
    EXPECT_TRUE(fs::exists(fs::path(dbg) / "frames" / (std::string("00059_") + p + ".png"))) << p;
  std::ifstream run_json(fs::path(dbg) / "run.json");
  const json run = json::parse(run_json);
  EXPECT_TRUE(run["seconds"].contains("render_encode"));
  EXPECT_EQ(run["windows"][0]["source_mu"].size(), run["windows"][0]["result_mu"].size());
  EXPECT_TRUE(fs::exists(fs::path(dbg) / "index.html"));

  // Headless Chromium: loads the page, frame 0 with all panels, ArrowRight x10 -> frame 10, no
  // console errors; the composite panel's screenshot is the frame's PNG.
  const std::string shot = c.dir.file("shot.png");
  const auto browser = test::run_command("node " + shell_quote(std::string(REENACT_SOURCE_DIR) +
                                                               "/tests/viewer/check_viewer.mjs") + " " +
                                         shell_quote(dbg) + " " + shell_quote(shot));
  ASSERT_EQ(browser.exit_code, 0) << browser.err << "\n(run scripts/setup.sh: it installs chromium and playwright-core)";
  const json b = json::parse(browser.out);
  EXPECT_TRUE(b["console_errors"].empty()) << b.dump();
  EXPECT_TRUE(b["page_errors"].empty()) << b.dump();
  EXPECT_EQ(b["first"]["frame"], "0");
  EXPECT_EQ(b["stepped"]["frame"], "10");
  // The top-down floor plot, with the placement's region kind and its note (on hover) from run.json.
  EXPECT_EQ(data["placement"]["region_kind"], j["placement"]["region"]);
  ASSERT_TRUE(b["stepped"]["floor_plot"].is_object()) << b.dump();
  EXPECT_TRUE(b["stepped"]["floor_plot"]["shown"].get<bool>());
  EXPECT_EQ(b["stepped"]["floor_plot"]["title"], j["placement"].value("note", ""));
  for (const auto& p : b["stepped"]["panels"]) {
    EXPECT_TRUE(p["loaded"].get<bool>()) << p.dump();
    EXPECT_NE(p["src"].get<std::string>().find("00010_"), std::string::npos) << p.dump();
  }
  const cv::Mat screenshot = cv::imread(shot), png = cv::imread((fs::path(dbg) / "frames/00010_composite.png").string());
  ASSERT_EQ(screenshot.size(), png.size());
  EXPECT_GT(test::psnr(screenshot, png), 40.0);

  // Again, with the 128² render scaled up (--detail 0): both pose tracks come from the cache
  // (nothing tracked), and the person is judged softer against the target's own frames.
  const json again = parse(c.run(args + " --detail 0"));
  const json& sharp = j["appearance"]["sharpness_vs_target"];
  // Measured on every Compositor::kMeasureEvery-th of the 78 frames.
  const int measured = (78 + pipeline::Compositor::kMeasureEvery - 1) / pipeline::Compositor::kMeasureEvery;
  EXPECT_EQ(sharp["frames"], measured) << j["appearance"].dump();
  EXPECT_EQ(again["appearance"]["sharpness_vs_target"]["frames"], measured);
  EXPECT_GT(sharp["mean"].get<double>(), again["appearance"]["sharpness_vs_target"]["mean"].get<double>());
  // A number is a fixed strength; where auto chose more, the person came out sharper than at 1.
  const json fixed = parse(c.run(args + " --detail 1"));
  EXPECT_EQ(fixed["appearance"]["detail"], 1.0);
  EXPECT_FALSE(fixed["appearance"].contains("detail_auto"));
  if (strength > 1.01) {
    EXPECT_GT(sharp["mean"].get<double>(), fixed["appearance"]["sharpness_vs_target"]["mean"].get<double>());
  }
  EXPECT_TRUE(again["source"]["cached"].get<bool>());
  EXPECT_TRUE(again["target"]["cached"].get<bool>());
  EXPECT_EQ(again["frames"], 78);
  // ... and the plate too, its never-seen region reported as the first run did.
  EXPECT_GT(j["target"]["plate_hole_fraction"].get<double>(), 0);
  for (const char* k : {"plate_hole_fraction", "plate_hole_contrast", "plate_hole_detail"})
    EXPECT_NEAR(again["target"][k].get<double>(), j["target"][k].get<double>(), 1e-9) << k;
}

// A hand-held target (issue 16): the dumbbell clip shaken by ffmpeg (a turn of up to 0.7°, shifts
// of up to 10 px at 240p, exposure ±4 %). The output keeps the target's camera: away from both
// people, each output frame is the target frame it follows, not the plate of frame 0.
TEST(TransferCli, HandHeldTargetKeepsItsCameraInTheOutput) {
  Clips c;
  const std::string target = c.dir.file("handheld.mp4"), out = c.dir.file("hh.mp4"), dbg = c.dir.file("hh_dbg");
  test::ffmpeg("-i " + shell_quote(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) +
               " -t 2.6 -vf \"rotate='0.012*sin(n*0.9)':c=none,crop=w=iw*0.9:h=ih*0.9:x='(iw-ow)/2+14*sin(n*0.7)+"
               "6*sin(n*2.3)':y='(ih-oh)/2+10*sin(n*0.5+1)+5*sin(n*1.9)',scale=-2:240,eq=brightness='0.04*sin(n*0.3)':"
               "eval=frame\" -c:v libx264 -crf 16 " + shell_quote(target));
  const json j = parse(c.run("transfer " + shell_quote(c.source) + " " + shell_quote(target) + " --appearance-model " +
                             shell_quote(shipped_model()) + " --json -o " + shell_quote(out) + " --debug " + shell_quote(dbg)));
  ASSERT_FALSE(j.empty());
  const json& cam = j["target"]["camera"];
  EXPECT_EQ(cam["compositing"], "aligned") << cam.dump();
  EXPECT_FALSE(cam["static"].get<bool>());
  EXPECT_EQ(cam["failed_frames"], 0);
  EXPECT_GT(cam["max_corner_shift_px"].get<double>(), 3.0);
  const json data = debug_data(dbg);
  ASSERT_EQ(data["camera"]["frames"].size(), data["frames"].get<size_t>());
  EXPECT_TRUE(fs::exists(fs::path(dbg) / "plate.png"));
  // The target person's joints per frame, from the cached track.
  std::string track, plate_path;
  for (const auto& e : fs::directory_iterator(fs::path(c.cache) / "reenact" / "tracks")) {
    const std::string p = e.path().string();
    if (p.find(".plate-") != std::string::npos && p.substr(p.size() - 4) == ".png" && p.find(".holes.") == std::string::npos)
      plate_path = p;
  }
  ASSERT_FALSE(plate_path.empty());
  for (const auto& e : fs::directory_iterator(fs::path(c.cache) / "reenact" / "tracks")) {
    const std::string p = e.path().string();
    if (p.size() > 4 && p.substr(p.size() - 4) == ".npz" && p.find(".camera.") == std::string::npos &&
        p.find(".plate-") == std::string::npos && p.find(".masks.") == std::string::npos &&
        p.find(plate_path.substr(0, plate_path.find(".plate-"))) == 0)
      track = p;
  }
  ASSERT_FALSE(track.empty());
  const std::vector<float> xy = io::NpzArchive::read(track).get("h36m_image").to_floats();
  const cv::Mat plate = cv::imread(plate_path);
  io::VideoReader reader(target);
  std::vector<cv::Mat> frames;
  for (io::Frame f; reader.read(f);) frames.push_back(f.bgr.clone());
  double aligned = 0, unaligned = 0;
  int n = 0;
  for (int t : {10, 25, 40, 55}) {
    const int64_t tf = data["camera"]["frames"][t]["target_frame"];
    char name[64];
    std::snprintf(name, sizeof name, "%05d_composite.png", t);
    const cv::Mat composite = cv::imread((fs::path(dbg) / "frames" / name).string());
    ASSERT_EQ(composite.size(), plate.size());
    cv::Mat keep(plate.size(), CV_8U, cv::Scalar(0));
    keep(cv::Rect(16, 16, plate.cols - 32, plate.rows - 32)).setTo(255);  // the edges: interpolation, unseen
    appearance::CropBox box = appearance::crop_box_for(joints_of(data["result_joints"][t]), {});
    box.side_px *= 1.25;
    cv::rectangle(keep, cv::Point(int(box.cx - box.side_px / 2), int(box.cy - box.side_px / 2)),
                  cv::Point(int(box.cx + box.side_px / 2), int(box.cy + box.side_px / 2)), cv::Scalar(0), cv::FILLED);
    float x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;  // the target person, with a margin
    for (int k = 0; k < 17; ++k) {
      const float x = xy[(tf * 17 + k) * 2], y = xy[(tf * 17 + k) * 2 + 1];
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    const float m = 0.3f * (y1 - y0);
    cv::rectangle(keep, cv::Point(int(x0 - m), int(y0 - m)), cv::Point(int(x1 + m), int(y1 + m)), cv::Scalar(0), cv::FILLED);
    cv::Mat d;
    cv::absdiff(composite, frames[tf], d);
    aligned += cv::mean(d, keep)[0] + cv::mean(d, keep)[1] + cv::mean(d, keep)[2];
    cv::absdiff(plate, frames[tf], d);
    unaligned += cv::mean(d, keep)[0] + cv::mean(d, keep)[1] + cv::mean(d, keep)[2];
    n += 3;
  }
  aligned /= n, unaligned /= n;
  std::printf("[ transfer ] hand-held target: output vs the target frame away from the people: %.2f grey levels "
              "(the plate of frame 0 would be %.2f)\n", aligned, unaligned);
  // (A static target's output is the plate to within the encoder's noise, < 3; here the plate is
  // resampled twice, into the reference and back, at 240p.)
  EXPECT_LT(aligned, 5.0);
  EXPECT_LT(aligned, 0.3 * unaligned);
}

// A hand-held target whose camera cannot be measured on a third of its frames (here: black
// frames, 3 of every 10, not the first): those frames are bridged from the aligned ones around them, the video
// stays "aligned" (before: the whole output fell back to inpainting the person out of every frame),
// and next to nothing of the output is spatially inpainted.
TEST(TransferCli, AHandHeldTargetWithFailedFramesKeepsItsPlateOnEveryFrame) {
  Clips c;
  const std::string target = c.dir.file("handheld_gaps.mp4"), out = c.dir.file("gaps.mp4");
  test::ffmpeg("-i " + shell_quote(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) +
               " -t 2.6 -vf \"crop=w=iw*0.9:h=ih*0.9:x='(iw-ow)/2+14*sin(n*0.7)':y='(ih-oh)/2+10*sin(n*0.5+1)',"
               "scale=-2:240,drawbox=enable='lt(mod(n+5\\,10)\\,3)':x=0:y=0:w=iw:h=ih:t=fill:c=black\" -c:v libx264 "
               "-crf 16 " + shell_quote(target));
  const json j = parse(c.run("transfer " + shell_quote(c.source) + " " + shell_quote(target) + " --appearance-model " +
                             shell_quote(shipped_model()) + " --json -o " + shell_quote(out)));
  ASSERT_FALSE(j.empty());
  const json& cam = j["target"]["camera"];
  EXPECT_EQ(cam["compositing"], "aligned") << cam.dump();
  EXPECT_GT(cam["failed_frames"].get<int>(), 15) << cam.dump();
  EXPECT_EQ(cam["bridged_frames"], cam["failed_frames"]) << cam.dump();
  EXPECT_EQ(cam["inpainted_frames"], 0) << cam.dump();
  EXPECT_EQ(cam["inpainted_share"].get<double>(), 0.0);
  EXPECT_EQ(j["frames"], 78);
}

// --check-pose with --side-by-side scores the result panel alone (written to a temporary file,
// removed after), as it scores a plain output: one run gives both.
TEST(TransferCli, CheckPoseScoresTheResultPanelOfASideBySide) {
  Clips c;
  const std::string out = c.dir.file("sbs.mp4"), tmp = c.dir.file("tmp");
  fs::create_directories(tmp);
  const json j = parse(test::run_command("TMPDIR=" + shell_quote(tmp) + " " +
                                   c.command("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) +
                                             " --appearance-model " + shell_quote(shipped_model()) +
                                             " --side-by-side --check-pose --json -o " + shell_quote(out))));
  ASSERT_FALSE(j.empty());
  io::VideoReader reader(out);
  EXPECT_GT(reader.frame_width(), 2 * reader.frame_height());  // source | target | result
  const json& pc = j["pose_consistency"];
  EXPECT_EQ(pc["frames"], 78);
  EXPECT_GE(pc["found_fraction"].get<double>(), 0.9);
  EXPECT_LT(pc["error_torso"].get<double>(), 0.3);
  EXPECT_TRUE(fs::is_empty(tmp)) << "the result panel's video was left in " << tmp;
}

TEST(TransferCli, SampleRendersAGridOfNewBehaviours) {
  Clips c;
  const std::string out = c.dir.file("samples.mp4");
  const std::string dbg = c.dir.file("dbg");
  const json j = parse(c.run("sample " + shell_quote(c.target) + " -n 4 --from prior --seed 3 --appearance-model " +
                             shell_quote(shipped_model()) + " --json --debug " + shell_quote(dbg) + " -o " +
                             shell_quote(out)));
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["samples"], 4);
  EXPECT_EQ(j["frames"], 60);
  io::VideoReader reader(out);
  EXPECT_EQ(reader.frame_width(), 2 * (426 / 2 / 2 * 2));  // 2 x 2 cells of half size
  EXPECT_EQ(reader.frame_height(), 2 * 120);
  // No source: the viewer shows the other five panels, without a missing image.
  EXPECT_FALSE(fs::exists(fs::path(dbg) / "frames/00000_source.png"));
  const auto browser = test::run_command("node " + shell_quote(std::string(REENACT_SOURCE_DIR) +
                                                               "/tests/viewer/check_viewer.mjs") + " " +
                                         shell_quote(dbg) + " " + shell_quote(c.dir.file("shot.png")));
  ASSERT_EQ(browser.exit_code, 0) << browser.err;
  const json b = json::parse(browser.out);
  EXPECT_TRUE(b["console_errors"].empty()) << b.dump();
  EXPECT_TRUE(b["page_errors"].empty()) << b.dump();
  EXPECT_EQ(b["stepped"]["panels"].size(), 5u);
  EXPECT_EQ(b["stepped"]["frame"], "10");
}

// A model of another person (the shipped one, the aerobics woman's, onto the dumbbell man) draws
// its own person: the target's detail is not pasted onto it (the man's face over her clothes), and
// the summary says why.
TEST(TransferCli, AModelOfAnotherPersonGetsNoneOfTheTargetsDetail) {
  Clips c;
  const json j = parse(c.run("transfer " + shell_quote(c.target) + " " + shell_quote(c.source) +
                             " --appearance-model " + shell_quote(shipped_model()) + " --json -o " +
                             shell_quote(c.dir.file("out.mp4"))));
  ASSERT_FALSE(j.empty());
  EXPECT_GT(j["appearance"]["start_render_l1"].get<double>(), 0.12) << j["appearance"].dump();
  EXPECT_EQ(j["appearance"]["detail"], 0.0);
  EXPECT_NE(j["appearance"]["detail_off"].get<std::string>().find("another person"), std::string::npos);
  EXPECT_TRUE(fs::exists(c.dir.file("out.mp4")));
}

// A model fitted to the target (here from a tiny fresh model, 0.1 min) is cached: the second run
// renders at once.
TEST(TransferCli, FittedAppearanceModelIsCachedByTheTargetsContent) {
  Clips c;
  const std::string tiny = c.tiny_model();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string args = "transfer " + shell_quote(c.source) + " " + shell_quote(c.target) +
                           " --fit-appearance 0.1 --base-appearance-model " + shell_quote(tiny) +
                           " --json -o " + shell_quote(c.dir.file("fit.mp4"));
  const json first = parse(c.run(args));
  ASSERT_FALSE(first.empty());
  EXPECT_TRUE(first["appearance"]["fitted"].get<bool>());
  EXPECT_FALSE(first["appearance"]["from_cache"].get<bool>());
  EXPECT_GT(first["appearance"]["steps"].get<int>(), 0);
  const json second = parse(c.run(args));
  EXPECT_TRUE(second["appearance"]["from_cache"].get<bool>());
  EXPECT_EQ(second["appearance"]["steps"], first["appearance"]["steps"]);
  // The fit (a person dataset of the target and the training) is skipped: the model is the cached
  // file, with the held-out L1 its fit measured (no time is compared: on a loaded machine the tiny
  // fit and the load of its file take about as long).
  EXPECT_EQ(second["appearance"]["fit"], "cached");
  EXPECT_EQ(second["appearance"]["model"], first["appearance"]["model"]);
  EXPECT_EQ(second["appearance"]["held_out_l1"], first["appearance"]["held_out_l1"]);

  // auto: a fit config whose plateau comes at the second check (a gain no check reaches) stops
  // there after its anneal, long before the ceiling, and says so.
  const std::string config = c.dir.file("fit.yaml");
  std::ofstream(config) << "frozen: [shape]\nlr: 1.0e-3\nauto:\n  ceiling_minutes: 2\n  check_every: 2\n"
                           "  check_frames: 2\n  patience: 1\n  min_gain: 0.99\n  anneal_fraction: 0.25\n";
  const std::string auto_args = "transfer " + shell_quote(c.source) + " " + shell_quote(c.target) +
                                " --fit-appearance auto --fit-config " + shell_quote(config) +
                                " --base-appearance-model " + shell_quote(tiny) + " --json -o " +
                                shell_quote(c.dir.file("auto.mp4"));
  const json fit = parse(c.run(auto_args));
  ASSERT_FALSE(fit.empty());
  EXPECT_EQ(fit["appearance"]["fit_appearance"], "auto");
  EXPECT_TRUE(fit["appearance"]["stopped_early"].get<bool>()) << fit["appearance"].dump();
  EXPECT_EQ(fit["appearance"]["anneal_from_step"], 4);
  EXPECT_EQ(fit["appearance"]["steps"], 4 + 1);
  EXPECT_GT(fit["appearance"]["held_out_l1"].get<double>(), 0);
  EXPECT_LT(fit["appearance"]["fit_s"].get<double>(), 60);
  // Cached: the held-out L1 comes back with the model.
  const json again = parse(c.run(auto_args));
  EXPECT_TRUE(again["appearance"]["from_cache"].get<bool>());
  EXPECT_EQ(again["appearance"]["held_out_l1"], fit["appearance"]["held_out_l1"]);

  // Bad budgets and configs: usage (2) naming the choices, config (4) naming the field.
  auto r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + " --fit-appearance soon -o " +
                 shell_quote(c.dir.file("x.mp4")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("auto or minutes"), std::string::npos) << r.err;
  std::ofstream(config) << "frozen: [head]\n";
  r = c.run(auto_args);
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("frozen"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(c.dir.file("x.mp4")));
}

// auto inside `transfer`: the fit ends early enough for the whole command to meet the config's
// transfer_minutes once the output is rendered. Here the render's estimate alone (60 s a frame) is
// over the goal, so the fit gets its floor (6 s) instead of the 2-minute ceiling it would run to
// (no plateau can come: every check counts as a gain), and says why.
TEST(TransferCli, AnAutoFitLeavesTheRendersTimeWithinTheTransfersGoal) {
  Clips c;
  const std::string tiny = c.tiny_model();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string config = c.dir.file("fit.yaml");
  std::ofstream(config) << "frozen: [shape]\nlr: 1.0e-3\nauto:\n  ceiling_minutes: 2\n  transfer_minutes: 0.5\n"
                           "  render_seconds_per_frame: 60\n  floor_minutes: 0.1\n  check_every: 5\n"
                           "  check_frames: 2\n  patience: 100\n  min_gain: 0\n";
  const json j = parse(c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) +
                             " --fit-appearance auto --fit-config " + shell_quote(config) + " --base-appearance-model " +
                             shell_quote(tiny) + " --json -o " + shell_quote(c.dir.file("auto.mp4"))));
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["appearance"]["fit"], "fitted");
  EXPECT_EQ(j["appearance"]["budget_by"], "floor") << j["appearance"].dump();
  EXPECT_DOUBLE_EQ(j["appearance"]["budget_s"].get<double>(), 6);
  EXPECT_FALSE(j["appearance"]["stopped_early"].get<bool>());
  EXPECT_LT(j["appearance"]["fit_s"].get<double>(), 40) << "the ceiling would have given it 120 s";
  // A floor above the ceiling is refused, naming the field.
  std::ofstream(config) << "auto:\n  ceiling_minutes: 1\n  floor_minutes: 2\n";
  const auto r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + " --fit-config " +
                       shell_quote(config) + " -o " + shell_quote(c.dir.file("x.mp4")));
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("floor_minutes"), std::string::npos) << r.err;
}

// The shipped fit configs load as documented, and --fit-appearance takes auto or minutes only.
TEST(AppearanceFit, TheShippedFitConfigsLoadAndBudgetsParse) {
  const std::string dir = std::string(REENACT_SOURCE_DIR) + "/configs/appearance/";
  const pipeline::FitOptions fit = pipeline::load_fit_options(dir + "fit.yaml");
  EXPECT_EQ(fit.frozen, (std::vector<std::string>{"shape", "appearance"}));
  EXPECT_FALSE(fit.augment_flip);
  EXPECT_DOUBLE_EQ(fit.auto_minutes, 2);
  EXPECT_DOUBLE_EQ(fit.transfer_minutes, 2);  // a new person's first result in two minutes
  EXPECT_GT(fit.render_seconds_per_frame, 0);
  EXPECT_LE(fit.floor_minutes, fit.auto_minutes);
  EXPECT_EQ(fit.check_every, 15);
  const pipeline::FitOptions fast = pipeline::load_fit_options(dir + "fit_fast.yaml");
  EXPECT_EQ(fast.frozen, fit.frozen);  // the default's schedule with a shorter ceiling
  EXPECT_DOUBLE_EQ(fast.lr, fit.lr);
  EXPECT_DOUBLE_EQ(fast.auto_minutes, 1.4);
  const pipeline::FitOptions whole = pipeline::load_fit_options(dir + "fit_whole.yaml");
  EXPECT_TRUE(whole.frozen.empty());
  EXPECT_DOUBLE_EQ(whole.lr, 5e-4);
  EXPECT_TRUE(whole.augment_flip);
  EXPECT_TRUE(pipeline::parse_fit_budget("auto").until_plateau);
  EXPECT_DOUBLE_EQ(pipeline::parse_fit_budget("10").minutes, 10);
  EXPECT_FALSE(pipeline::parse_fit_budget("0.5").until_plateau);
  for (const char* bad : {"0.05", "10min", "", "fast", "700"}) EXPECT_THROW(pipeline::parse_fit_budget(bad), Error) << bad;
}

TEST(TransferCli, BadInputsFailClearlyAndLeaveNothing) {
  Clips c;
  const std::string nobody = c.dir.file("nobody.mp4"), out = c.dir.file("o.mp4");
  test::ffmpeg("-f lavfi -i color=c=0x808070:s=320x240:d=2.5:r=25 -c:v libx264 " + shell_quote(nobody));
  const std::string model = " --appearance-model " + shell_quote(shipped_model());
  auto transfer = [&](const std::string& s, const std::string& t, const std::string& extra) {
    return c.run("transfer " + shell_quote(s) + " " + shell_quote(t) + model + " -o " + shell_quote(out) + extra);
  };
  auto r = transfer(nobody, c.target, "");
  EXPECT_EQ(r.exit_code, 6) << r.err;
  EXPECT_NE(r.err.find("source"), std::string::npos) << r.err;
  r = transfer(c.source, nobody, "");
  EXPECT_EQ(r.exit_code, 6) << r.err;
  EXPECT_NE(r.err.find("target"), std::string::npos) << r.err;
  r = transfer(c.source, c.target, " --at 500");  // the target has 60 frames
  EXPECT_EQ(r.exit_code, 3) << r.err;
  r = transfer(c.source, c.dir.file("missing.mp4"), "");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_FALSE(fs::exists(out));

  // Unwritable output: refused before any work (no pose track is cached).
  const auto t0 = std::chrono::steady_clock::now();
  r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + model + " -o /nonexistent/dir/o.mp4");
  EXPECT_EQ(r.exit_code, 7) << r.err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  // Not an appearance model (the behavior model) and a corrupt one.
  r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + " --appearance-model " +
            shell_quote(std::string(REENACT_SOURCE_DIR) + "/models/behavior/cmu.pt") + " -o " + shell_quote(out));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  std::ofstream(c.dir.file("corrupt.pt")) << "not a model";
  r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(c.target) + " --appearance-model " +
            shell_quote(c.dir.file("corrupt.pt")) + " -o " + shell_quote(out));
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_NE(r.err.find("corrupt.pt"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// Motion-capture sources (issue 15): a CMU BVH hop and a CMU ASF/AMC walk onto the target video.
// The output's length follows the source's (range), and each result's behavior code is much
// closer to its own source's than to an unrelated clip's (a CMU punch) — with the model's root
// motion as it is (--root source: the tight 240 px target would steer and shorten the hop).
TEST(TransferCli, MotionCaptureSourcesDriveTheTargetPerson) {
  Clips c;
  const std::string cmu = test::data_file("cmu_mocap");
  auto transfer = [&](const std::string& src, const std::string& range, const std::string& name) {
    return parse(c.run("transfer " + shell_quote(cmu + src) + " " + shell_quote(c.target) + " --source-range " + range +
                       " --appearance-model " + shell_quote(shipped_model()) + " --root source --side-by-side --json --debug " +
                       shell_quote(c.dir.file(name)) + " -o " + shell_quote(c.dir.file(name + ".mp4"))));
  };
  const json hop = transfer("/bvh_cgspeed/131_03.bvh", "2:6.2", "hop");  // 4.2 s: two 2 s windows
  const json walk = transfer("/asf_amc/02/02_02.amc", "0.2:2.4", "walk");  // 2.2 s: one window
  const json punch = transfer("/asf_amc/02/02_05.amc", "1:3.2", "punch");
  ASSERT_FALSE(hop.empty());
  ASSERT_FALSE(walk.empty());
  ASSERT_FALSE(punch.empty());
  EXPECT_EQ(hop["source"]["format"], "bvh");
  EXPECT_EQ(walk["source"]["format"], "asf/amc");
  EXPECT_EQ(hop["frames"], 126);  // the whole 4.2 s at 29.97 fps (2 windows and the one ending at its end)
  EXPECT_EQ(walk["frames"], 66);   // 2.2 s
  io::VideoReader sbs(c.dir.file("hop.mp4"));
  EXPECT_GT(sbs.frame_width(), 2 * sbs.frame_height());  // skeleton | target | result

  auto mu = [&](const std::string& name, const char* which) {
    std::ifstream in(c.dir.file(name) + "/run.json");
    return json::parse(in)["windows"][0][which].get<std::vector<double>>();
  };
  auto dist = [](const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0;
    for (size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(d);
  };
  for (const char* name : {"hop", "walk"}) {
    const double own = dist(mu(name, "result_mu"), mu(name, "source_mu"));
    const double unrelated = dist(mu(name, "result_mu"), mu("punch", "source_mu"));
    EXPECT_LT(own, 0.6 * unrelated) << name;
  }
  EXPECT_NEAR(dist(mu("hop", "result_mu"), mu("hop", "source_mu")), hop["windows"][0]["d_beta"].get<double>(), 1e-6);

  // Not motion: a text file named like a DeepMimic motion.
  std::ofstream(c.dir.file("notes.txt")) << "shopping list: milk\n";
  const auto r = c.run("transfer " + shell_quote(c.dir.file("notes.txt")) + " " + shell_quote(c.target) + " -o " +
                       shell_quote(c.dir.file("x.mp4")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("notes.txt"), std::string::npos) << r.err;
}

// A truncated target: --strict refuses it (exit 3, nothing written), also when its track comes from
// the cache of a run without --strict, which used its decodable frames.
TEST(TransferCli, StrictRefusesADamagedVideoAlsoFromTheCache) {
  Clips c;
  const std::string whole = c.dir.file("faststart.mp4"), cut = c.dir.file("cut.mp4");
  test::ffmpeg("-i " + shell_quote(c.target) + " -c copy -movflags +faststart " + shell_quote(whole));
  const auto size = fs::file_size(whole);
  ASSERT_EQ(test::run_command("(head -c " + std::to_string(size * 2 / 3) + " " + shell_quote(whole) + " > " + shell_quote(cut) + ")").exit_code, 0);
  const std::string model = " --appearance-model " + shell_quote(shipped_model());
  auto r = c.run("transfer --strict " + shell_quote(c.source) + " " + shell_quote(cut) + model + " -o " + shell_quote(c.dir.file("s.mp4")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("cut.mp4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--strict"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(c.dir.file("s.mp4")));
  r = c.run("transfer " + shell_quote(c.source) + " " + shell_quote(cut) + model + " -o " + shell_quote(c.dir.file("w.mp4")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = c.run("transfer --strict " + shell_quote(c.source) + " " + shell_quote(cut) + model + " -o " + shell_quote(c.dir.file("s.mp4")));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_FALSE(fs::exists(c.dir.file("s.mp4")));
}

TEST(TransferCli, CtrlCMidRunExits130AndLeavesNoPartialOutput) {
  Clips c;
  const std::string out = c.dir.file("o.mp4"), dbg = c.dir.file("dbg");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    setenv("XDG_CACHE_HOME", c.cache.c_str(), 1);
    const std::string model = shipped_model();
    execl(REENACT_BINARY, REENACT_BINARY, "-q", "--threads", "1", "transfer", c.source.c_str(), c.target.c_str(),
          "--appearance-model", model.c_str(), "--debug", dbg.c_str(), "-o", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until rendering has started (the encoder's part file exists), then Ctrl-C.
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(out + ".part") && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(fs::exists(out + ".part"));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".part"));
  EXPECT_FALSE(fs::exists(dbg));
  EXPECT_FALSE(fs::exists(dbg + ".part"));
}

}  // namespace
}  // namespace reenact
