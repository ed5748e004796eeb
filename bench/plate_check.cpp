// How well is the never-seen part of a clean plate filled? (issue 32: a person who never moves
// away leaves a region no frame shows.) For each video: the plate as the transfer builds it (its
// cached track, 32 sampled frames), filled by each method, and per method: the hole's share of the
// frame, its mean contrast to a 10-px ring (grey levels), its texture ratio (variance of the
// Laplacian inside the hole ÷ in a 30-px ring: 0 = a smooth blur where the scene has detail, ~1 =
// as detailed as around it) and the plate's seconds (median and fill). Writes NAME.<method>.png,
// NAME.holes.png and NAME.telea.png (OpenCV's Telea inpainting of the holes, for comparison).
// PLATE_CHECK_NO_FEET=1: the person's masks alone, without the feet's region (the plate before).
// Then, with a known truth: the person's never-seen region moved sideways (±15, ±25, ±35 % of
// the width) onto parts of the plate that frames do show, filled by each method from the plate around
// it, and each fill's mean |error| against the plate's own pixels there (grey levels).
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
#include <opencv2/xphoto/inpainting.hpp>

#include "io/video/video_reader.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/patch_fill.h"
#include "pipeline/transfer/tracked_video.h"
#include "pose/video_track.h"

using namespace reenact;

namespace {

struct TruthRow {
  std::string video;
  double shift, push_pull, fsr, patch, patch_s;
};

// The never-seen region of `plate` moved sideways by `shift` × its width onto seen pixels, filled.
bool known_truth(const pipeline::CleanPlate& plate, double shift, TruthRow& row, const std::filesystem::path& out) {
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, shift * plate.bgr.cols, 0, 1, 0);
  cv::Mat region, near_holes;
  cv::warpAffine(plate.holes, region, m, plate.holes.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::dilate(plate.holes, near_holes, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(61, 61)));
  if (cv::countNonZero(plate.holes) == 0 || cv::countNonZero(region) < 0.95 * cv::countNonZero(plate.holes) || cv::countNonZero(region & near_holes) > 0) return false;
  cv::Mat weight;
  cv::Mat(region == 0).convertTo(weight, CV_32F, 1 / 255.0);
  const cv::Mat smooth = pipeline::push_pull_fill(plate.bgr, weight);
  cv::Mat fsr;
  cv::xphoto::inpaint(smooth, region == 0, fsr, cv::xphoto::INPAINT_FSR_FAST);
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat patch = pipeline::patch_fill(smooth, region, {}, {});
  row.patch_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.shift = shift;
  row.push_pull = pipeline::region_error(smooth, plate.bgr, region);
  row.fsr = pipeline::region_error(fsr, plate.bgr, region);
  row.patch = pipeline::region_error(patch, plate.bgr, region);
  char tag[32];
  std::snprintf(tag, sizeof tag, ".truth%+.2f.", shift);
  const cv::Rect box = cv::boundingRect(region);
  const cv::Rect around = cv::Rect(box.x - box.width / 2, box.y - 20, 2 * box.width, box.height + 40) & cv::Rect(0, 0, region.cols, region.rows);
  cv::Mat strip;
  cv::hconcat(std::vector<cv::Mat>{plate.bgr(around), fsr(around), patch(around)}, strip);
  cv::imwrite((out / (row.video + tag + "truth-fsr-patch.png")).string(), strip);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: plate_check OUT_DIR VIDEO...\n");
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  std::printf("| video | method | hole %% | contrast (grey) | texture ratio | plate s |\n|---|---|---|---|---|---|\n");
  std::vector<TruthRow> truth;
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
      if (fill == pipeline::PlateFill::kPatch && p.bgr.cols <= 1280 && p.bgr.rows <= 1280)  // (FSR at full size)
        for (const double shift : {-0.35, -0.25, -0.15, 0.15, 0.25, 0.35}) {
          TruthRow row{name};
          if (known_truth(p, shift, row, out)) truth.push_back(row);
        }
      if (fill == pipeline::PlateFill::kPushPull) {
        cv::Mat telea;
        cv::inpaint(p.bgr, p.holes, telea, 5, cv::INPAINT_TELEA);
        cv::imwrite((out / (name + ".telea.png")).string(), telea);
      }
    }
  }
  std::printf("\nKnown truth: the never-seen region moved sideways onto seen pixels, mean |error| (grey levels)\n\n"
              "| video | shift (of the width) | push-pull | frequency-selective | patch | patch s |\n|---|---|---|---|---|---|\n");
  for (const TruthRow& t : truth)
    std::printf("| %s | %+.2f | %.2f | %.2f | %.2f | %.1f |\n", t.video.c_str(), t.shift, t.push_pull, t.fsr, t.patch, t.patch_s);
}
