#include "io/video/video_info.h"

#include <fmt/format.h>

namespace reenact::io {

std::string describe(const VideoInfo& info) {
  std::string out;
  out += fmt::format("file          {}\n", info.path);
  out += fmt::format("container     {}\n", info.container);
  out += fmt::format("codec         {} ({})\n", info.codec, info.pixel_format);
  out += fmt::format("size          {}x{}", info.width, info.height);
  if (info.rotation_deg != 0)
    out += fmt::format(" (rotated {} deg: displayed {}x{})", info.rotation_deg, info.display_width(),
                       info.display_height());
  out += "\n";
  out += fmt::format("fps           {} ({:.3f})\n", info.fps.str(), info.fps.value());
  out += fmt::format("duration      {:.3f} s\n", info.duration_s);
  out += fmt::format("frames        {}\n", info.frame_count);
  if (info.bit_rate > 0) out += fmt::format("bit rate      {} kb/s\n", info.bit_rate / 1000);
  out += fmt::format("audio         {}\n", info.has_audio ? info.audio_codec : "none");
  if (info.focal_length_35mm > 0)
    out += fmt::format("lens          {:.1f} mm (35 mm equivalent, from the metadata): {:.0f} px\n", info.focal_length_35mm,
                       info.metadata_focal_px());
  return out;
}

}  // namespace reenact::io
