// reenact: behavior-driven re-enactment of human motion in video. Entry point: parses the command
// line, sets up logging and the process settings, runs one subcommand and turns every error into
// one clear line on stderr and its exit code (README: "Exit codes").
#include <CLI/CLI.hpp>
#include <csignal>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <cstdlib>
#include <iostream>
#include <opencv2/core/version.hpp>

#include "io/data_dir.h"
#include "io/core/error.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/process_settings.h"

namespace {

using reenact::Error;
using reenact::ErrorCode;

void setup_logging(const reenact::pipeline::GlobalOptions& global) {
  auto logger = spdlog::stderr_color_mt("reenact");  // stdout carries results only
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  spdlog::set_default_logger(logger);
  std::string level = global.log_level;
  if (const char* env = std::getenv("REENACT_LOG_LEVEL"); env && level == "info") level = env;
  if (global.quiet && level == "info") level = "warn";
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off")
    throw Error(ErrorCode::kUsage, "--log-level '" + level + "': use trace, debug, info, warn, error or off");
  spdlog::set_level(parsed);
}

std::string version_text() {
  return "reenact 0.1.0\n"
         "  FFmpeg: libavformat " AV_STRINGIFY(LIBAVFORMAT_VERSION) ", libavcodec " AV_STRINGIFY(LIBAVCODEC_VERSION) "\n"
         "  OpenCV: " CV_VERSION "\n"
         "  BLAS:   " + std::string(reenact::pipeline::loaded_blas()) + "\n" +
         "  data:   " + reenact::io::data_dir() + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  // Past the file size limit (ulimit -f) a write fails (EFBIG) instead of killing the process, so
  // the writers remove their .part files and say so (exit 7).
  std::signal(SIGXFSZ, SIG_IGN);
  reenact::pipeline::GlobalOptions global;
  reenact::pipeline::Run run;
  // Named, so that help texts say "reenact" whatever path it was started by (docs/cli.md is generated from them).
  CLI::App app{"reenact: re-enact the behavior of a person in one video with the person of another video.", "reenact"};
  app.require_subcommand(1);
  app.add_option("--log-level", global.log_level, "Log level: trace, debug, info, warn, error, off")
      ->capture_default_str()
      ->envname("REENACT_LOG_LEVEL");
  app.add_option("--threads", global.threads, "Threads for torch and OpenCV (0 = all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("-q,--quiet", global.quiet, "No progress bar; warnings and errors only");
  app.set_version_flag("--version", version_text);
  app.footer("Run 'reenact <command> --help' for a command's options.\n"
             "Exit codes: 0 ok, 2 usage, 3 input, 4 config, 5 model, 6 no person, 7 output, 9 some batch jobs failed, 70 internal, 130 interrupted.");
  reenact::pipeline::add_transfer(app, global, run);
  reenact::pipeline::add_sample(app, global, run);
  reenact::pipeline::add_info(app, global, run);
  reenact::pipeline::add_frames(app, global, run);
  reenact::pipeline::add_motion(app, global, run);
  reenact::pipeline::add_dataset(app, global, run);
  reenact::pipeline::add_pose(app, global, run);
  reenact::pipeline::add_train(app, global, run);
  reenact::pipeline::add_behavior(app, global, run);
  reenact::pipeline::add_eval(app, global, run);
  reenact::pipeline::add_appearance(app, global, run);
  reenact::pipeline::add_batch(app, global, run);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::cerr << "reenact: " << e.what() << "\n" << "Run with --help for usage.\n";
    return static_cast<int>(ErrorCode::kUsage);
  } catch (const Error& e) {
    std::cerr << "reenact: error: " << e.what() << "\n";
    return e.exit_code();
  }
  try {
    setup_logging(global);
    reenact::pipeline::apply_process_settings(global.threads);
    return run();
  } catch (const Error& e) {
    std::cerr << "reenact: error: " << e.what() << "\n";
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << "reenact: internal error: " << e.what() << "\n"
              << "This is a bug in reenact; please report it with the command line.\n";
    return static_cast<int>(ErrorCode::kInternal);
  }
}
