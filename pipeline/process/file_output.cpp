#include "pipeline/process/file_output.h"

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "io/atomic_file.h"
#include "io/core/error.h"

namespace reenact::pipeline {
namespace fs = std::filesystem;
namespace {

// Every write and the close checked (an ofstream flushes at close, silently): a full disk is an
// error naming the file, never a truncated file renamed into place.
void write_bytes(const char* data, size_t size, const fs::path& path) {
  io::write_file_atomically(path.string(), std::string(data, size));
}

}  // namespace

void write_png(const cv::Mat& bgr, const fs::path& path) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", bgr, png)) throw Error(ErrorCode::kOutput, "cannot encode '" + path.string() + "'");
  write_bytes(reinterpret_cast<const char*>(png.data()), png.size(), path);
}

void write_text_file(const std::string& text, const fs::path& path) { write_bytes(text.data(), text.size(), path); }

void check_not_an_input(const std::string& out, const std::vector<std::string>& inputs) {
  if (out.empty()) return;
  std::error_code ec;
  for (const std::string& in : inputs) {
    if (in.empty()) continue;
    const bool same = fs::exists(out, ec) ? fs::equivalent(out, in, ec)
                                          : fs::weakly_canonical(out, ec) == fs::weakly_canonical(in, ec);
    if (same)
      throw Error(ErrorCode::kUsage, "-o '" + out + "' is the input '" + in + "'; writing it would destroy the input — "
                                     "choose another output file");
  }
}

}  // namespace reenact::pipeline
