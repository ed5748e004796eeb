// `reenact motion info|convert|render FILE`: look at, convert and render motion-capture files
// (BVH, ASF/AMC, DeepMimic, Human3.6M npz, reenact pose sequences).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "io/core/error.h"
#include "io/core/motion.h"
#include "io/mocap/motion_file.h"
#include "pipeline/cli/bvh_options.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/progress.h"
#include "pipeline/render/skeleton_render.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

struct MotionOptions {
  std::string file;
  std::string out;
  io::MotionReadOptions read;
  double fps = 0;         // resample to this rate; 0 = keep
  bool raw = false;       // keep the rig's own joints instead of mapping to H36M-17
  bool json = false;
  std::string take;       // Human3.6M: "S1/Walking 1" (one of several sequences)
  RenderOptions render;
  io::BvhWriteOptions bvh;    // output .bvh
};

void add_read_options(CLI::App* cmd, MotionOptions& o) {
  cmd->add_option("file", o.file, "Motion file: .bvh, .amc (+ .asf beside it), DeepMimic .txt, .npz")->required();
  cmd->add_option("--unit", o.read.unit, "BVH length unit: auto, m, cm, mm, inch, cmu or metres per unit")
      ->capture_default_str();
  cmd->add_option("--capture-fps", o.read.fps, "Capture rate of the file, overriding its own (0 = the file's)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--asf", o.read.asf, "ASF skeleton for an .amc (default: the .asf in its folder)");
  cmd->add_option("--character", o.read.character, "DeepMimic character file (default: characters/humanoid3d.txt)");
  cmd->add_option("--rig-mapping", o.read.rig_mapping, "Built-in rig table (default: the one that fits)");
  cmd->add_option("--take", o.take, "For files with several sequences (Human3.6M): e.g. 'S1/Walking 1'");
}

// The sequences of the file, mapped to H36M-17 unless raw, resampled when asked, one take if given.
std::vector<PoseSequence> load(const MotionOptions& o) {
  std::vector<PoseSequence> all = io::read_motion_file(o.file, o.read);
  std::vector<PoseSequence> out;
  for (PoseSequence& s : all) {
    if (!o.take.empty() && s.source.find(":" + o.take) == std::string::npos) continue;
    PoseSequence seq = o.raw ? std::move(s) : io::to_h36m(s, o.read.rig_mapping);
    out.push_back(o.fps > 0 ? resample(seq, o.fps) : std::move(seq));
  }
  if (out.empty()) throw Error(ErrorCode::kInput, "'" + o.file + "' has no sequence '" + o.take + "'");
  return out;
}

nlohmann::json describe(const PoseSequence& rig, const PoseSequence& body) {
  return {{"source", rig.source}, {"format", rig.format}, {"frames", rig.frames}, {"fps", rig.fps},
          {"duration_s", rig.duration_s()}, {"joints", rig.joints()}, {"subject", rig.subject},
          {"action", rig.action}, {"stature_m", median_stature_m(body)},
          {"root_path_m", [&] {
             double d = 0;
             for (int64_t t = 1; t < body.frames; ++t)
               d += (body.at(t, h36m::kPelvis) - body.at(t - 1, h36m::kPelvis)).head<3>().norm();
             return d;
           }()}};
}

int run_info(const MotionOptions& o) {
  nlohmann::json all = nlohmann::json::array();
  for (const PoseSequence& rig : io::read_motion_file(o.file, o.read)) {
    if (!o.take.empty() && rig.source.find(":" + o.take) == std::string::npos) continue;
    const PoseSequence body = io::to_h36m(rig, o.read.rig_mapping);
    nlohmann::json j = describe(rig, body);
    std::string names;
    for (const auto& n : rig.skeleton.joints()) names += (names.empty() ? "" : " ") + n;
    j["joint_names"] = names;
    if (o.json) {
      all.push_back(j);
      continue;
    }
    std::cout << fmt::format("source      {}\nformat      {}\nframes      {} at {:g} fps ({:.2f} s)\njoints      {}\n"
                             "subject     {}\naction      {}\nstature     {:.2f} m\nroot path   {:.2f} m\n\n",
                             j["source"].get<std::string>(), j["format"].get<std::string>(), rig.frames, rig.fps,
                             rig.duration_s(), rig.joints(), rig.subject.empty() ? "-" : rig.subject,
                             rig.action.empty() ? "-" : rig.action, j["stature_m"].get<double>(),
                             j["root_path_m"].get<double>());
  }
  if (o.json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
  return 0;
}

int run_convert(const MotionOptions& o) {
  check_not_an_input(o.out, {o.file});
  const std::vector<PoseSequence> seqs = load(o);
  if (seqs.size() > 1)
    throw Error(ErrorCode::kUsage, "'" + o.file + "' holds " + std::to_string(seqs.size()) +
                                       " sequences; choose one with --take (see reenact motion info)");
  if (fs::path(o.out).extension() == ".bvh") {
    if (o.raw) throw Error(ErrorCode::kUsage, "--raw and a .bvh output: BVH export writes the 17-joint body");
    write_bvh_logged(seqs[0], o.out, o.bvh);
    return 0;
  }
  if (fs::path(o.out).extension() != ".npz")
    throw Error(ErrorCode::kUsage, "output '" + o.out + "': use .npz (pose sequence) or .bvh");
  save_pose_sequence(seqs[0], o.out);
  spdlog::info("wrote '{}': {} frames at {:g} fps, {} joints", o.out, seqs[0].frames, seqs[0].fps, seqs[0].joints());
  return 0;
}

int run_render(const MotionOptions& o, const GlobalOptions& global) {
  const std::vector<PoseSequence> seqs = load(o);
  if (seqs.size() > 1) throw Error(ErrorCode::kUsage, "'" + o.file + "' holds several sequences; choose one with --take");
  ProgressBar bar("render", seqs[0].frames, progress_wanted(global.quiet));
  render_video(seqs[0], o.out, o.render, [&](int64_t done, int64_t) { bar.update(done); });
  bar.finish();
  spdlog::info("wrote '{}' ({} frames)", o.out, seqs[0].frames);
  return 0;
}

}  // namespace

void add_motion(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<MotionOptions>();
  CLI::App* motion = app.add_subcommand("motion", "Inspect, convert and render motion capture (BVH, ASF/AMC, "
                                                  "DeepMimic, Human3.6M)");
  motion->require_subcommand(1);

  CLI::App* info = motion->add_subcommand("info", "Frames, rate, joints, stature, labels of a motion file");
  add_read_options(info, *o);
  info->add_flag("--json", o->json, "Print JSON");
  info->footer("Example:\n  reenact motion info ../shared/data/cmu_mocap/bvh_cgspeed/01_01.bvh");
  info->callback([o, &run] { run = [o] { return run_info(*o); }; });

  CLI::App* convert = motion->add_subcommand("convert", "Write a motion as a 17-joint PoseSequence .npz (metres, y up) "
                                                        "or as a BVH (.bvh)");
  add_read_options(convert, *o);
  convert->add_option("-o,--out", o->out, "Output: .npz (pose sequence) or .bvh")->required();
  convert->add_option("--fps", o->fps, "Resample to this rate in Hz (0 = keep the capture rate)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  convert->add_flag("--raw", o->raw, "Keep the rig's own joints instead of the H36M-17 body (.npz only)");
  add_bvh_options(convert, o->bvh);
  convert->footer("Examples:\n  reenact motion convert ../shared/data/cmu_mocap/bvh_salsa_60_61/60_01_scaled.bvh "
                  "--capture-fps 60 --fps 25 -o salsa.npz\n"
                  "  reenact motion convert walk_track.npz -o walk.bvh --up z   (for Blender's Z-up import)");
  convert->callback([o, &run] { run = [o] { return run_convert(*o); }; });

  CLI::App* render = motion->add_subcommand("render", "Render the 3D skeleton to a video, camera framing the motion");
  add_read_options(render, *o);
  render->add_option("-o,--out", o->out, "Output video (.mp4)")->required();
  render->add_flag("--raw", o->raw, "Draw the rig's own joints instead of the H36M-17 body");
  render->add_option("--fps", o->fps, "Resample before rendering (0 = keep)")->check(CLI::NonNegativeNumber);
  render->add_option("--width", o->render.width, "Video width, pixels")->capture_default_str();
  render->add_option("--height", o->render.height, "Video height, pixels")->capture_default_str();
  render->add_option("--elevation", o->render.elevation_deg, "Camera elevation, degrees")->capture_default_str();
  render->add_option("--azimuth", o->render.azimuth_deg, "Camera azimuth, degrees (default: facing the person)");
  render->footer("Example:\n  reenact motion render ../shared/data/cmu_mocap/bvh_cgspeed/131_03.bvh -o hop.mp4");
  render->callback([o, &global, &run] { run = [o, &global] { return run_render(*o, global); }; });
}

}  // namespace reenact::pipeline
