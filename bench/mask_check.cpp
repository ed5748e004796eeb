// How good are the person masks the appearance stage can use? BlazePose's segmentation (the
// tracker's, thresholded at 0.5) and RVM's alpha matte (pose/matting.h, at 0.5), each scored against
// an independent reference made from the video itself: on a still camera the per-pixel median of
// the frames is the empty scene wherever people keep moving, and a pixel that differs from it by
// more than a threshold belongs to someone. Scored only inside the tracked person's box (the
// landmarks' box × 1.2), only on frames where that box lies inside the picture. Printed per method:
// IoU and boundary F-measure (boundary pixels within 2 px) vs the reference, the masks' flicker
// (pixels changing between consecutive frames ÷ mask area), and milliseconds per frame.
// The reference is wrong where the person's colours match the background (holes) and where they
// cast a shadow (extra pixels): both masks are judged by the same imperfect reference, so read the
// difference between them, and look at the PNG it writes (frame | reference | BlazePose | RVM).
//   mask_check VIDEO [--threshold 30] [--every 4] [--png OUT.png]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/video/video_reader.h"
#include "pose/matting.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"

using namespace reenact;

namespace {

constexpr int kMaxSide = 640;  // every mask is compared at this size (the dataset keeps masks so)

struct Score {
  double iou = 0, boundary_f = 0, flicker = 0, ms = 0;
  int n = 0, flicker_n = 0;
};

cv::Mat boundary(const cv::Mat& m) {
  cv::Mat eroded;
  cv::erode(m, eroded, cv::Mat());
  return m - eroded;
}

// Boundary F-measure: precision and recall of boundary pixels matched within `tol` px.
double boundary_f(const cv::Mat& got, const cv::Mat& ref, int tol) {
  const cv::Mat bg = boundary(got), br = boundary(ref);
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * tol + 1, 2 * tol + 1});
  cv::Mat dg, dr;
  cv::dilate(bg, dg, k);
  cv::dilate(br, dr, k);
  const double ng = cv::countNonZero(bg), nr = cv::countNonZero(br);
  if (ng == 0 || nr == 0) return 0;
  const double precision = cv::countNonZero(bg & dr) / ng, recall = cv::countNonZero(br & dg) / nr;
  return precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0;
}

void add(Score& s, const cv::Mat& got, const cv::Mat& ref, const cv::Mat& roi) {
  const cv::Mat g = got & roi, r = ref & roi;
  const double inter = cv::countNonZero(g & r), uni = cv::countNonZero(g | r);
  s.iou += uni > 0 ? inter / uni : 0;
  s.boundary_f += boundary_f(g, r, 2);
  ++s.n;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: mask_check VIDEO [--threshold 30] [--every 4] [--png OUT.png]\n");
    return 2;
  }
  const std::string video = argv[1];
  int threshold = 30, every = 4;
  std::string png;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--threshold") threshold = std::stoi(argv[i + 1]);
    else if (a == "--every") every = std::stoi(argv[i + 1]);
    else if (a == "--png") png = argv[i + 1];
  }
  const std::string dir = pose::default_models_dir();
  auto models = pose::PoseModels::load(dir, pose::LandmarkModelKind::kFull);
  auto rvm = std::make_shared<const pose::GraphModel>(pose::load_pose_model(dir, "rvm"));
  pose::TrackerOptions topt;
  pose::PoseTracker tracker(topt, models);
  pose::VideoMatting matting(rvm);

  io::VideoReader reader(video);
  const double scale = std::min(1.0, double(kMaxSide) / std::max(reader.frame_width(), reader.frame_height()));
  struct Item {
    cv::Mat small, blaze, rvm;
    cv::Rect box;  // empty: no usable person
  };
  std::vector<Item> items;
  double blaze_ms = 0, rvm_ms = 0;
  io::Frame frame;
  using Clock = std::chrono::steady_clock;
  while (reader.read(frame)) {
    Item it;
    cv::resize(frame.bgr, it.small, cv::Size(), scale, scale, cv::INTER_AREA);
    auto t0 = Clock::now();
    const pose::FramePose p = tracker.process(frame);  // the pose and its mask, at the frame's size
    auto t1 = Clock::now();
    it.rvm = matting.next(it.small);
    auto t2 = Clock::now();
    blaze_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    rvm_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    cv::threshold(it.rvm, it.rvm, 127, 255, cv::THRESH_BINARY);
    if (p.found && !p.mask.empty()) {
      cv::resize(p.mask, it.blaze, it.small.size(), 0, 0, cv::INTER_AREA);
      cv::threshold(it.blaze, it.blaze, 127, 255, cv::THRESH_BINARY);
      float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
      for (const auto& l : p.landmarks.body) {
        const float lx = l.image_px.x(), ly = l.image_px.y();
        x0 = std::min(x0, lx), y0 = std::min(y0, ly), x1 = std::max(x1, lx), y1 = std::max(y1, ly);
      }
      const float cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, w = (x1 - x0) * 1.2f, h = (y1 - y0) * 1.2f;
      const cv::Rect box(int((cx - w / 2) * scale), int((cy - h / 2) * scale), int(w * scale), int(h * scale));
      if ((box & cv::Rect(0, 0, it.small.cols, it.small.rows)) == box && box.area() > 0) it.box = box;
    }
    items.push_back(std::move(it));
  }
  if (items.size() < 20) {
    std::fprintf(stderr, "%s: too few frames (%zu)\n", video.c_str(), items.size());
    return 1;
  }
  // The empty scene: per-pixel median over every `every`-th frame.
  const int rows = items[0].small.rows, cols = items[0].small.cols;
  cv::Mat plate(rows, cols, CV_8UC3);
  std::vector<uint8_t> v;
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      for (int c = 0; c < 3; ++c) {
        v.clear();
        for (size_t i = 0; i < items.size(); i += every) v.push_back(items[i].small.at<cv::Vec3b>(y, x)[c]);
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        plate.at<cv::Vec3b>(y, x)[c] = v[v.size() / 2];
      }
  Score blaze, matte;
  cv::Mat prev_b, prev_r, grid;
  int shown = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    Item& it = items[i];
    if (it.box.area() == 0) {
      prev_b.release(), prev_r.release();
      continue;
    }
    cv::Mat diff, ref;
    cv::absdiff(it.small, plate, diff);
    std::vector<cv::Mat> ch;
    cv::split(diff, ch);
    ref = cv::max(cv::max(ch[0], ch[1]), ch[2]) > threshold;
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5});
    cv::morphologyEx(ref, ref, cv::MORPH_OPEN, k);
    cv::morphologyEx(ref, ref, cv::MORPH_CLOSE, k);
    cv::Mat roi = cv::Mat::zeros(rows, cols, CV_8U);
    roi(it.box).setTo(255);
    add(blaze, it.blaze, ref, roi);
    add(matte, it.rvm, ref, roi);
    if (!prev_b.empty()) {
      const double ab = std::max(1, cv::countNonZero(it.blaze & roi)), ar = std::max(1, cv::countNonZero(it.rvm & roi));
      blaze.flicker += cv::countNonZero((it.blaze ^ prev_b) & roi) / ab, ++blaze.flicker_n;
      matte.flicker += cv::countNonZero((it.rvm ^ prev_r) & roi) / ar, ++matte.flicker_n;
    }
    prev_b = it.blaze, prev_r = it.rvm;
    if (!png.empty() && shown < 4 && i % 50 == 0) {  // a few rows: frame | reference | BlazePose | RVM
      auto crop = [&](const cv::Mat& m) {  // the box, letterboxed into 120 x 200 on grey
        cv::Mat c = m(it.box).clone();
        if (c.channels() == 1) cv::cvtColor(c, c, cv::COLOR_GRAY2BGR);
        const double f = std::min(120.0 / c.cols, 200.0 / c.rows);
        cv::resize(c, c, {std::max(1, int(c.cols * f)), std::max(1, int(c.rows * f))}, 0, 0, cv::INTER_AREA);
        cv::Mat panel(200, 120, CV_8UC3, cv::Scalar(128, 128, 128));
        c.copyTo(panel(cv::Rect((120 - c.cols) / 2, (200 - c.rows) / 2, c.cols, c.rows)));
        return panel;
      };
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{crop(it.small), crop(ref), crop(it.blaze), crop(it.rvm)}, row);
      grid.push_back(row), ++shown;
    }
  }
  if (!png.empty() && !grid.empty()) cv::imwrite(png, grid);
  const double n = double(items.size());
  std::printf("%s: %zu frames, %d scored (person box inside the picture), reference threshold %d\n\n", video.c_str(),
              items.size(), blaze.n, threshold);
  std::printf("| mask | IoU | boundary F (2 px) | flicker | ms per frame |\n|---|---|---|---|---|\n");
  std::printf("| BlazePose segmentation (with the pose) | %.3f | %.3f | %.3f | %.0f (pose and mask) |\n",
              blaze.iou / std::max(1, blaze.n), blaze.boundary_f / std::max(1, blaze.n),
              blaze.flicker / std::max(1, blaze.flicker_n), blaze_ms / n);
  std::printf("| RVM alpha > 0.5 | %.3f | %.3f | %.3f | %.0f (matte only) |\n", matte.iou / std::max(1, matte.n),
              matte.boundary_f / std::max(1, matte.n), matte.flicker / std::max(1, matte.flicker_n), rvm_ms / n);
  return 0;
}
