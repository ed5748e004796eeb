// `reenact dataset build --config configs/motion/<name>.yaml -o data.npz`: windows for the behavior
// model from folders of motion capture, with a summary table; `reenact dataset info data.npz`.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <memory>

#include "io/mocap/motion_dataset.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {
namespace {

struct DatasetCliOptions {
  std::string config;
  std::string out;
  std::string data_root;  // overrides the config's
  std::string file;
};

int run_build(const DatasetCliOptions& o, const GlobalOptions& global) {
  io::DatasetOptions options = io::read_dataset_options(o.config);
  if (!o.data_root.empty()) options.data_root = o.data_root;
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("clips", 0, progress_wanted(global.quiet));
  const io::MotionDataset data = io::build_dataset(options, [&](int64_t done, int64_t total) {
    bar.set_total(total);
    bar.update(done);
  });
  bar.finish();
  io::save_dataset(data, o.out);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << io::summary_table(data);
  spdlog::info("wrote '{}': {} train / {} test windows of {} frames in {:.1f} s", o.out, data.train_windows(),
               data.test_windows(), data.window, s);
  return 0;
}

int run_info(const DatasetCliOptions& o) {
  std::cout << io::summary_table(io::load_dataset(o.file));
  return 0;
}

}  // namespace

void add_dataset(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<DatasetCliOptions>();
  CLI::App* dataset = app.add_subcommand("dataset", "Build and inspect motion datasets for the behavior model");
  dataset->require_subcommand(1);
  CLI::App* build = dataset->add_subcommand("build", "Cut motion capture into canonical 51-frame windows, split "
                                                     "train/test, z-score statistics; prints a summary table");
  build->add_option("--config", o->config, "Dataset config (YAML, see configs/motion/)")->required();
  build->add_option("-o,--out", o->out, "Output .npz")->required();
  build->add_option("--data-root", o->data_root, "Folder the config's source paths are relative to");
  build->footer("Example:\n  reenact dataset build --config configs/motion/cmu.yaml -o cmu.npz");
  build->callback([o, &global, &run] { run = [o, &global] { return run_build(*o, global); }; });
  CLI::App* info = dataset->add_subcommand("info", "Summary table of a built dataset");
  info->add_option("file", o->file, "Dataset .npz")->required();
  info->callback([o, &run] { run = [o] { return run_info(*o); }; });
}

}  // namespace reenact::pipeline
