// How well is the never-seen part of a clean plate filled? (issue 32: a person who never moves
// away leaves a region no frame shows.) For each video: the plate as the transfer builds it (its
// cached track, 32 sampled frames), filled by each method, and per method: the hole's share of the
// frame, its mean contrast to a 10-px ring (grey levels), its texture ratio (variance of the
// Laplacian inside the hole ÷ in a 30-px ring: 0 = a smooth blur where the scene has detail, ~1 =
// as detailed as around it) and the plate's seconds (median and fill). Writes NAME.<method>.png,
// NAME.holes.png and NAME.telea.png (OpenCV's Telea inpainting of the holes, for comparison).
// PLATE_CHECK_NO_FEET=1: the person's masks alone, without the feet's region (the plate before).
//   plate_check OUT_DIR VIDEO...
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "io/video/video_reader.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/tracked_video.h"
#include "pose/video_track.h"

using namespace reenact;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: plate_check OUT_DIR VIDEO...\n");
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  std::printf("| video | method | hole %% | contrast (grey) | texture ratio | plate s |\n|---|---|---|---|---|---|\n");
  for (int a = 2; a < argc; ++a) {
    const std::string video = argv[a];
    pipeline::TrackingRequest r;
    r.clean_plate = true;
    const int64_t total = io::probe_video(video).frame_count;
    const int64_t every = std::max<int64_t>(1, total / r.plate_samples);
    std::vector<cv::Mat> frames, masks;
    pose::TrackCallbacks cb;
    const bool feet = !std::getenv("PLATE_CHECK_NO_FEET");  // (before the feet were left out)
    cb.visit = [&](const io::Frame& f, const pose::FramePose& pose, const cv::Mat& mask) {
      if (f.index % every == 0 && static_cast<int>(frames.size()) < r.plate_samples)
        frames.push_back(f.bgr.clone()),
            masks.push_back(feet ? pipeline::plate_person_mask(pose, mask, f.bgr.size()) : mask.clone());
    };
    pose::track_video(video, r.pose_options(), cb);
    const std::string name = std::filesystem::path(video).stem().string();
    for (const pipeline::PlateFill fill :
         {pipeline::PlateFill::kPushPull, pipeline::PlateFill::kFrequencySelective, pipeline::PlateFill::kPatch}) {
      pipeline::CleanPlateOptions o;
      o.fill = fill;
      const auto t0 = std::chrono::steady_clock::now();
      const pipeline::CleanPlate p = pipeline::build_clean_plate(frames, masks, o);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const char* method = fill == pipeline::PlateFill::kPushPull             ? "push-pull"
                           : fill == pipeline::PlateFill::kFrequencySelective ? "frequency-selective"
                                                                              : "patch";
      std::printf("| %s | %s | %.1f | %.1f | %.2f | %.1f |\n", name.c_str(), method, 100 * p.hole_fraction,
                  p.hole_contrast, p.hole_texture_ratio, s);
      std::fflush(stdout);
      cv::imwrite((out / (name + "." + method + ".png")).string(), p.bgr);
      cv::imwrite((out / (name + ".holes.png")).string(), p.holes);
      if (fill == pipeline::PlateFill::kPushPull) {
        cv::Mat telea;
        cv::inpaint(p.bgr, p.holes, telea, 5, cv::INPAINT_TELEA);
        cv::imwrite((out / (name + ".telea.png")).string(), telea);
      }
    }
  }
}
