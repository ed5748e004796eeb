// Decode + re-encode throughput of reenact's VideoReader -> VideoWriter against FFmpeg's own CLI
// (`ffmpeg -i IN -c:v libx264 -preset P -crf C -an OUT`), timed alternately in the same run so the
// shared, noisy cores affect both alike. Prints a markdown table of medians.
//
//   build/bench/transcode_bench [--input clip.mp4] [--presets medium,veryfast] [--repeats 5] [--crf 18]
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "io/video/video_reader.h"
#include "io/video/video_writer.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using namespace reenact;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string quote(const std::string& s) { return "'" + s + "'"; }

// Seconds for our decode -> BGR -> encode of the whole clip; `frames` receives the frame count.
double time_reenact(const std::string& input, const std::string& output, const std::string& preset, int crf,
                    int64_t& frames) {
  const auto t0 = Clock::now();
  io::VideoReader reader(input);
  io::WriterOptions options;
  options.fps = reader.info().fps;
  options.preset = preset;
  options.crf = crf;
  io::VideoWriter writer(output, reader.frame_width(), reader.frame_height(), options);
  for (io::Frame f; reader.read(f);) writer.write(f.bgr);
  writer.close();
  frames = writer.frames_written();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double time_decode_only(const std::string& input) {
  const auto t0 = Clock::now();
  io::VideoReader reader(input);
  for (io::Frame f; reader.read(f);) {
  }
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double time_ffmpeg(const std::string& input, const std::string& output, const std::string& preset, int crf) {
  const std::string cmd = "ffmpeg -nostdin -hide_banner -loglevel error -y -i " + quote(input) +
                          " -c:v libx264 -preset " + preset + " -crf " + std::to_string(crf) + " -an " +
                          quote(output);
  const auto t0 = Clock::now();
  const int status = std::system(cmd.c_str());
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("ffmpeg failed: " + cmd);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string input = std::string(REENACT_DEFAULT_TEST_DATA) + "/videos/sports2d_demo4_walk_sideview.mp4";
  std::string presets_arg = "medium,veryfast";
  int repeats = 5, crf = 18;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i], value = argv[i + 1];
    if (key == "--input") input = value;
    else if (key == "--presets") presets_arg = value;
    else if (key == "--repeats") repeats = std::stoi(value);
    else if (key == "--crf") crf = std::stoi(value);
    else {
      std::cerr << "unknown option " << key << "\n";
      return 2;
    }
  }
  std::vector<std::string> presets;
  std::stringstream ss(presets_arg);
  for (std::string p; std::getline(ss, p, ',');) presets.push_back(p);

  try {
    const io::VideoInfo info = io::probe_video(input);
    const fs::path tmp = fs::temp_directory_path() / ("reenact_bench_" + std::to_string(getpid()));
    fs::create_directories(tmp);
    const std::string ours_out = (tmp / "ours.mp4").string(), ffmpeg_out = (tmp / "ffmpeg.mp4").string();
    std::printf("input: %s (%dx%d, %s fps, %lld frames), crf %d, %d repeats, median\n\n", input.c_str(), info.width,
                info.height, info.fps.str().c_str(), static_cast<long long>(info.frame_count), crf, repeats);
    std::vector<double> decode;
    for (int r = 0; r < repeats; ++r) decode.push_back(time_decode_only(input));
    std::printf("| preset | reenact s | reenact fps | ffmpeg CLI s | ffmpeg fps | ratio (reenact/ffmpeg time) |\n");
    std::printf("|---|---|---|---|---|---|\n");
    for (const std::string& preset : presets) {
      std::vector<double> ours, theirs;
      int64_t frames = 0;
      time_reenact(input, ours_out, preset, crf, frames);  // warm-up: page cache, codec init
      for (int r = 0; r < repeats; ++r) {
        ours.push_back(time_reenact(input, ours_out, preset, crf, frames));
        theirs.push_back(time_ffmpeg(input, ffmpeg_out, preset, crf));
      }
      const double a = median(ours), b = median(theirs);
      std::printf("| %s | %.2f | %.1f | %.2f | %.1f | %.2fx |\n", preset.c_str(), a, frames / a, b, frames / b, a / b);
      std::fflush(stdout);
    }
    const double d = median(decode);
    std::printf("\ndecode to BGR only (VideoReader): %.2f s, %.1f fps\n", d, info.frame_count / d);
    fs::remove_all(tmp);
  } catch (const std::exception& e) {
    std::cerr << "transcode_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
