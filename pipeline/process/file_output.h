// Whole-file outputs written atomically (house rule 7): to `<path>.part`, then renamed, so an
// interrupted run never leaves a truncated file. Error(kOutput) naming the file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace reenact::pipeline {

void write_png(const cv::Mat& bgr, const std::filesystem::path& path);
void write_text_file(const std::string& text, const std::filesystem::path& path);

// Error(kUsage) when the output `out` is one of the input files (the same file, whatever the
// path's spelling): writing it would destroy the input before, or while, it is read.
void check_not_an_input(const std::string& out, const std::vector<std::string>& inputs);

}  // namespace reenact::pipeline
