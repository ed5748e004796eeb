#include "io/video/detail/av_util.h"

extern "C" {
#include <libavutil/display.h>
}

#include <spdlog/spdlog.h>

#include <cmath>
#include <mutex>
#include <filesystem>
#include <system_error>

#include "io/atomic_file.h"

namespace reenact::io::detail {

void OutputFormatDeleter::operator()(AVFormatContext* c) const {
  if (c->pb && !(c->oformat->flags & AVFMT_NOFILE)) avio_closep(&c->pb);
  avformat_free_context(c);
}

FramePtr make_frame() {
  FramePtr f(av_frame_alloc());
  if (!f) throw Error(ErrorCode::kInternal, "out of memory allocating a video frame");
  return f;
}

PacketPtr make_packet() {
  PacketPtr p(av_packet_alloc());
  if (!p) throw Error(ErrorCode::kInternal, "out of memory allocating a packet");
  return p;
}

std::string av_error_string(int code) {
  char why[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, why, sizeof why);
  return why;
}

int check_av(int ret, const char* doing, const std::string& path, ErrorCode code) {
  if (ret >= 0) return ret;
  const std::string room = code == ErrorCode::kOutput ? io::out_of_space(path) : "";
  throw Error(code, std::string(doing) + " '" + path + "': " + av_error_string(ret) + (room.empty() ? "" : "; " + room));
}

InputFormatPtr open_input(const std::string& path) {
  namespace fs = std::filesystem;
  route_libav_logs();
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw Error(ErrorCode::kInput, "cannot open video '" + path + "': no such file; check the path");
  if (fs::is_directory(path, ec))
    throw Error(ErrorCode::kInput, "cannot open video '" + path + "': it is a directory, not a file");
  if (fs::is_regular_file(path, ec) && fs::file_size(path, ec) == 0)
    throw Error(ErrorCode::kInput, "cannot open video '" + path + "': the file is empty (0 bytes)");

  AVFormatContext* raw = nullptr;  // libav frees it itself if opening fails
  int ret = avformat_open_input(&raw, path.c_str(), nullptr, nullptr);
  if (ret == AVERROR_INVALIDDATA)
    throw Error(ErrorCode::kInput, "cannot open video '" + path +
                                       "': not a video container FFmpeg recognises (corrupt or not a video file)");
  check_av(ret, "cannot open video", path);
  InputFormatPtr format(raw);  // owned from here on, whatever throws next
  check_av(avformat_find_stream_info(format.get(), nullptr), "no readable streams in", path);
  return format;
}

namespace {

void libav_log_callback(void* avcl, int level, const char* fmt, va_list args) {
  if (level > AV_LOG_VERBOSE) return;
  const auto spd = level <= AV_LOG_INFO ? spdlog::level::debug : spdlog::level::trace;
  if (!spdlog::should_log(spd)) return;
  char line[1024];
  int print_prefix = 1;
  av_log_format_line2(avcl, level, fmt, args, line, sizeof line, &print_prefix);
  std::string text(line);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (!text.empty()) spdlog::log(spd, "libav: {}", text);
}

}  // namespace

void route_libav_logs() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(libav_log_callback); });
}

int stream_rotation_deg(const AVStream* stream) {
  const uint8_t* matrix = av_stream_get_side_data(stream, AV_PKT_DATA_DISPLAYMATRIX, nullptr);
  if (!matrix) return 0;
  // av_display_rotation_get is counter-clockwise; players rotate clockwise by its negation.
  double ccw = av_display_rotation_get(reinterpret_cast<const int32_t*>(matrix));
  if (std::isnan(ccw)) return 0;
  int cw = static_cast<int>(std::lround(-ccw)) % 360;
  if (cw < 0) cw += 360;
  return static_cast<int>(std::lround(cw / 90.0)) * 90 % 360;  // only right angles are applied
}

}  // namespace reenact::io::detail
