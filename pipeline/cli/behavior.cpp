// `reenact behavior transfer|sample|encode`: the behavior model on PoseSequence files (.npz from
// `reenact pose` or `reenact motion convert`). Targets are given as FILE[:FRAME] (default frame 0).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>

#include "behavior/reenactment.h"
#include "io/core/error.h"
#include "io/npz.h"
#include "pipeline/cli/bvh_options.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/render/skeleton_render.h"

namespace reenact::pipeline {
namespace {

struct BehaviorCliOptions {
  std::string model = behavior::default_model_path();
  std::string source, target, input, out, render;
  std::string bvh;  // also write the result as BVH here
  io::BvhWriteOptions bvh_options;
  int count = 10;
  int windows = 1;
  std::string from = "flow";
  uint64_t seed = 0;
  int64_t stride = 0;
  bool raw = false;
};

struct FileFrame {
  std::string file;
  int64_t frame = 0;
};

// "walk.npz:120" -> {walk.npz, 120}; "walk.npz" -> {walk.npz, 0}.
FileFrame parse_file_frame(const std::string& arg) {
  const size_t colon = arg.rfind(':');
  if (colon != std::string::npos && colon + 1 < arg.size() &&
      std::all_of(arg.begin() + colon + 1, arg.end(), [](unsigned char c) { return std::isdigit(c); }))
    return {arg.substr(0, colon), std::stoll(arg.substr(colon + 1))};
  return {arg, 0};
}

// "out.bvh", 3 -> "out_3.bvh".
std::string numbered_path(const std::string& path, int k) {
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "_" + std::to_string(k) + p.extension().string())).string();
}

void maybe_render(const PoseSequence& seq, const std::string& path) {
  if (path.empty()) return;
  render_video(seq, path, RenderOptions{});
  spdlog::info("rendered '{}'", path);
}

// Before any work: a --bvh path must name a .bvh (the options are checked by CLI11).
void check_bvh_path(const std::string& path) {
  if (!path.empty() && std::filesystem::path(path).extension() != ".bvh")
    throw Error(ErrorCode::kUsage, "--bvh '" + path + "': the file name must end in .bvh");
}

int run_transfer(const BehaviorCliOptions& o) {
  check_bvh_path(o.bvh);
  check_not_an_input(o.out, {o.source, o.target, o.model});
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  const PoseSequence source = load_pose_sequence(o.source);
  const FileFrame t = parse_file_frame(o.target);
  const PoseSequence target = load_pose_sequence(t.file);
  const PoseSequence out = behavior::transfer(model, source, target, t.frame, !o.raw);
  save_pose_sequence(out, o.out);
  spdlog::info("wrote '{}': {} frames at {} Hz, behavior of '{}' from '{}' frame {}", o.out, out.frames, out.fps, o.source,
               t.file, t.frame);
  maybe_render(out, o.render);
  if (!o.bvh.empty()) write_bvh_logged(out, o.bvh, o.bvh_options);
  return 0;
}

int run_sample(const BehaviorCliOptions& o) {
  check_bvh_path(o.bvh);
  check_not_an_input(o.out, {o.target, o.model});
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  const FileFrame t = parse_file_frame(o.target);
  const PoseSequence target = load_pose_sequence(t.file);
  const auto from = o.from == "prior" ? behavior::SampleFrom::kPrior : behavior::SampleFrom::kFlow;
  const std::vector<PoseSequence> samples = behavior::sample(model, target, t.frame, o.count, from, o.seed, o.windows, !o.raw);
  // One file: sample 0 as the PoseSequence itself, all of them stacked in `samples` [N, T, 17, 3].
  io::NpzArchive npz = to_npz(samples.front());
  std::vector<float> all;
  for (const PoseSequence& s : samples) all.insert(all.end(), s.xyz.begin(), s.xyz.end());
  npz.set("samples", io::NpyArray::floats(all, {static_cast<int64_t>(samples.size()), samples.front().frames, 17, 3}));
  npz.write(o.out);
  spdlog::info("wrote '{}': {} samples ({}) of {} frames from '{}' frame {}", o.out, samples.size(), o.from,
               samples.front().frames, t.file, t.frame);
  maybe_render(samples.front(), o.render);
  for (size_t k = 0; !o.bvh.empty() && k < samples.size(); ++k)
    write_bvh_logged(samples[k], samples.size() == 1 ? o.bvh : numbered_path(o.bvh, static_cast<int>(k)), o.bvh_options);
  return 0;
}

int run_encode(const BehaviorCliOptions& o) {
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  const PoseSequence seq = behavior::prepare_sequence(model, load_pose_sequence(o.input), "input");
  const std::vector<behavior::BehaviorCode> codes = behavior::encode(model, seq, o.stride);
  std::vector<float> mu, logstd;
  std::vector<int64_t> start;
  for (const auto& c : codes) {
    mu.insert(mu.end(), c.mu.begin(), c.mu.end());
    logstd.insert(logstd.end(), c.logstd.begin(), c.logstd.end());
    start.push_back(c.start_frame);
  }
  const int64_t n = static_cast<int64_t>(codes.size()), d = model.latent_dim();
  io::NpzArchive npz;
  npz.set("mu", io::NpyArray::floats(mu, {n, d}));
  npz.set("logstd", io::NpyArray::floats(logstd, {n, d}));
  npz.set("start_frame", io::NpyArray::int64s(start, {n}));
  npz.set("fps", io::NpyArray::scalar(model.fps));
  npz.set("window", io::NpyArray::scalar(model.seq_len()));
  npz.set("source", io::NpyArray::string(o.input));
  npz.write(o.out);
  spdlog::info("wrote '{}': {} windows of {} frames, codes of {} dimensions", o.out, n, model.seq_len(), d);
  return 0;
}

}  // namespace

void add_behavior(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<BehaviorCliOptions>();
  CLI::App* b = app.add_subcommand("behavior", "Transfer, sample and encode behavior on pose sequences (.npz)");
  b->require_subcommand(1);
  auto model_option = [o](CLI::App* c) {
    c->add_option("--model", o->model, "Behavior model file (default: the shipped models/behavior/cmu.pt, or $REENACT_BEHAVIOR_MODEL)");
  };
  CLI::App* t = b->add_subcommand("transfer", "Perform the behavior of a source sequence from a target's posture");
  model_option(t);
  t->add_option("--source", o->source, "Pose sequence with the behavior (any length >= 2 s)")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("--target", o->target, "Pose sequence of the target person, FILE[:FRAME] (start posture, default frame 0)")
      ->required();
  t->add_option("-o,--out", o->out, "Output pose sequence (.npz)")->required();
  t->add_option("--render", o->render, "Also render the result as a skeleton video (.mp4)");
  t->add_flag("--raw", o->raw, "Keep the model's raw joint positions (default: the target's bone lengths are kept)");
  t->add_option("--bvh", o->bvh, "Also write the result as BVH (.bvh)");
  add_bvh_options(t, o->bvh_options);
  t->footer("Example:\n  reenact behavior transfer --source dance.npz --target me.npz:30 -o me_dancing.npz --render me.mp4");
  t->callback([o, &run] { run = [o] { return run_transfer(*o); }; });

  CLI::App* s = b->add_subcommand("sample", "Sample new behaviors from a target's posture");
  model_option(s);
  s->add_option("--target", o->target, "Pose sequence of the target person, FILE[:FRAME]")->required();
  s->add_option("-n,--count", o->count, "Number of samples")->capture_default_str()->check(CLI::PositiveNumber);
  s->add_option("--from", o->from, "prior: z ~ N(0, I); flow: through the normalizing flow (paper §3.4)")
      ->capture_default_str()
      ->check(CLI::IsMember({"prior", "flow"}));
  s->add_option("--windows", o->windows, "Chained 2 s windows per sample")->capture_default_str()->check(CLI::PositiveNumber);
  s->add_option("--seed", o->seed, "Random seed")->capture_default_str();
  s->add_option("-o,--out", o->out, "Output .npz: sample 0 as a pose sequence, all in 'samples' [N, T, 17, 3]")->required();
  s->add_option("--render", o->render, "Also render sample 0 as a skeleton video (.mp4)");
  s->add_flag("--raw", o->raw, "Keep the model's raw joint positions (default: the target's bone lengths are kept)");
  s->add_option("--bvh", o->bvh, "Also write the samples as BVH: this file for one, FILE_0.bvh, FILE_1.bvh, ... for several");
  add_bvh_options(s, o->bvh_options);
  s->footer("Example:\n  reenact behavior sample --target me.npz -n 10 -o samples.npz");
  s->callback([o, &run] { run = [o] { return run_sample(*o); }; });

  CLI::App* e = b->add_subcommand("encode", "Behavior codes (posterior mean and log std) of every window of a sequence");
  model_option(e);
  e->add_option("input", o->input, "Pose sequence (.npz)")->required()->check(CLI::ExistingFile);
  e->add_option("--stride", o->stride, "Frames between windows (0 = the window length)")->capture_default_str();
  e->add_option("-o,--out", o->out, "Output .npz: mu, logstd [W, D], start_frame [W]")->required();
  e->footer("Example:\n  reenact behavior encode dance.npz -o dance_codes.npz");
  e->callback([o, &run] { run = [o] { return run_encode(*o); }; });
  (void)global;
}

}  // namespace reenact::pipeline
