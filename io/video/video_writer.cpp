#include "io/video/video_writer.h"

extern "C" {
#include <libavutil/opt.h>
}

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <opencv2/core.hpp>

#include "io/video/detail/av_util.h"

namespace reenact::io {
namespace {

using namespace detail;
namespace fs = std::filesystem;

const std::array<const char*, 10> kPresets = {"ultrafast", "superfast", "veryfast", "faster", "fast",
                                              "medium",    "slow",      "slower",   "veryslow", "placebo"};

// The output folder must exist and be writable before any encoding work starts.
void check_output_path(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': folder '" + parent.string() +
                                        "' does not exist; create it first");
  if (fs::is_directory(path, ec))
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': it is a directory; give a file name");
}

}  // namespace

void WriterOptions::validate() const {
  if (fps.num <= 0 || fps.den <= 0)
    throw Error(ErrorCode::kConfig, "video.fps = " + fps.str() + ": must be a positive rational");
  if (crf < 0 || crf > 51)
    throw Error(ErrorCode::kConfig, "video.crf = " + std::to_string(crf) + ": must be in 0..51");
  if (std::find(kPresets.begin(), kPresets.end(), preset) == kPresets.end())
    throw Error(ErrorCode::kConfig, "video.preset = '" + preset + "': must be one of ultrafast, superfast, "
                                    "veryfast, faster, fast, medium, slow, slower, veryslow, placebo");
  if (encoder_threads < 0)
    throw Error(ErrorCode::kConfig, "video.encoder_threads = " + std::to_string(encoder_threads) + ": must be >= 0");
}

struct VideoWriter::Impl {
  std::string path, part_path;
  WriterOptions options;
  int width = 0, height = 0;          // of the frames write() takes
  int coded_width = 0, coded_height = 0;  // rounded up to even
  OutputFormatPtr format;
  CodecContextPtr encoder;
  SwsPtr sws;
  FramePtr yuv = make_frame();
  PacketPtr packet = make_packet();
  AVStream* video_stream = nullptr;
  int64_t frames = 0;
  bool finished = false;
  cv::Mat padded;
  bool part_created = false;  // avio_open made the part file: remove it unless finished
  // Audio copied from another file.
  InputFormatPtr audio_input;
  int audio_in_index = -1;
  AVStream* audio_stream = nullptr;
  PacketPtr audio_packet = make_packet();
  bool audio_pending = false;  // audio_packet holds a packet not yet written
  // Source time (microseconds) that becomes 0 in the output: the start of the source's video when
  // it has one, so audio keeps its offset to the picture, else the start of its audio.
  int64_t audio_origin_us = 0;
  bool audio_done = true;

  // Whatever ends the writer early (a constructor that throws, move-assignment, destruction
  // without close()) leaves nothing behind.
  ~Impl() {
    if (finished || !part_created) return;
    format.reset();  // closes the part file before it is removed
    std::error_code ec;
    fs::remove(part_path, ec);
  }

  void open_audio_source() {
    audio_input = open_input(options.audio_from);
    audio_in_index = av_find_best_stream(audio_input.get(), AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
    if (audio_in_index < 0)
      throw Error(ErrorCode::kInput, "cannot copy audio from '" + options.audio_from + "': it has no audio stream");
    const AVCodecParameters* par = audio_input->streams[audio_in_index]->codecpar;
    if (avformat_query_codec(format->oformat, par->codec_id, FF_COMPLIANCE_NORMAL) != 1)
      throw Error(ErrorCode::kInput, std::string("cannot copy audio from '") + options.audio_from + "': codec '" +
                                         avcodec_get_name(par->codec_id) + "' cannot be stored in " +
                                         format->oformat->name + "; re-encode it first (ffmpeg -i IN -c:a aac OUT)");
    audio_stream = avformat_new_stream(format.get(), nullptr);
    if (!audio_stream) throw Error(ErrorCode::kInternal, "out of memory adding an audio stream");
    check_av(avcodec_parameters_copy(audio_stream->codecpar, par), "cannot copy audio parameters from",
             options.audio_from);
    audio_stream->codecpar->codec_tag = 0;  // let the muxer pick its own tag
    audio_stream->time_base = audio_input->streams[audio_in_index]->time_base;
    const int video = av_find_best_stream(audio_input.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
    const AVStream* origin = audio_input->streams[video >= 0 ? video : audio_in_index];
    audio_origin_us = origin->start_time == AV_NOPTS_VALUE ? 0
                                                           : av_rescale_q(origin->start_time, origin->time_base, AVRational{1, AV_TIME_BASE});
    audio_done = false;
  }

  void open_encoder() {
    const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
    if (!codec) throw Error(ErrorCode::kOutput, "this FFmpeg build has no libx264 encoder");
    encoder.reset(avcodec_alloc_context3(codec));
    if (!encoder) throw Error(ErrorCode::kInternal, "out of memory allocating the encoder");
    const AVRational fps{static_cast<int>(options.fps.num), static_cast<int>(options.fps.den)};
    encoder->width = coded_width;
    encoder->height = coded_height;
    encoder->pix_fmt = AV_PIX_FMT_YUV420P;
    encoder->time_base = av_inv_q(fps);  // one tick per frame: pts = frame number
    encoder->framerate = fps;
    encoder->sample_aspect_ratio = {1, 1};
    encoder->thread_count = options.encoder_threads;
    if (format->oformat->flags & AVFMT_GLOBALHEADER) encoder->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    // swscale converts BGR with the BT.601 matrix into limited range: say so, or players guess
    // BT.709 for HD sizes and shift the hues.
    encoder->colorspace = AVCOL_SPC_SMPTE170M;
    encoder->color_range = AVCOL_RANGE_MPEG;
    av_opt_set(encoder->priv_data, "preset", options.preset.c_str(), 0);
    av_opt_set_double(encoder->priv_data, "crf", options.crf, 0);
    check_av(avcodec_open2(encoder.get(), codec, nullptr), "cannot open the H.264 encoder for", path,
             ErrorCode::kOutput);
    video_stream = avformat_new_stream(format.get(), nullptr);
    if (!video_stream) throw Error(ErrorCode::kInternal, "out of memory adding a video stream");
    check_av(avcodec_parameters_from_context(video_stream->codecpar, encoder.get()),
             "cannot set the video stream parameters of", path, ErrorCode::kOutput);
    video_stream->time_base = encoder->time_base;
    video_stream->avg_frame_rate = fps;
    video_stream->r_frame_rate = fps;

    yuv->format = AV_PIX_FMT_YUV420P;
    yuv->width = coded_width;
    yuv->height = coded_height;
    check_av(av_frame_get_buffer(yuv.get(), 0), "cannot allocate a frame for", path, ErrorCode::kOutput);
    sws.reset(sws_getContext(coded_width, coded_height, AV_PIX_FMT_BGR24, coded_width, coded_height,
                             AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr, nullptr));
    if (!sws) throw Error(ErrorCode::kInternal, "cannot create the BGR -> YUV converter");
  }

  double video_time_s(const AVPacket* p) const {
    return p->pts == AV_NOPTS_VALUE ? 0.0 : p->pts * av_q2d(video_stream->time_base);
  }

  // Copies audio packets that start before `until_s` (seconds from the start), keeping the file
  // interleaved; audio starts where the source's audio started.
  void pump_audio(double until_s) {
    if (audio_done) return;
    const AVStream* in = audio_input->streams[audio_in_index];
    const int64_t start = av_rescale_q(audio_origin_us, AVRational{1, AV_TIME_BASE}, in->time_base);
    while (true) {
      if (!audio_pending) {
        int ret = av_read_frame(audio_input.get(), audio_packet.get());
        if (ret < 0) {
          audio_done = true;
          return;
        }
        if (audio_packet->stream_index != audio_in_index) {
          av_packet_unref(audio_packet.get());
          continue;
        }
        audio_pending = true;
      }
      const int64_t pts = audio_packet->pts != AV_NOPTS_VALUE ? audio_packet->pts : audio_packet->dts;
      if (pts == AV_NOPTS_VALUE || pts < start) {  // no time, or before the video starts: not heard
        av_packet_unref(audio_packet.get());
        audio_pending = false;
        continue;
      }
      if ((pts - start) * av_q2d(in->time_base) >= until_s) return;
      if (audio_packet->pts != AV_NOPTS_VALUE) audio_packet->pts -= start;
      if (audio_packet->dts != AV_NOPTS_VALUE) audio_packet->dts -= start;
      av_packet_rescale_ts(audio_packet.get(), in->time_base, audio_stream->time_base);
      audio_packet->stream_index = audio_stream->index;
      audio_packet->pos = -1;
      audio_pending = false;
      check_av(av_interleaved_write_frame(format.get(), audio_packet.get()), "cannot write audio to", part_path,
               ErrorCode::kOutput);
    }
  }

  // Sends a frame (nullptr = flush) and writes every packet the encoder gives back.
  void encode(AVFrame* frame) {
    int ret = avcodec_send_frame(encoder.get(), frame);
    check_av(ret, "H.264 encoding failed for", path, ErrorCode::kOutput);
    while (true) {
      ret = avcodec_receive_packet(encoder.get(), packet.get());
      if (ret == AVERROR(EAGAIN) || ret == AVERROR_EOF) return;
      check_av(ret, "H.264 encoding failed for", path, ErrorCode::kOutput);
      packet->stream_index = video_stream->index;
      packet->duration = 1;  // one frame in the encoder time base; without it mp4 loses the last frame
      av_packet_rescale_ts(packet.get(), encoder->time_base, video_stream->time_base);
      pump_audio(video_time_s(packet.get()));
      check_av(av_interleaved_write_frame(format.get(), packet.get()), "cannot write video to", part_path,
               ErrorCode::kOutput);
    }
  }
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, const WriterOptions& options)
    : impl_(std::make_unique<Impl>()) {
  route_libav_logs();
  options.validate();
  if (width <= 0 || height <= 0)
    throw Error(ErrorCode::kConfig, "cannot write '" + path + "': frame size " + std::to_string(width) + "x" +
                                        std::to_string(height) + " must be positive");
  check_output_path(path);
  Impl& d = *impl_;
  d.path = path;
  d.part_path = path + ".part";
  d.options = options;
  d.width = width;
  d.height = height;
  d.coded_width = (width + 1) & ~1;
  d.coded_height = (height + 1) & ~1;
  const AVOutputFormat* oformat = av_guess_format(nullptr, path.c_str(), nullptr);
  const std::string name = oformat ? oformat->name : "";
  if (name != "mp4" && name != "mov" && name != "matroska")
    throw Error(ErrorCode::kUsage, "cannot write '" + path + "': the name must end in .mp4, .mov or .mkv");
  AVFormatContext* raw = nullptr;
  check_av(avformat_alloc_output_context2(&raw, oformat, nullptr, d.part_path.c_str()), "cannot create", path,
           ErrorCode::kOutput);
  d.format.reset(raw);
  d.open_encoder();
  if (!options.audio_from.empty()) d.open_audio_source();
  check_av(avio_open(&d.format->pb, d.part_path.c_str(), AVIO_FLAG_WRITE), "cannot write", d.part_path,
           ErrorCode::kOutput);
  d.part_created = true;
  check_av(avformat_write_header(d.format.get(), nullptr), "cannot write the header of", d.part_path,
           ErrorCode::kOutput);
}

VideoWriter::~VideoWriter() = default;  // Impl removes an unfinished part file

VideoWriter::VideoWriter(VideoWriter&&) noexcept = default;
VideoWriter& VideoWriter::operator=(VideoWriter&&) noexcept = default;

void VideoWriter::write(const cv::Mat& bgr) {
  Impl& d = *impl_;
  if (d.finished) throw Error(ErrorCode::kInternal, "write() after close() on '" + d.path + "'");
  if (bgr.type() != CV_8UC3 || bgr.cols != d.width || bgr.rows != d.height)
    throw Error(ErrorCode::kInternal, "frame for '" + d.path + "' is " + std::to_string(bgr.cols) + "x" +
                                          std::to_string(bgr.rows) + " type " + std::to_string(bgr.type()) +
                                          ", expected " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                                          " CV_8UC3");
  const cv::Mat* src = &bgr;
  if (d.coded_width != d.width || d.coded_height != d.height || !bgr.isContinuous()) {
    cv::copyMakeBorder(bgr, d.padded, 0, d.coded_height - d.height, 0, d.coded_width - d.width, cv::BORDER_REPLICATE);
    src = &d.padded;
  }
  check_av(av_frame_make_writable(d.yuv.get()), "cannot prepare a frame for", d.path, ErrorCode::kOutput);
  const uint8_t* in[4] = {src->data, nullptr, nullptr, nullptr};
  const int in_stride[4] = {static_cast<int>(src->step), 0, 0, 0};
  sws_scale(d.sws.get(), in, in_stride, 0, d.coded_height, d.yuv->data, d.yuv->linesize);
  d.yuv->pts = d.frames++;
  d.encode(d.yuv.get());
}

void VideoWriter::close() {
  Impl& d = *impl_;
  if (d.finished) return;
  d.encode(nullptr);
  d.pump_audio(static_cast<double>(d.frames) / d.options.fps.value());
  check_av(av_write_trailer(d.format.get()), "cannot finish", d.part_path, ErrorCode::kOutput);
  check_av(avio_closep(&d.format->pb), "cannot close", d.part_path, ErrorCode::kOutput);
  std::error_code ec;
  fs::rename(d.part_path, d.path, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot rename '" + d.part_path + "' to '" + d.path + "': " + ec.message());
  d.finished = true;
  if (d.frames == 0) spdlog::warn("'{}' was written with no frames", d.path);
}

int64_t VideoWriter::frames_written() const { return impl_->frames; }
const std::string& VideoWriter::path() const { return impl_->path; }

}  // namespace reenact::io
