// The `reenact` subcommands. Each pipeline/cli/<name>.cpp registers one with add_<name>(), which
// binds its options and, when that subcommand is parsed, stores in `run` what main() calls after
// the process settings are applied. The return value of `run` is the exit code.
#pragma once

#include <functional>
#include <string>

namespace CLI {
class App;
}

namespace reenact::pipeline {

// Options every subcommand shares (set on the top-level app).
struct GlobalOptions {
  std::string log_level = "info";  // trace, debug, info, warn, error, off (env REENACT_LOG_LEVEL)
  int threads = 0;                 // torch + OpenCV threads; 0 = all cores
  bool quiet = false;              // no progress bar, warnings and errors only
};

using Run = std::function<int()>;

void add_info(CLI::App& app, const GlobalOptions& global, Run& run);
void add_frames(CLI::App& app, const GlobalOptions& global, Run& run);
void add_motion(CLI::App& app, const GlobalOptions& global, Run& run);
void add_dataset(CLI::App& app, const GlobalOptions& global, Run& run);
void add_pose(CLI::App& app, const GlobalOptions& global, Run& run);
void add_behavior(CLI::App& app, const GlobalOptions& global, Run& run);
void add_eval(CLI::App& app, const GlobalOptions& global, Run& run);
void add_train(CLI::App& app, const GlobalOptions& global, Run& run);
void add_train_appearance(CLI::App& train, const GlobalOptions& global, Run& run);  // under `train`
void add_appearance(CLI::App& app, const GlobalOptions& global, Run& run);
void add_transfer(CLI::App& app, const GlobalOptions& global, Run& run);
void add_sample(CLI::App& app, const GlobalOptions& global, Run& run);
void add_batch(CLI::App& app, const GlobalOptions& global, Run& run);

}  // namespace reenact::pipeline
