// Whole-file outputs written atomically (house rule 7): to `<path>.part`, then renamed, so an
// interrupted run never leaves a truncated file. Error(kOutput) naming the file.
#pragma once

#include <filesystem>
#include <string>

#include <opencv2/core/mat.hpp>

namespace reenact::pipeline {

void write_png(const cv::Mat& bgr, const std::filesystem::path& path);
void write_text_file(const std::string& text, const std::filesystem::path& path);

}  // namespace reenact::pipeline
