#include "pipeline/file_output.h"

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "io/error.h"

namespace reenact::pipeline {
namespace fs = std::filesystem;
namespace {

void write_bytes(const char* data, size_t size, const fs::path& path) {
  const fs::path part = path.string() + ".part";
  {
    std::ofstream out(part, std::ios::binary);
    out.write(data, static_cast<std::streamsize>(size));
    if (!out) {
      std::error_code ec;
      fs::remove(part, ec);
      throw Error(ErrorCode::kOutput, "cannot write '" + path.string() + "' (disk full or not writable?)");
    }
  }
  std::error_code ec;
  fs::rename(part, path, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot rename '" + part.string() + "': " + ec.message());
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
