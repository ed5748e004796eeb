// VideoReader: decodes the video stream of any file FFmpeg reads (mp4, mov, avi, mkv, webm; h264,
// hevc, vp9, mpeg4, mjpeg, msmpeg4, ...) into BGR frames with timestamps.
//
// In: a file path. Out: VideoInfo (from the headers) and Frames in presentation order.
// Handles rotation (display matrix of phone videos), odd sizes and variable frame rate, so callers
// do not. Errors: Error(kInput) naming the file (missing, empty, not a video, no video stream).
//
//   io::VideoReader reader("clip.mp4");
//   for (io::Frame f; reader.read(f);) use(f.bgr, f.pts_s);
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "io/video/frame.h"
#include "io/video/video_info.h"

namespace reenact::io {

struct ReaderOptions {
  bool apply_rotation = true;  // rotate frames upright as a player would (portrait phone videos)
  int decoder_threads = 0;     // libav decoder threads; 0 = libav chooses (all cores)
};

// What a read to the end found wrong with the file: fewer frames than its header announces (a
// truncated or damaged file ends early), corrupt packets skipped, a read error that ended it.
struct ReadIntegrity {
  int64_t frames_expected = 0;  // the header's count (0: it states none)
  int64_t frames_decoded = 0;   // frames read() returned (meaningful after reading to the end, no seek)
  int corrupt_packets = 0;
  double first_corrupt_s = -1;  // stream time of the first corrupt packet (-1: none)
  bool read_error = false;      // the demuxer failed before the end of the file
  bool reached_end = false;     // read() returned false at least once
  // Decoded < 97 % of the announced frames (minus 2: containers round), at the end of the stream.
  bool truncated() const;
  bool damaged() const { return truncated() || corrupt_packets > 0 || read_error; }
  std::string describe() const;  // "ends at frame 148 of the 412 its header announces; 3 corrupt packets..."
};

class VideoReader {
 public:
  explicit VideoReader(const std::string& path, const ReaderOptions& options = {});
  ~VideoReader();
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;

  const VideoInfo& info() const;
  // Frame size as read() returns it (display size when rotation is applied).
  int frame_width() const;
  int frame_height() const;

  // Decodes the next frame into `frame` (reusing its buffer when nobody else holds it).
  // Returns false at the end of the stream. Corrupt packets are skipped with a warning.
  bool read(Frame& frame);

  // Positions the reader so that the next read() returns the first frame at or after the time
  // (seconds from the stream start) or frame index. Seeks to the previous keyframe and decodes
  // forward, so it is exact. After a seek, Frame::index is derived from the timestamp
  // (round(pts_s * fps)): exact for constant-frame-rate video, approximate for variable rate.
  void seek_time(double t_s);
  void seek_frame(int64_t index);

  // Number of frames read() has returned since opening.
  int64_t frames_read() const;
  // What was wrong with the file so far (complete once read() has returned false). At the end of
  // a truncated stream read() also logs one warning saying so.
  ReadIntegrity integrity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads only the headers (fast). Same errors as VideoReader.
VideoInfo probe_video(const std::string& path);

}  // namespace reenact::io
