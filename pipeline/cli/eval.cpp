// `reenact eval behavior --model M --data D [--json]`: the paper's Tables 1-4 on the held-out split
// (behavior/evaluation.h). Auxiliary networks are trained on the training split on the spot.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <memory>

#include "behavior/evaluation.h"
#include "pipeline/cli/commands.h"
#include "pipeline/dataset_input.h"
#include "pipeline/progress.h"

namespace reenact::pipeline {
namespace {

struct EvalCliOptions {
  std::string model, data;
  bool json = false;
  behavior::EvaluationOptions options;
};

int run_eval_behavior(const EvalCliOptions& o, const GlobalOptions& global) {
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  const MotionDataset data = load_or_build_dataset(o.data, global.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("eval", 6, progress_wanted(global.quiet) && !o.json);
  const behavior::EvaluationReport r =
      behavior::evaluate_behavior(model, data, o.options, [&](const std::string& stage, int done, int) {
        bar.update(done);
        if (done < 6) spdlog::debug("eval: {}", stage);
      });
  bar.finish();
  std::cout << (o.json ? behavior::to_json(r) + "\n" : behavior::to_markdown(r));
  spdlog::info("evaluated '{}' in {:.1f} s", o.model,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

}  // namespace

void add_eval(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<EvalCliOptions>();
  CLI::App* eval = app.add_subcommand("eval", "Evaluate models as in the paper");
  eval->require_subcommand(1);
  CLI::App* b = eval->add_subcommand("behavior", "Tables 1-4 of the paper on a dataset's held-out split");
  b->add_option("--model", o->model, "Behavior model file")->required()->check(CLI::ExistingFile);
  b->add_option("--data", o->data, "Dataset (.npz or config .yaml); scored on its held-out split")
      ->required()
      ->check(CLI::ExistingFile);
  b->add_flag("--json", o->json, "Print one JSON object instead of the tables");
  b->add_option("--seed", o->options.seed, "Seed of pairs, samples and auxiliary networks")->capture_default_str();
  b->add_option("--regressor-epochs", o->options.regressor_epochs, "Epochs of each RE regressor")->capture_default_str();
  b->add_option("--classifier-epochs", o->options.classifier_epochs, "Epochs of the action classifier")
      ->capture_default_str();
  b->add_option("--classifier-hidden", o->options.classifier_hidden, "LSTM width of the action classifier")
      ->capture_default_str();
  b->add_option("--realism-epochs", o->options.realism_epochs, "Epochs of each realism classifier")->capture_default_str();
  b->add_option("--sample-starts", o->options.sample_starts, "Start postures for ASD/FSD/APD")->capture_default_str();
  b->footer("Example:\n  reenact eval behavior --model full.pt --data cmu_bandai.npz");
  b->callback([o, &global, &run] { run = [o, &global] { return run_eval_behavior(*o, global); }; });
}

}  // namespace reenact::pipeline
