#include "io/video/video_reader.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <opencv2/core.hpp>

#include "io/video/detail/av_util.h"

namespace reenact::io {
namespace {

using namespace detail;

// Index of the video stream to decode; cover art ("attached pictures") does not count.
int find_video_stream(AVFormatContext* format, const std::string& path) {
  int index = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (index >= 0 && !(format->streams[index]->disposition & AV_DISPOSITION_ATTACHED_PIC)) return index;
  bool has_audio = av_find_best_stream(format, AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0) >= 0;
  throw Error(ErrorCode::kInput, "'" + path + "' has no video stream" +
                                     (has_audio ? " (it holds audio only)" : "") +
                                     "; give a video file");
}

// Packets of the stream, by demuxing the whole file (containers such as mkv/webm store no count).
int64_t count_packets(const std::string& path, int stream_index) {
  InputFormatPtr format = open_input(path);
  PacketPtr packet = make_packet();
  int64_t count = 0;
  while (av_read_frame(format.get(), packet.get()) >= 0) {
    if (packet->stream_index == stream_index) ++count;
    av_packet_unref(packet.get());
  }
  return count;
}

// A 35 mm-equivalent focal length from metadata, 0 if none: the first key naming "focal_length"
// and "35mm" (any case) whose value is a number in (1, 2000) mm.
double metadata_focal_35mm(const AVDictionary* metadata) {
  const AVDictionaryEntry* e = nullptr;
  while ((e = av_dict_get(metadata, "", e, AV_DICT_IGNORE_SUFFIX))) {
    std::string key = e->key;
    for (char& ch : key) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (key.find("focal_length") == std::string::npos || key.find("35mm") == std::string::npos) continue;
    char* end = nullptr;
    const double mm = std::strtod(e->value, &end);
    if (end != e->value && std::isfinite(mm) && mm > 1 && mm < 2000) return mm;
  }
  return 0.0;
}

VideoInfo make_info(const std::string& path, AVFormatContext* format, int stream_index) {
  const AVStream* stream = format->streams[stream_index];
  const AVCodecParameters* par = stream->codecpar;
  VideoInfo info;
  info.path = path;
  info.container = format->iformat->name;
  info.codec = avcodec_get_name(par->codec_id);
  const char* pix = av_get_pix_fmt_name(static_cast<AVPixelFormat>(par->format));
  info.pixel_format = pix ? pix : "unknown";
  info.width = par->width;
  info.height = par->height;
  AVRational fps = av_guess_frame_rate(format, const_cast<AVStream*>(stream), nullptr);
  if (fps.num <= 0 || fps.den <= 0) fps = stream->avg_frame_rate;
  if (fps.num <= 0 || fps.den <= 0)
    throw Error(ErrorCode::kInput, "'" + path + "': the video stream states no frame rate (corrupt or a still image)");
  info.fps = {fps.num, fps.den};
  if (stream->duration != AV_NOPTS_VALUE)
    info.duration_s = stream->duration * av_q2d(stream->time_base);
  else if (format->duration != AV_NOPTS_VALUE)
    info.duration_s = static_cast<double>(format->duration) / AV_TIME_BASE;
  info.frame_count = stream->nb_frames > 0 ? stream->nb_frames : count_packets(path, stream_index);
  info.rotation_deg = stream_rotation_deg(stream);
  info.bit_rate = par->bit_rate;
  info.focal_length_35mm = metadata_focal_35mm(format->metadata);
  if (info.focal_length_35mm <= 0) info.focal_length_35mm = metadata_focal_35mm(stream->metadata);
  int audio = av_find_best_stream(format, AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
  if (audio >= 0) {
    info.has_audio = true;
    info.audio_codec = avcodec_get_name(format->streams[audio]->codecpar->codec_id);
  }
  if (info.width <= 0 || info.height <= 0)
    throw Error(ErrorCode::kInput, "'" + path + "': the video stream has no picture size (corrupt header)");
  return info;
}

}  // namespace

struct VideoReader::Impl {
  std::string path;
  ReaderOptions options;
  InputFormatPtr format;
  CodecContextPtr decoder;
  SwsPtr sws;
  FramePtr decoded = make_frame();
  PacketPtr packet = make_packet();
  VideoInfo info;
  int stream_index = -1;
  AVRational time_base{1, 1};
  int64_t start_pts = 0;       // stream start in time_base units
  int64_t next_index = 0;      // Frame::index of the next frame
  int64_t frames_read = 0;
  int64_t skip_before_pts = AV_NOPTS_VALUE;  // after a seek: drop frames before this pts
  bool demux_done = false;     // av_read_frame hit the end; decoder being drained
  bool flushed = false;        // decoder fully drained
  int corrupt_packets = 0;
  double first_corrupt_s = -1;
  bool read_error = false, reached_end = false, seeked = false, end_reported = false;
  cv::Mat scratch, scratch_view;

  int64_t last_packet_pts = AV_NOPTS_VALUE;  // of the packet fed last: where a decode error is

  void note_corrupt() {
    if (corrupt_packets++ == 0 && last_packet_pts != AV_NOPTS_VALUE)
      first_corrupt_s = static_cast<double>(last_packet_pts - start_pts) * av_q2d(time_base);
  }  // aligned conversion buffer (see convert)

  void open_decoder() {
    const AVCodecParameters* par = format->streams[stream_index]->codecpar;
    const AVCodec* codec = avcodec_find_decoder(par->codec_id);
    if (!codec)
      throw Error(ErrorCode::kInput, "'" + path + "': no decoder for codec '" +
                                         avcodec_get_name(par->codec_id) + "' in this FFmpeg build");
    decoder.reset(avcodec_alloc_context3(codec));
    if (!decoder) throw Error(ErrorCode::kInternal, "out of memory allocating a decoder");
    check_av(avcodec_parameters_to_context(decoder.get(), par), "cannot read codec parameters of", path);
    decoder->thread_count = options.decoder_threads;
    decoder->thread_type = FF_THREAD_FRAME | FF_THREAD_SLICE;
    decoder->pkt_timebase = time_base;
    check_av(avcodec_open2(decoder.get(), codec, nullptr), "cannot open the video decoder for", path);
  }

  // Next decoded AVFrame into `decoded`; false at the end.
  bool decode_next() {
    while (true) {
      int ret = avcodec_receive_frame(decoder.get(), decoded.get());
      if (ret >= 0) return true;
      if (ret == AVERROR_EOF) {
        flushed = true;
        return false;
      }
      if (ret != AVERROR(EAGAIN)) {  // a broken frame: skip it as players do
        note_corrupt();
        continue;
      }
      if (demux_done) return false;  // cannot happen after a null packet, but never spin
      feed_packet();
    }
  }

  void feed_packet() {
    while (true) {
      int ret = av_read_frame(format.get(), packet.get());
      if (ret < 0) {
        if (ret != AVERROR_EOF) {
          read_error = true;
          spdlog::warn("'{}': read error ({}), treating it as the end of the video", path, av_error_string(ret));
        }
        demux_done = true;
        avcodec_send_packet(decoder.get(), nullptr);  // drain the frames the decoder still holds
        return;
      }
      if (packet->stream_index != stream_index) {
        av_packet_unref(packet.get());
        continue;
      }
      last_packet_pts = packet->pts != AV_NOPTS_VALUE ? packet->pts : packet->dts;
      ret = avcodec_send_packet(decoder.get(), packet.get());
      av_packet_unref(packet.get());
      if (ret < 0 && ret != AVERROR(EAGAIN)) {
        note_corrupt();
        if (corrupt_packets == 1)
          spdlog::warn("'{}': corrupt packet skipped ({})", path, av_error_string(ret));
        continue;
      }
      return;
    }
  }

  int64_t frame_pts(const AVFrame* f) const {
    return f->best_effort_timestamp != AV_NOPTS_VALUE ? f->best_effort_timestamp : f->pts;
  }

  void convert(Frame& out) {
    const int w = decoded->width, h = decoded->height;
    sws.reset(sws_getCachedContext(sws.release(), w, h, static_cast<AVPixelFormat>(decoded->format), w, h,
                                   AV_PIX_FMT_BGR24, SWS_BILINEAR, nullptr, nullptr, nullptr));
    if (!sws) throw Error(ErrorCode::kInput, "'" + path + "': cannot convert pixel format to BGR");
    // The stream's own colour matrix and range (HD video is usually BT.709); swscale would
    // otherwise assume BT.601 and shift the hues.
    if (decoded->colorspace != AVCOL_SPC_UNSPECIFIED && decoded->colorspace != AVCOL_SPC_RGB) {
      const int* coefficients = sws_getCoefficients(decoded->colorspace);
      sws_setColorspaceDetails(sws.get(), coefficients, decoded->color_range == AVCOL_RANGE_JPEG,
                               sws_getCoefficients(SWS_CS_DEFAULT), 1, 0, 1 << 16, 1 << 16);
    }
    // Reuse the caller's buffer unless someone else still holds it.
    if (out.bgr.u && out.bgr.u->refcount > 1) out.bgr.release();
    const bool rotate = options.apply_rotation && info.rotation_deg != 0;
    // swscale's SIMD converters write wrong pixels past the last multiple of 16 when the row
    // stride is not 64-byte aligned (measured: widths 322 and 1080): convert into an aligned
    // buffer then, and copy into the caller's continuous frame.
    const size_t row_bytes = static_cast<size_t>(w) * 3;
    const bool aligned = row_bytes % 64 == 0;
    cv::Mat* target = &out.bgr;
    if (rotate || !aligned) {
      const int padded_cols = static_cast<int>((row_bytes + 63) / 64 * 64 / 3) + 1;
      scratch.create(h, padded_cols, CV_8UC3);
      scratch_view = cv::Mat(h, w, CV_8UC3, scratch.data, (row_bytes + 63) / 64 * 64);
      target = &scratch_view;
    } else {
      out.bgr.create(h, w, CV_8UC3);
    }
    uint8_t* dst[4] = {target->data, nullptr, nullptr, nullptr};
    int dst_stride[4] = {static_cast<int>(target->step), 0, 0, 0};
    sws_scale(sws.get(), decoded->data, decoded->linesize, 0, h, dst, dst_stride);
    if (rotate) {
      static const cv::RotateFlags kFlags[] = {cv::ROTATE_90_CLOCKWISE, cv::ROTATE_180,
                                               cv::ROTATE_90_COUNTERCLOCKWISE};
      cv::rotate(scratch_view, out.bgr, kFlags[info.rotation_deg / 90 - 1]);
    } else if (target == &scratch_view) {
      out.bgr.create(h, w, CV_8UC3);
      scratch_view.copyTo(out.bgr);
    }
  }
};

VideoReader::VideoReader(const std::string& path, const ReaderOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.options = options;
  d.format = open_input(path);
  d.stream_index = find_video_stream(d.format.get(), path);
  const AVStream* stream = d.format->streams[d.stream_index];
  d.time_base = stream->time_base;
  d.start_pts = stream->start_time != AV_NOPTS_VALUE ? stream->start_time : 0;
  d.info = make_info(path, d.format.get(), d.stream_index);
  d.open_decoder();
}

VideoReader::~VideoReader() {
  if (impl_ && impl_->corrupt_packets > 1)
    spdlog::warn("'{}': {} corrupt packets were skipped", impl_->path, impl_->corrupt_packets);
}
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;

const VideoInfo& VideoReader::info() const { return impl_->info; }
int VideoReader::frame_width() const {
  return impl_->options.apply_rotation ? impl_->info.display_width() : impl_->info.width;
}
int VideoReader::frame_height() const {
  return impl_->options.apply_rotation ? impl_->info.display_height() : impl_->info.height;
}
int64_t VideoReader::frames_read() const { return impl_->frames_read; }

bool ReadIntegrity::truncated() const {
  return reached_end && frames_expected > 0 && frames_decoded < 0.97 * static_cast<double>(frames_expected) - 2;
}

std::string ReadIntegrity::describe() const {
  std::string s;
  auto add = [&](const std::string& part) { s += (s.empty() ? "" : "; ") + part; };
  if (truncated())
    add(fmt::format("it ends at frame {} of the {} its header announces (truncated or damaged?)", frames_decoded,
                    frames_expected));
  if (corrupt_packets > 0)
    add(fmt::format("{} corrupt packet{} skipped{}", corrupt_packets, corrupt_packets == 1 ? "" : "s",
                    first_corrupt_s >= 0 ? fmt::format(", the first at {:.2f} s", first_corrupt_s) : ""));
  if (read_error) add("a read error ended it early");
  return s.empty() ? "intact" : s;
}

ReadIntegrity VideoReader::integrity() const {
  const Impl& d = *impl_;
  ReadIntegrity r;
  r.frames_expected = d.info.frame_count;
  r.frames_decoded = d.frames_read;
  r.corrupt_packets = d.corrupt_packets;
  r.first_corrupt_s = d.first_corrupt_s;
  r.read_error = d.read_error;
  r.reached_end = d.reached_end && !d.seeked;  // after a seek the count says nothing
  return r;
}

bool VideoReader::read(Frame& frame) {
  Impl& d = *impl_;
  while (true) {
    if (d.flushed || !d.decode_next()) {
      d.reached_end = true;
      if (!d.end_reported) {
        d.end_reported = true;
        const ReadIntegrity r = integrity();
        if (r.truncated()) spdlog::warn("'{}': {}", d.path, r.describe());
      }
      return false;
    }
    const int64_t pts = d.frame_pts(d.decoded.get());
    // After a seek, a frame without a timestamp cannot be placed: drop it rather than guess.
    if (d.skip_before_pts != AV_NOPTS_VALUE && (pts == AV_NOPTS_VALUE || pts < d.skip_before_pts)) {
      av_frame_unref(d.decoded.get());
      continue;
    }
    const bool after_seek = d.skip_before_pts != AV_NOPTS_VALUE;
    d.skip_before_pts = AV_NOPTS_VALUE;
    d.convert(frame);
    frame.pts_s = pts == AV_NOPTS_VALUE ? d.next_index / d.info.fps.value()
                                        : (pts - d.start_pts) * av_q2d(d.time_base);
    if (after_seek) d.next_index = std::llround(frame.pts_s * d.info.fps.value());
    frame.index = d.next_index++;
    ++d.frames_read;
    av_frame_unref(d.decoded.get());
    return true;
  }
}

void VideoReader::seek_time(double t_s) {
  Impl& d = *impl_;
  d.seeked = true;
  if (t_s < 0) throw Error(ErrorCode::kUsage, "seek to " + std::to_string(t_s) + " s: time must be >= 0");
  // A tenth of a frame of tolerance, so that t = k / fps lands on frame k despite timestamps
  // rounded to the stream's time base.
  const double slack_s = d.info.fps.value() > 0 ? 0.1 / d.info.fps.value() : 0.0;
  const int64_t target = d.start_pts + static_cast<int64_t>(std::ceil((t_s - slack_s) / av_q2d(d.time_base)));
  check_av(av_seek_frame(d.format.get(), d.stream_index, std::max(target, d.start_pts), AVSEEK_FLAG_BACKWARD),
           "cannot seek in", d.path);
  avcodec_flush_buffers(d.decoder.get());
  d.skip_before_pts = target;
  d.demux_done = false;
  d.flushed = false;
}

void VideoReader::seek_frame(int64_t index) {
  if (index < 0) throw Error(ErrorCode::kUsage, "seek to frame " + std::to_string(index) + ": index must be >= 0");
  seek_time(static_cast<double>(index) / impl_->info.fps.value());
}

VideoInfo probe_video(const std::string& path) {
  InputFormatPtr format = open_input(path);
  int stream_index = find_video_stream(format.get(), path);
  return make_info(path, format.get(), stream_index);
}

}  // namespace reenact::io
