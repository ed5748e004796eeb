// Owned libav handles and libav error conversion, for io/*.cpp only (includes libav headers).
#pragma once

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/frame.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

#include <memory>
#include <string>

#include "io/core/error.h"

namespace reenact::io::detail {

// Input contexts are closed, output contexts are freed (their file closed first): two deleters.
struct InputFormatDeleter {
  void operator()(AVFormatContext* c) const { avformat_close_input(&c); }
};
struct OutputFormatDeleter {
  void operator()(AVFormatContext* c) const;
};
struct CodecContextDeleter {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameDeleter {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketDeleter {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct SwsDeleter {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};

using InputFormatPtr = std::unique_ptr<AVFormatContext, InputFormatDeleter>;
using OutputFormatPtr = std::unique_ptr<AVFormatContext, OutputFormatDeleter>;
using CodecContextPtr = std::unique_ptr<AVCodecContext, CodecContextDeleter>;
using FramePtr = std::unique_ptr<AVFrame, FrameDeleter>;
using PacketPtr = std::unique_ptr<AVPacket, PacketDeleter>;
using SwsPtr = std::unique_ptr<SwsContext, SwsDeleter>;

FramePtr make_frame();
PacketPtr make_packet();

// libav's message for an error code (av_err2str is a C-only macro).
std::string av_error_string(int code);

// Returns ret when >= 0, else throws Error(code): "<doing> '<path>': <libav's reason>".
int check_av(int ret, const char* doing, const std::string& path, ErrorCode code = ErrorCode::kInput);

// Opens an input file and reads its stream info. Checks first that the file exists, is a regular
// file and is not empty, so those cases get a plain message instead of libav's.
InputFormatPtr open_input(const std::string& path);

// Sends libav's own log lines to spdlog at debug level (trace for verbose ones), once per process:
// reenact reports problems itself, with the file name, so libav's lines are detail for -v.
void route_libav_logs();

// Clockwise display rotation of a stream from its display matrix, normalised to 0/90/180/270.
int stream_rotation_deg(const AVStream* stream);

}  // namespace reenact::io::detail
