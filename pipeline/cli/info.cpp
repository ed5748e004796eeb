// `reenact info VIDEO... [--json] [--count]`: container and stream metadata of videos.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>

#include "io/video/video_reader.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {
namespace {

struct InfoOptions {
  std::vector<std::string> videos;
  bool json = false;
  bool count = false;  // decode every frame to count them (slow, exact even for broken headers)
};

nlohmann::json to_json(const io::VideoInfo& v, int64_t decoded) {
  nlohmann::json j = {{"path", v.path},
                      {"container", v.container},
                      {"codec", v.codec},
                      {"pixel_format", v.pixel_format},
                      {"width", v.width},
                      {"height", v.height},
                      {"display_width", v.display_width()},
                      {"display_height", v.display_height()},
                      {"rotation_deg", v.rotation_deg},
                      {"focal_length_35mm", v.focal_length_35mm},
                      {"fps", v.fps.str()},
                      {"fps_value", v.fps.value()},
                      {"duration_s", v.duration_s},
                      {"frame_count", v.frame_count},
                      {"bit_rate", v.bit_rate},
                      {"has_audio", v.has_audio},
                      {"audio_codec", v.audio_codec}};
  if (decoded >= 0) j["decoded_frames"] = decoded;
  return j;
}

int64_t count_decoded(const std::string& path, bool quiet) {
  io::VideoReader reader(path);
  ProgressBar bar("count", reader.info().frame_count, progress_wanted(quiet));
  io::Frame frame;
  while (reader.read(frame)) bar.update(reader.frames_read());
  bar.finish();
  return reader.frames_read();
}

int run_info(const InfoOptions& o, const GlobalOptions& global) {
  std::vector<io::VideoInfo> infos;  // every file is checked before anything is printed
  for (const std::string& path : o.videos) infos.push_back(io::probe_video(path));
  nlohmann::json all = nlohmann::json::array();
  for (const io::VideoInfo& info : infos) {
    const int64_t decoded = o.count ? count_decoded(info.path, global.quiet) : -1;
    if (o.json) {
      all.push_back(to_json(info, decoded));
      continue;
    }
    std::cout << io::describe(info);
    if (decoded >= 0) std::cout << "decoded       " << decoded << " frames\n";
    if (o.videos.size() > 1) std::cout << "\n";
  }
  if (o.json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
  return 0;
}

}  // namespace

void add_info(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Show container, codec, size, exact fps, duration, frame count and "
                                             "rotation of videos");
  cmd->add_option("videos", o->videos, "Video files (any container/codec FFmpeg reads)")->required();
  cmd->add_flag("--json", o->json, "Print JSON (an object, or an array for several files) instead of text");
  cmd->add_flag("--count", o->count, "Also decode every frame and report how many decoded (slow)");
  cmd->footer("Example:\n  reenact info ../shared/data/videos/sports2d_demo4_walk_sideview.mp4 --json");
  cmd->callback([o, &global, &run] { run = [o, &global] { return run_info(*o, global); }; });
}

}  // namespace reenact::pipeline
