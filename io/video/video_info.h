// What a video file is: container, codec, size, exact frame rate, duration, frame count, rotation.
// Filled by VideoReader from the container and stream headers (no decoding, except counting
// packets when the container has no frame count).
#pragma once

#include <cstdint>
#include <cmath>
#include <string>

namespace reenact::io {

// An exact rational number, e.g. 30000/1001 fps. den > 0.
struct Rational {
  int64_t num = 0;
  int64_t den = 1;
  double value() const { return den == 0 ? 0.0 : static_cast<double>(num) / static_cast<double>(den); }
  std::string str() const { return std::to_string(num) + "/" + std::to_string(den); }
  bool operator==(const Rational& o) const { return num * o.den == o.num * den; }
  bool operator!=(const Rational& o) const { return !(*this == o); }
};

struct VideoInfo {
  std::string path;
  std::string container;     // libavformat's short name(s), e.g. "mov,mp4,m4a,3gp,3g2,mj2"
  std::string codec;         // decoder name of the video stream, e.g. "h264"
  std::string pixel_format;  // e.g. "yuv420p"
  int width = 0;             // coded picture size in pixels, before rotation
  int height = 0;
  Rational fps;              // libav's best guess of the frame rate (r_frame_rate / avg_frame_rate)
  double duration_s = 0.0;   // of the video stream (container duration if the stream has none)
  int64_t frame_count = 0;   // from the container header, or by counting packets when it has none
  int rotation_deg = 0;      // clockwise rotation a player applies for display: 0, 90, 180, 270
  bool has_audio = false;
  std::string audio_codec;   // empty when has_audio is false
  int64_t bit_rate = 0;      // bits per second of the video stream, 0 if unknown
  // Lens: the 35 mm-equivalent focal length in mm where the container's metadata has one (a key
  // with "focal_length" and "35mm" in its name, as phone cameras write), 0 if none.
  double focal_length_35mm = 0.0;

  // That focal length in pixels of the displayed frame (35 mm equivalence is by the diagonal, 43.27 mm); 0 if none.
  double metadata_focal_px() const {
    return focal_length_35mm > 0 ? focal_length_35mm * std::hypot(display_width(), display_height()) / 43.267 : 0.0;
  }

  // Size of the frames as displayed, i.e. after rotation.
  int display_width() const { return rotation_deg % 180 == 0 ? width : height; }
  int display_height() const { return rotation_deg % 180 == 0 ? height : width; }
};

// Pretty, multi-line summary for `reenact info`.
std::string describe(const VideoInfo& info);

}  // namespace reenact::io
