#include "pipeline/render/loss_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace reenact::pipeline {
namespace {

const cv::Scalar kColours[] = {{180, 90, 20}, {30, 120, 240}, {60, 160, 60}};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, std::fabs(v) >= 1e4 || (std::fabs(v) < 1e-2 && v != 0) ? "%.2e" : "%.3f", v);
  return buf;
}

void draw_panel(cv::Mat& img, const PlotPanel& p, cv::Rect box) {
  const int left = 70, right = 12, top = 26, bottom = 30;
  const cv::Rect plot(box.x + left, box.y + top, box.width - left - right, box.height - top - bottom);
  cv::rectangle(img, plot, {200, 200, 200});
  cv::putText(img, p.title, {box.x + left, box.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {30, 30, 30}, 1, cv::LINE_AA);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  size_t n = 0;
  for (const PlotSeries& s : p.series) {
    n = std::max(n, s.values.size());
    for (double v : s.values)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (!std::isfinite(lo)) return;
  if (hi - lo < 1e-12) hi = lo + 1e-12 + std::fabs(lo) * 0.01;
  cv::putText(img, number(hi), {box.x + 2, plot.y + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {60, 60, 60}, 1, cv::LINE_AA);
  cv::putText(img, number(lo), {box.x + 2, plot.y + plot.height}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {60, 60, 60}, 1,
              cv::LINE_AA);
  cv::putText(img, p.x_unit + " " + std::to_string(p.x_step) + ".." + std::to_string(n * p.x_step), {plot.x, plot.y + plot.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.38,
              {60, 60, 60}, 1, cv::LINE_AA);
  for (size_t k = 0; k < p.series.size(); ++k) {
    const PlotSeries& s = p.series[k];
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.values.size(); ++i) {
      if (!std::isfinite(s.values[i])) continue;
      const double fx = n > 1 ? static_cast<double>(i) / (n - 1) : 0.5;
      const double fy = (s.values[i] - lo) / (hi - lo);
      pts.emplace_back(plot.x + static_cast<int>(fx * plot.width), plot.y + plot.height - static_cast<int>(fy * plot.height));
    }
    const cv::Scalar colour = kColours[k % 3];
    if (pts.size() > 1) cv::polylines(img, pts, false, colour, k == 0 ? 2 : 1, cv::LINE_AA);
    for (const cv::Point& q : pts) cv::circle(img, q, 2, colour, cv::FILLED, cv::LINE_AA);
    cv::putText(img, s.name, {plot.x + plot.width - 150, plot.y + 16 + 16 * static_cast<int>(k)}, cv::FONT_HERSHEY_SIMPLEX,
                0.42, colour, 1, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat draw_loss_plot(const std::vector<PlotPanel>& panels, int panel_width, int panel_height) {
  const int cols = panels.size() > 1 ? 2 : 1;
  const int rows = static_cast<int>((panels.size() + cols - 1) / cols);
  cv::Mat img(std::max(1, rows) * panel_height, cols * panel_width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < panels.size(); ++i)
    draw_panel(img, panels[i], {static_cast<int>(i % cols) * panel_width, static_cast<int>(i / cols) * panel_height,
                                panel_width, panel_height});
  return img;
}

}  // namespace reenact::pipeline
