// `reenact train appearance --data person.npz --config C -o model.pt [--init M] [--minutes N]
// [--resume]`: trains the appearance renderer. Writes a checkpoint every training.checkpoint_every
// steps (`<out>.ckpt`; --resume continues from it), a CSV log and a loss-curve PNG next to the
// output, preview grids (`<out stem>.grid.png`, appearance | stickman | (part warp) | output | truth), and the
// model file atomically at the end — also when the --minutes budget ends the sitting (the
// checkpoint is then kept so that a later --resume goes on). Launched as several processes
// (scripts/dist/launch_local.sh, srun) it trains data-parallel over c10d/Gloo.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>

#include "appearance/trainer.h"
#include "io/core/error.h"
#include "pipeline/cli/commands.h"
#include "training/distributed.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/render/loss_plot.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/progress.h"
#include "pose/pose_models.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using appearance::StepRecord;

struct TrainAppearanceOptions {
  std::string config, data, out, init, models_dir, log, plot, grid;
  bool resume = false;
  double minutes = 0;
  int64_t steps = 0, seed = -1, stop_after = 0;
};

std::string beside(const std::string& out, const std::string& ext) {
  const fs::path p(out);
  return (p.parent_path() / (p.stem().string() + ext)).string();
}

void write_logs(const std::vector<StepRecord>& h, const TrainAppearanceOptions& o) {
  std::ostringstream csv;
  csv << appearance::csv_header() << "\n";
  for (const StepRecord& r : h) csv << appearance::csv_row(r) << "\n";
  write_text_file(csv.str(), o.log);
  auto column = [&](auto get) {
    std::vector<double> v;
    for (const StepRecord& r : h) v.push_back(get(r));
    return v;
  };
  auto test = column([](const StepRecord& r) { return r.test_l1 >= 0 ? r.test_l1 : std::nan(""); });
  std::vector<PlotPanel> panels;
  panels.push_back({"loss (optimised)", {{"train", column([](const StepRecord& r) { return r.loss; })}}});
  panels.push_back({"L1 on the composite", {{"train", column([](const StepRecord& r) { return r.l1; })}, {"held-out", test}}});
  panels.push_back({"perceptual / alpha BCE / look", {{"perceptual", column([](const StepRecord& r) { return r.perceptual; })},
                                                      {"alpha", column([](const StepRecord& r) { return r.alpha; })},
                                                      {"look", column([](const StepRecord& r) { return r.look; })}}});
  panels.push_back({"KL (nats) / regressor MSE", {{"KL", column([](const StepRecord& r) { return r.kl; })},
                                                  {"regressor", column([](const StepRecord& r) { return r.regressor; })}}});
  const int every = h.size() > 1 ? static_cast<int>(h[1].step - h[0].step) : static_cast<int>(h[0].step);
  for (PlotPanel& p : panels) p.x_unit = "step", p.x_step = std::max(every, 1);
  write_png(draw_loss_plot(panels), o.plot);
}

int run_train_appearance(TrainAppearanceOptions o, const GlobalOptions& global) {
  const fs::path dir = fs::absolute(o.out).parent_path();
  if (!fs::is_directory(dir))
    throw Error(ErrorCode::kOutput, "cannot write '" + o.out + "': folder '" + dir.string() + "' does not exist");
  if (o.log.empty()) o.log = beside(o.out, ".csv");
  if (o.plot.empty()) o.plot = beside(o.out, ".png");
  if (o.grid.empty()) o.grid = beside(o.out, ".grid.png");
  appearance::AppearanceModel model;
  if (!o.init.empty()) {
    model = appearance::load_appearance_model(o.init);
    if (!o.config.empty()) {
      // Fine-tuning keeps the network of --init; only the training schedule comes from --config.
      const appearance::AppearanceOptions c = appearance::read_appearance_options(o.config);
      model.options.training = c.training;
      model.options.objective = c.objective;
    }
    model.gamma_kl = model.options.objective.gamma_kl_init;
  } else {
    if (o.config.empty()) throw Error(ErrorCode::kUsage, "train appearance: give --config (a fresh model) or --init");
    model = appearance::AppearanceModel::create(appearance::read_appearance_options(o.config));
  }
  if (o.steps > 0) model.options.training.steps = static_cast<int>(o.steps);
  if (o.seed >= 0) model.options.training.seed = static_cast<uint64_t>(o.seed);
  model.options.validate();
  const appearance::PersonDataset data = appearance::load_person_dataset(o.data);
  for (const auto& v : data.videos) model.trained_on.push_back(fs::path(v.path).filename().string());
  fit_threads_to_load();
  // Data-parallel when launched as several processes (torchrun or Slurm variables): each takes its
  // slice of every batch; the main process writes the logs, grids, checkpoints and the model.
  std::unique_ptr<training::GlooGroup> group;
  appearance::TrainerSettings s;
  if (const std::optional<training::DistributedEnv> env = training::distributed_env()) {
    if (model.options.training.batch < env->world)
      throw Error(ErrorCode::kConfig, "training.batch = " + std::to_string(model.options.training.batch) +
                                          " is less than the " + std::to_string(env->world) + " processes");
    group = std::make_unique<training::GlooGroup>(*env);
    s.parallel.rank = env->rank;
    s.parallel.world = env->world;
    s.parallel.allreduce_sum = [g = group.get()](std::vector<torch::Tensor>& t) { g->allreduce_sum(t); };
  }
  const bool main_process = s.parallel.is_main();
  spdlog::info("training the appearance model ({}², channels {}/{}, {} steps of batch {}{}) on {} crops of {} video(s)",
               model.resolution(), model.options.network.base_channels, model.options.network.max_channels,
               model.options.training.steps, model.options.training.batch,
               o.minutes > 0 ? fmt::format(", at most {:g} min", o.minutes) : "", data.indices(false).size(),
               data.videos.size());
  s.checkpoint = o.out + ".ckpt";
  s.resume = o.resume;
  s.minutes = o.minutes;
  install_interrupt_handler();  // Ctrl-C / SIGTERM: the trainer stops at the next step and checkpoints
  s.stop_requested = [] { return interrupted(); };
  s.stop_after = o.stop_after;
  s.models_dir = o.models_dir.empty() ? pose::default_models_dir() : o.models_dir;
  ProgressBar bar("train", model.options.training.steps, progress_wanted(global.quiet) && main_process);
  appearance::TrainerCallbacks cb;
  cb.progress = [&bar](int64_t done, int64_t) { bar.update(done); };
  cb.record = [&o](const std::vector<StepRecord>& h) {
    write_logs(h, o);
    const StepRecord& r = h.back();
    spdlog::debug("step {}: loss {:.4f}, L1 {:.4f}, perceptual {:.4f}, KL {:.0f}, gamma {:.4f}, held-out L1 {:.4f}",
                  r.step, r.loss, r.l1, r.perceptual, r.kl, r.gamma_kl, r.test_l1);
    if (r.test_l1 >= 0)
      spdlog::info("step {}: L1 {:.4f} (held-out {:.4f}), perceptual {:.4f}, KL {:.0f}, gamma_KL {:.4f} ({:.1f} min)",
                   r.step, r.l1, r.test_l1, r.perceptual, r.kl, r.gamma_kl, r.seconds / 60);
  };
  cb.grid = [&o](int64_t, const cv::Mat& grid) { write_png(grid, o.grid); };
  const auto t0 = std::chrono::steady_clock::now();
  appearance::TrainResult result = appearance::train_appearance(std::move(model), data, s, cb);
  bar.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double minutes = seconds / 60;
  if (group)
    spdlog::info("rank {} of {}: {} all-reduces, {:.2f} s in them ({:.1f} % of {:.1f} s)", group->rank(),
                 group->world(), group->allreduce_calls(), group->allreduce_seconds(),
                 100 * group->allreduce_seconds() / seconds, seconds);
  if (interrupted())
    throw_interrupted("no model written; the checkpoint '" + s.checkpoint + "' (step " +
                      std::to_string(result.model.steps_trained) + ") is kept: continue with --resume");
  if (!main_process) return 0;
  appearance::save_appearance_model(result.model, o.out);
  if (result.complete) {
    std::error_code ec;
    fs::remove(s.checkpoint, ec);
    spdlog::info("wrote '{}' ({} steps, {:.1f} min this sitting)", o.out, result.model.steps_trained, minutes);
  } else {
    spdlog::info("wrote '{}' at step {} of {} ({:.1f} min); continue with --resume (checkpoint '{}')", o.out,
                 result.model.steps_trained, result.model.options.training.steps, minutes, s.checkpoint);
  }
  return 0;
}

}  // namespace

void add_train_appearance(CLI::App& train, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<TrainAppearanceOptions>();
  CLI::App* a = train.add_subcommand("appearance", "Train the appearance renderer (variational U-Net) on a person dataset");
  a->add_option("--data", o->data, "Person dataset (.npz from 'reenact appearance dataset')")->required()->check(CLI::ExistingFile);
  a->add_option("--config", o->config, "Appearance config (YAML, see configs/appearance/); with --init: its training "
                                       "and objective sections only")->check(CLI::ExistingFile);
  a->add_option("-o,--out", o->out, "Output model file (.pt)")->required();
  a->add_option("--init", o->init, "Start from this trained model (fine-tuning on a new person)")->check(CLI::ExistingFile);
  a->add_option("--minutes", o->minutes, "Wall-time budget of this sitting in minutes (0 = none); the model is written "
                                         "when it ends, --resume goes on")->check(CLI::NonNegativeNumber);
  a->add_flag("--resume", o->resume, "Continue from <out>.ckpt");
  a->add_option("--steps", o->steps, "Override training.steps")->check(CLI::PositiveNumber);
  a->add_option("--seed", o->seed, "Override training.seed (same seed, same model)")->check(CLI::NonNegativeNumber);
  a->add_option("--log", o->log, "CSV log (default: <out stem>.csv)");
  a->add_option("--plot", o->plot, "Loss-curve PNG (default: <out stem>.png)");
  a->add_option("--grid", o->grid, "Preview grid PNG (default: <out stem>.grid.png)");
  a->add_option("--models", o->models_dir, "Folder of the pose models (perceptual network)");
  a->add_option("--stop-after", o->stop_after, "Stop after this many steps of this sitting (resume later)")
      ->check(CLI::NonNegativeNumber);
  a->footer("Example:\n  reenact appearance dataset ../shared/data/videos/romp_sample_video2_aerobics.mp4 --size 128 -o aerobics.npz\n"
            "  reenact train appearance --data aerobics.npz --config configs/appearance/cpu.yaml -o aerobics.pt --minutes 60");
  a->callback([o, &global, &run] { run = [o, &global] { return run_train_appearance(*o, global); }; });
}

}  // namespace reenact::pipeline
