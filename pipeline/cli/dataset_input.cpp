#include "pipeline/cli/dataset_input.h"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "io/core/error.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {

io::MotionDataset load_or_build_dataset(const std::string& path, bool quiet) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext != ".yaml" && ext != ".yml") {
    io::MotionDataset data = io::load_dataset(path);
    spdlog::info("dataset '{}': {} train / {} test windows", path, data.train_windows(), data.test_windows());
    return data;
  }
  const io::DatasetOptions options = io::read_dataset_options(path);
  ProgressBar bar("clips", 0, progress_wanted(quiet));
  io::MotionDataset data = io::build_dataset(options, [&](int64_t done, int64_t total) {
    bar.set_total(total);
    bar.update(done);
  });
  bar.finish();
  spdlog::info("built dataset from '{}': {} train / {} test windows", path, data.train_windows(), data.test_windows());
  return data;
}

}  // namespace reenact::pipeline
