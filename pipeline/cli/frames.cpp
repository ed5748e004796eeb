// `reenact frames VIDEO -o DIR [--every N] [--start T | --start-frame F] [--count K]`: dumps frames
// as PNG (frame_<index>.png), the first frame-by-frame debugging tool.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

struct FramesOptions {
  std::string video;
  std::string out_dir;
  int64_t every = 1;         // keep every N-th frame
  double start_s = -1;       // first time to dump, seconds (< 0: not given)
  int64_t start_frame = -1;  // or first frame index (< 0: not given)
  int64_t count = 0;         // frames to write; 0 = all
  bool raw_orientation = false;
};

void prepare_dir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw Error(ErrorCode::kOutput, "cannot write frames to '" + dir + "': it is a file, not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot create folder '" + dir + "': " + ec.message());
}

int run_frames(const FramesOptions& o, const GlobalOptions& global) {
  io::ReaderOptions reader_options;
  reader_options.apply_rotation = !o.raw_orientation;
  io::VideoReader reader(o.video, reader_options);
  prepare_dir(o.out_dir);
  int64_t first = 0;
  if (o.start_frame >= 0) {
    reader.seek_frame(o.start_frame);
    first = o.start_frame;
  } else if (o.start_s >= 0) {
    reader.seek_time(o.start_s);
    first = static_cast<int64_t>(o.start_s * reader.info().fps.value());
  }
  int64_t expected = std::max<int64_t>(0, (reader.info().frame_count - first + o.every - 1) / o.every);
  if (o.count > 0) expected = std::min(expected, o.count);
  ProgressBar bar("frames", expected, progress_wanted(global.quiet));
  int64_t written = 0, seen = 0;
  for (io::Frame frame; (o.count == 0 || written < o.count) && reader.read(frame); ++seen) {
    if (seen % o.every != 0) continue;
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(frame.index));
    write_png(frame.bgr, fs::path(o.out_dir) / name);
    bar.update(++written);
  }
  bar.finish();
  if (written == 0)
    throw Error(ErrorCode::kInput, "no frames were written: '" + o.video + "' has no frames at or after the start");
  spdlog::info("wrote {} frames of '{}' to '{}'", written, o.video, o.out_dir);
  return 0;
}

}  // namespace

void add_frames(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<FramesOptions>();
  CLI::App* cmd = app.add_subcommand("frames", "Dump video frames as PNG files (frame_<index>.png)");
  cmd->add_option("video", o->video, "Input video")->required();
  cmd->add_option("-o,--out", o->out_dir, "Output folder (created if missing)")->required();
  cmd->add_option("--every", o->every, "Keep every N-th frame")->check(CLI::PositiveNumber)->capture_default_str();
  auto* start = cmd->add_option("--start", o->start_s, "Start time in seconds")->check(CLI::NonNegativeNumber);
  cmd->add_option("--start-frame", o->start_frame, "Start at this frame index")
      ->check(CLI::NonNegativeNumber)
      ->excludes(start);
  cmd->add_option("--count", o->count, "Write at most K frames (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--raw-orientation", o->raw_orientation, "Do not apply the video's rotation metadata");
  cmd->footer("Example:\n  reenact frames ../shared/data/videos/openpose_video.avi -o frames/ --every 10 --start 1.5");
  cmd->callback([o, &global, &run] { run = [o, &global] { return run_frames(*o, global); }; });
}

}  // namespace reenact::pipeline
