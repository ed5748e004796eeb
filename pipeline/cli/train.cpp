// `reenact train behavior --config C --data D -o model.pt` and `reenact train flow --model model.pt
// --data D`: train the behavior model, then its normalizing flow. Both write a checkpoint after
// every epoch (`<out>.ckpt`, removed when training ends; --resume continues from it), a per-epoch
// CSV log and a loss-curve PNG next to the output, and the model file itself atomically at the end.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>

#include "behavior/trainer.h"
#include "io/core/error.h"
#include "pipeline/cli/commands.h"
#include "pipeline/cli/dataset_input.h"
#include "training/distributed.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/render/loss_plot.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using behavior::EpochRecord;

struct TrainCliOptions {
  std::string config, data, out, model;
  std::string log, plot;  // default: next to the output
  bool resume = false;
  int epochs = 0;         // 0 = the config's
  int64_t seed = -1;      // -1 = the config's
  int stop_after = 0;     // hidden: stop after this many epochs (tests of --resume)
};

std::string stem_path(const std::string& out, const std::string& ext) {
  fs::path p(out);
  return (p.parent_path() / (p.stem().string() + ext)).string();
}

void check_output(const std::string& out) {
  const fs::path dir = fs::absolute(out).parent_path();
  if (!fs::is_directory(dir))
    throw Error(ErrorCode::kOutput, "cannot write '" + out + "': folder '" + dir.string() + "' does not exist");
}

void write_logs(const std::vector<EpochRecord>& h, bool flow, const TrainCliOptions& o) {
  std::ostringstream csv;
  csv << behavior::csv_header(flow) << "\n";
  for (const EpochRecord& r : h) csv << behavior::csv_row(r, flow) << "\n";
  write_text_file(csv.str(), o.log);
  auto column = [&](auto get) {
    std::vector<double> v;
    for (const EpochRecord& r : h) v.push_back(get(r));
    return v;
  };
  std::vector<PlotPanel> panels;
  if (flow) {
    panels.push_back({"flow loss (Eq. 6) per dimension", {{"train", column([](auto& r) { return r.loss; })}}});
    panels.push_back({"held-out log p(z) per dimension", {{"test", column([](auto& r) { return r.test_loglik; })}}});
  } else {
    panels.push_back({"VAE loss", {{"train", column([](auto& r) { return r.loss; })}}});
    panels.push_back({"reconstruction MSE (z-scored)", {{"train", column([](auto& r) { return r.rec; })},
                                                        {"held-out", column([](auto& r) { return r.test_rec; })}}});
    panels.push_back({"KL (nats)", {{"train", column([](auto& r) { return r.kl; })},
                                    {"held-out", column([](auto& r) { return r.test_kl; })}}});
    panels.push_back({"gamma_KL and posture-model MSE", {{"gamma_KL", column([](auto& r) { return r.gamma_kl; })},
                                                         {"psi MSE", column([](auto& r) { return r.posture; })}}});
  }
  write_png(draw_loss_plot(panels), o.plot);
}

behavior::TrainerCallbacks callbacks(ProgressBar& bar, bool flow, const TrainCliOptions& o) {
  behavior::TrainerCallbacks cb;
  cb.progress = [&bar](int64_t done, int64_t total) {
    // Ctrl-C / SIGTERM: stop at this batch; the checkpoint of the last whole epoch stays for --resume.
    if (interrupted()) throw_interrupted("the checkpoint of the last finished epoch is kept: continue with --resume");
    bar.set_total(total);
    bar.update(done);
  };
  cb.epoch_end = [flow, &o](const std::vector<EpochRecord>& h, const behavior::BehaviorModel&) {
    write_logs(h, flow, o);
    const EpochRecord& r = h.back();
    if (flow)
      spdlog::info("flow epoch {}: loss/dim {:.4f}, held-out log p(z)/dim {:.4f} ({:.1f} s)", r.epoch, r.loss,
                   r.test_loglik, r.seconds);
    else
      spdlog::info("epoch {}: loss {:.4f}, rec {:.4f} (held-out {:.4f}), KL {:.1f}, gamma_KL {:.4f}, psi {:.3f} ({:.1f} s)",
                   r.epoch, r.loss, r.rec, r.test_rec, r.kl, r.gamma_kl, r.posture, r.seconds);
  };
  return cb;
}

void finish(const behavior::BehaviorModel& model, const std::string& out, const std::string& checkpoint, bool complete,
            double seconds) {
  if (!complete) {
    spdlog::info("stopped early; resume with --resume (checkpoint '{}')", checkpoint);
    return;
  }
  behavior::save_behavior_model(model, out);
  std::error_code ec;
  fs::remove(checkpoint, ec);
  spdlog::info("wrote '{}' ({} epochs, {:.1f} min)", out, model.epochs_trained, seconds / 60);
}

int run_train_behavior(TrainCliOptions o, const GlobalOptions& global) {
  behavior::BehaviorOptions options = behavior::read_behavior_options(o.config);
  if (o.epochs > 0) {
    options.training.epochs = o.epochs;
    options.training.freeze_last_epochs = std::min(options.training.freeze_last_epochs, o.epochs - 1);
  }
  if (o.seed >= 0) options.training.seed = static_cast<uint64_t>(o.seed);
  options.validate();
  check_output(o.out);
  if (o.log.empty()) o.log = stem_path(o.out, ".csv");
  if (o.plot.empty()) o.plot = stem_path(o.out, ".png");
  const io::MotionDataset data = load_or_build_dataset(o.data, global.quiet);
  spdlog::info("training the {} behavior model (latent {}, {} epochs, batch {}) on {} windows",
               behavior::to_string(options.objective.objective), options.network.latent_dim, options.training.epochs,
               options.training.batch, data.train_windows());
  // Data-parallel when launched as several processes (torchrun or Slurm variables): the main
  // process writes the logs, checkpoints and the model; every process reads the checkpoint on --resume.
  std::unique_ptr<training::GlooGroup> group;
  behavior::TrainerSettings settings{o.out + ".ckpt", o.resume, o.stop_after, {}};
  if (const std::optional<training::DistributedEnv> env = training::distributed_env()) {
    if (options.training.batch < env->world)
      throw Error(ErrorCode::kConfig, "training.batch = " + std::to_string(options.training.batch) + " is less than the " +
                                          std::to_string(env->world) + " processes");
    group = std::make_unique<training::GlooGroup>(*env);
    settings.parallel.rank = env->rank;
    settings.parallel.world = env->world;
    settings.parallel.allreduce_sum = [g = group.get()](std::vector<torch::Tensor>& t) { g->allreduce_sum(t); };
  }
  const bool main_process = settings.parallel.is_main();
  install_interrupt_handler();
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("train", 0, progress_wanted(global.quiet) && main_process);
  std::vector<EpochRecord> history;
  behavior::TrainerCallbacks cb = callbacks(bar, false, o);
  if (!main_process) cb.epoch_end = nullptr;
  behavior::BehaviorModel model = behavior::train_behavior(options, data, settings, cb, &history);
  bar.finish();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (group)
    spdlog::info("rank {} of {}: {} all-reduces, {:.2f} s in them ({:.1f} % of {:.1f} s)", group->rank(),
                 group->world(), group->allreduce_calls(), group->allreduce_seconds(),
                 100 * group->allreduce_seconds() / s, s);
  if (main_process) finish(model, o.out, settings.checkpoint, model.epochs_trained == options.training.epochs, s);
  return 0;
}

int run_train_flow(TrainCliOptions o, const GlobalOptions& global) {
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  if (o.out.empty()) o.out = o.model;
  if (o.epochs > 0) model.options.flow.epochs = o.epochs;
  if (o.seed >= 0) model.options.flow.seed = static_cast<uint64_t>(o.seed);
  model.options.validate();
  check_output(o.out);
  if (o.log.empty()) o.log = stem_path(o.out, ".flow.csv");
  if (o.plot.empty()) o.plot = stem_path(o.out, ".flow.png");
  const io::MotionDataset data = load_or_build_dataset(o.data, global.quiet);
  spdlog::info("training the flow ({} blocks, width {}, {} epochs) on posteriors of {} windows", model.options.flow.blocks,
               model.options.flow.hidden, model.options.flow.epochs, data.train_windows());
  install_interrupt_handler();
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("flow", 0, progress_wanted(global.quiet));
  const std::string checkpoint = o.out + ".flow.ckpt";
  std::vector<EpochRecord> history;
  behavior::train_flow(model, data, {checkpoint, o.resume, o.stop_after, {}}, callbacks(bar, true, o), &history);
  bar.finish();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const bool complete = !history.empty() && history.back().epoch == model.options.flow.epochs;
  finish(model, o.out, checkpoint, complete, s);
  return 0;
}

}  // namespace

void add_train(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<TrainCliOptions>();
  CLI::App* train = app.add_subcommand("train", "Train the behavior model, its normalizing flow, or the appearance renderer");
  train->require_subcommand(1);
  CLI::App* b = train->add_subcommand("behavior", "Train the behavior cVAE (encoder, decoder, posture model) on a motion dataset");
  b->add_option("--config", o->config, "Behavior config (YAML, see configs/behavior/)")->required()->check(CLI::ExistingFile);
  b->add_option("--data", o->data, "Dataset: .npz from 'reenact dataset build', or a dataset config .yaml")
      ->required()
      ->check(CLI::ExistingFile);
  b->add_option("-o,--out", o->out, "Output model file (.pt)")->required();
  b->add_flag("--resume", o->resume, "Continue from <out>.ckpt after an interruption");
  b->add_option("--epochs", o->epochs, "Override training.epochs")->check(CLI::PositiveNumber);
  b->add_option("--seed", o->seed, "Override training.seed (same seed, same model)")->check(CLI::NonNegativeNumber);
  b->add_option("--log", o->log, "Per-epoch CSV log (default: <out stem>.csv)");
  b->add_option("--plot", o->plot, "Loss-curve PNG (default: <out stem>.png)");
  b->add_option("--stop-after", o->stop_after, "Stop after this many epochs of this run (resume later)")
      ->check(CLI::NonNegativeNumber);
  b->footer("Example:\n  reenact train behavior --config configs/behavior/cpu.yaml --data configs/motion/cmu.yaml "
            "-o models/behavior/cmu.pt");
  b->callback([o, &global, &run] { run = [o, &global] { return run_train_behavior(*o, global); }; });

  CLI::App* f = train->add_subcommand("flow", "Train the normalizing flow of a trained behavior model (for sampling)");
  f->add_option("--model", o->model, "Trained behavior model (.pt)")->required()->check(CLI::ExistingFile);
  f->add_option("--data", o->data, "The dataset the model was trained on (.npz or config .yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  f->add_option("-o,--out", o->out, "Output model file with the flow (default: overwrite --model)");
  f->add_flag("--resume", o->resume, "Continue from <out>.flow.ckpt after an interruption");
  f->add_option("--epochs", o->epochs, "Override flow.epochs")->check(CLI::PositiveNumber);
  f->add_option("--seed", o->seed, "Override flow.seed")->check(CLI::NonNegativeNumber);
  f->add_option("--log", o->log, "Per-epoch CSV log (default: <out stem>.flow.csv)");
  f->add_option("--plot", o->plot, "Loss-curve PNG (default: <out stem>.flow.png)");
  f->add_option("--stop-after", o->stop_after, "Stop after this many epochs of this run (resume later)")
      ->check(CLI::NonNegativeNumber);
  f->footer("Example:\n  reenact train flow --model models/behavior/cmu.pt --data configs/motion/cmu.yaml");
  f->callback([o, &global, &run] { run = [o, &global] { return run_train_flow(*o, global); }; });
  add_train_appearance(*train, global, run);
}

}  // namespace reenact::pipeline
