// The cost of rendering at the person's size (appearance/native_render.h) on this CPU, per output
// frame, for a 720p and a 1080p target: the aerobics clip of ../shared/data (1920x1080, the woman
// ~900 px tall) and the same clip scaled to 1280x720 (ffmpeg, made in a temporary folder).
// Poses: the clip's own BlazePose track (first --frames frames, cached like the product's);
// renderer: the shipped model (models/appearance/default.pt) at the product's precision (auto).
// Per stage, mean ms per frame over --repeats passes over the frames:
//   network      the 128² renders (Renderer::render, batch 8)
//   upscaled     native_crop without a reference (the render scaled to the box), + paste_crop
//   native       native_crop with the detail of the nearest reference (the clip's frames 0 and
//                every 10th, as the transfer keeps its target frames), + paste_crop
// then frames per second of network + native, and the process's peak RSS.
//
//   build/bench/native_render_bench [--frames 16] [--repeats 3] [--threads 2]
#include <ATen/Parallel.h>
#include <sys/resource.h>

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/native_render.h"
#include "appearance/person_crop.h"
#include "appearance/renderer.h"
#include "io/video/video_reader.h"
#include "pipeline/process/process_settings.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/video_track.h"

namespace {

using Clock = std::chrono::steady_clock;
using namespace reenact;
namespace fs = std::filesystem;

double since_ms(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

struct Row {
  std::string target;
  int side = 0;
  double network = 0, upscaled = 0, native = 0;
};

Row measure(const std::string& name, const std::string& video, int frames, int repeats) {
  pose::TrackOptions t;
  t.max_frames = frames;
  const pose::VideoTrack track = pose::track_video(video, t);
  std::vector<cv::Mat> images;
  std::vector<appearance::BodyKeypoints> poses;
  {
    io::VideoReader reader(video);
    io::Frame f;
    while (static_cast<int>(images.size()) < frames && reader.read(f)) {
      if (f.index >= track.frames() || !track.track.body.is_valid(f.index)) continue;
      const pose::FramePose& p = track.track.frames[f.index];
      std::array<Eigen::Vector2f, 33> px;
      std::array<float, 33> vis;
      for (int j = 0; j < 33; ++j) px[j] = p.landmarks.body[j].image_px.head<2>(), vis[j] = p.landmarks.body[j].visibility;
      images.push_back(f.bgr.clone());
      poses.push_back({pose::h36m_from_blazepose(px), pose::h36m_visibility_from_blazepose(vis)});
    }
  }
  auto model = std::make_shared<appearance::AppearanceModel>(
      appearance::load_appearance_model(appearance::default_appearance_model_path()));
  appearance::Renderer renderer(model);
  const int S = renderer.resolution();
  std::vector<appearance::NativeReference> references;
  for (size_t i = 0; i < images.size(); i += 10) {
    const appearance::CropBox box = appearance::crop_box_for(poses[i], {});
    references.push_back({images[i], poses[i], box});
  }
  const appearance::CropBox box0 = appearance::crop_box_for(poses[0], {});
  renderer.set_appearance({appearance::crop_image(images[0], box0, S)}, {appearance::to_crop(poses[0], box0, S)});
  std::vector<appearance::CropBox> boxes;
  std::vector<appearance::BodyKeypoints> crops;
  for (const auto& p : poses) {
    boxes.push_back(appearance::crop_box_for(p, {}));
    crops.push_back(appearance::to_crop(p, boxes.back(), S));
  }
  Row row{name, appearance::native_side(boxes[0], {})};
  const appearance::DetailOptions detail;
  for (int r = 0; r < repeats + 1; ++r) {  // the first pass warms up
    const auto t0 = Clock::now();
    std::vector<appearance::RenderedCrop> low = renderer.render(crops, 8);
    const double network = since_ms(t0);
    double up = 0, native = 0;
    for (size_t i = 0; i < low.size(); ++i) {
      appearance::clean_alpha(low[i].alpha, crops[i]);
      cv::Mat frame = images[i].clone();
      const auto t1 = Clock::now();
      const appearance::RenderedCrop a = appearance::native_crop(low[i], boxes[i], poses[i], nullptr, detail);
      appearance::paste_crop(frame, a.bgr, a.alpha, boxes[i]);
      const auto t2 = Clock::now();
      const appearance::RenderedCrop b = appearance::native_crop(
          low[i], boxes[i], poses[i], appearance::nearest_reference(references, poses[i]), detail);
      appearance::paste_crop(frame, b.bgr, b.alpha, boxes[i]);
      up += std::chrono::duration<double, std::milli>(t2 - t1).count();
      native += since_ms(t2);
    }
    if (r == 0) continue;
    row.network += network / low.size() / repeats;
    row.upscaled += up / low.size() / repeats;
    row.native += native / low.size() / repeats;
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 16, repeats = 3, threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") frames = std::stoi(argv[i + 1]);
    else if (a == "--repeats") repeats = std::stoi(argv[i + 1]);
    else if (a == "--threads") threads = std::stoi(argv[i + 1]);
    else {
      std::cerr << "usage: native_render_bench [--frames 16] [--repeats 3] [--threads 2]\n";
      return 2;
    }
  }
  try {
    pipeline::apply_process_settings(threads);
    const fs::path data = std::getenv("REENACT_TEST_DATA") ? fs::path(std::getenv("REENACT_TEST_DATA"))
                                                           : fs::path(REENACT_DEFAULT_TEST_DATA);
    const std::string full = (data / "videos/romp_sample_video2_aerobics.mp4").string();
    const fs::path tmp = fs::temp_directory_path() / ("native_render_bench_" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    const std::string small = (tmp / "aerobics_720p.mp4").string();
    const std::string cmd = "ffmpeg -v error -y -i '" + full + "' -t 2 -vf scale=1280:720 -an -c:v libx264 -crf 12 '" +
                            small + "'";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("ffmpeg failed: " + cmd);
    std::vector<Row> rows{measure("720p (1280x720)", small, frames, repeats),
                          measure("1080p (1920x1080)", full, frames, repeats)};
    fs::remove_all(tmp);
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    std::printf("| target | person's box (px) | network 128² (ms/frame) | upscaled + paste | native + paste | "
                "frames/s (network + native) |\n|---|---:|---:|---:|---:|---:|\n");
    for (const Row& r : rows)
      std::printf("| %s | %d | %.1f | %.1f | %.1f | %.1f |\n", r.target.c_str(), r.side, r.network, r.upscaled, r.native,
                  1000.0 / (r.network + r.native));
    std::printf("\n%d threads (torch intra-op %d), %d frames x %d repeats; peak RSS %.0f MB\n", threads,
                at::get_num_threads(), frames, repeats, u.ru_maxrss / 1024.0);
  } catch (const std::exception& e) {
    std::cerr << "native_render_bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
