// An independent check of the camera roll that `reenact pose` finds: the scene's own straight
// lines. On a frame of the video, long near-vertical and near-horizontal edges (Canny + probabilistic
// Hough) give the camera's roll as their median tilt (walls, door frames, windows, the floor's edge
// are vertical or level in the world; pitch makes verticals converge symmetrically, which the median
// over the picture cancels). Printed next to the roll of each pose track given (camera_up_from_camera).
//   up_check VIDEO FRAME TRACK.npz...
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/npz.h"
#include "io/video/video_reader.h"

using namespace reenact;

namespace {

double weighted_median(std::vector<std::pair<double, double>> v) {  // (value, weight)
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  double total = 0, acc = 0;
  for (const auto& p : v) total += p.second;
  for (const auto& p : v)
    if ((acc += p.second) >= total / 2) return p.first;
  return v.back().first;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: up_check VIDEO FRAME [TRACK.npz...]\n");
    return 2;
  }
  io::VideoReader reader(argv[1]);
  const int64_t at = std::stoll(argv[2]);
  io::Frame frame;
  while (reader.read(frame) && frame.index < at) {}
  cv::Mat grey, edges;
  cv::cvtColor(frame.bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Canny(grey, edges, 50, 150);
  std::vector<cv::Vec4i> lines;
  const double min_length = 0.08 * frame.bgr.rows;
  cv::HoughLinesP(edges, lines, 1, CV_PI / 720, 40, min_length, 3);
  std::vector<std::pair<double, double>> vertical, horizontal;
  for (const cv::Vec4i& l : lines) {
    const double dx = l[2] - l[0], dy = l[3] - l[1], length = std::hypot(dx, dy);
    const double a = std::atan2(dy, dx) * 180 / M_PI;  // image y down
    const double h = std::remainder(a, 180.0);           // near 0 for level lines
    const double v = std::remainder(a - 90.0, 180.0);    // near 0 for vertical lines
    if (std::abs(h) < 15) horizontal.push_back({h, length});
    if (std::abs(v) < 15) vertical.push_back({v, length});
  }
  std::printf("| source | roll (deg) | lines |\n|---|---|---|\n");
  std::printf("| scene verticals (frame %lld) | %.1f | %zu |\n", static_cast<long long>(frame.index), weighted_median(vertical), vertical.size());
  std::printf("| scene horizontals (frame %lld) | %.1f | %zu |\n", static_cast<long long>(frame.index), weighted_median(horizontal), horizontal.size());
  for (int i = 3; i < argc; ++i) {
    const io::NpzArchive npz = io::NpzArchive::read(argv[i]);
    const std::vector<double> r = npz.get("camera_up_from_camera").to_doubles();
    // Up in camera axes (x right, y down) = the second row of up_from_camera; a vertical scene line
    // near the centre runs along it in the picture: its tilt in the lines' convention.
    const double ux = r[3], uy = r[4];
    const double roll = std::remainder(std::atan2(uy, ux) * 180 / M_PI - 90.0, 180.0);
    const std::string source = npz.has("camera_up_source") ? npz.get("camera_up_source").to_strings().at(0) : "trunk";
    std::printf("| %s (up: %s) | %.1f | |\n", argv[i], source.c_str(), roll);
  }
  return 0;
}
