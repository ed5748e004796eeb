// Training curves as a PNG: one panel per named quantity (loss, reconstruction, KL, ...), each
// with its own y range and one or two series (train solid, held-out dashed), epochs on x.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace reenact::pipeline {

struct PlotSeries {
  std::string name;
  std::vector<double> values;  // one per epoch; non-finite values are skipped
};
struct PlotPanel {
  std::string title;
  std::vector<PlotSeries> series;  // first drawn solid, second dashed-style in another colour
  std::string x_unit = "epoch";    // what one point is: value k stands for x_unit k · x_step
  int x_step = 1;
};

cv::Mat draw_loss_plot(const std::vector<PlotPanel>& panels, int panel_width = 420, int panel_height = 260);

}  // namespace reenact::pipeline
