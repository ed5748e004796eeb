// One decoded video frame: BGR pixels (CV_8UC3, upright when the reader applies rotation), its
// presentation time in seconds from the start of the stream and its index in the video.
#pragma once

#include <cstdint>

#include <opencv2/core/mat.hpp>

namespace reenact::io {

struct Frame {
  cv::Mat bgr;          // CV_8UC3, display orientation when rotation is applied
  double pts_s = 0.0;   // presentation time, seconds from the stream's first timestamp
  int64_t index = 0;    // 0-based frame number (see VideoReader::seek for how it is counted)
};

}  // namespace reenact::io
