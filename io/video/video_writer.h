// VideoWriter: encodes BGR frames to H.264 (libx264, yuv420p) in mp4 (or mov/mkv by extension),
// at an exact frame rate, optionally copying the audio stream of another file (a re-enacted dance
// keeps its music; audio is cut at the end of the video).
//
// Frames go to "<path>.part" in the output folder; close() finishes the file and renames it, so a
// failure or a writer destroyed without close() never leaves a half-written output.
// Odd sizes are padded by one replicated row/column (yuv420p needs even sizes).
// Errors: Error(kOutput) naming the file (folder missing or not writable, encoder failure),
// Error(kConfig) for bad options, Error(kInput) for an unusable audio source.
//
//   io::WriterOptions options;
//   options.fps = {30000, 1001};
//   io::VideoWriter out("out.mp4", 1280, 720, options);
//   out.write(bgr); ...; out.close();
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "io/video/video_info.h"

namespace reenact::io {

struct WriterOptions {
  Rational fps{25, 1};          // exact output frame rate, e.g. {30000, 1001}
  int crf = 18;                 // x264 constant rate factor, 0 (lossless) .. 51; 18 ≈ visually lossless
  std::string preset = "medium";  // x264 speed/size trade-off: ultrafast .. veryslow (x264's default)
  std::string audio_from;       // copy the audio stream of this file; empty = no audio
  int encoder_threads = 0;      // libx264 threads; 0 = x264 chooses (all cores)
  void validate() const;        // Error(kConfig) naming the field and value
};

class VideoWriter {
 public:
  // width, height: size of the BGR frames that write() takes.
  VideoWriter(const std::string& path, int width, int height, const WriterOptions& options = {});
  ~VideoWriter();  // without close(): the part file is removed and nothing is left behind
  VideoWriter(VideoWriter&&) noexcept;
  VideoWriter& operator=(VideoWriter&&) noexcept;

  // bgr: CV_8UC3, width x height as given to the constructor.
  void write(const cv::Mat& bgr);
  // Flushes the encoder, writes the rest of the audio, finishes the file and renames it into place.
  void close();

  int64_t frames_written() const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reenact::io
