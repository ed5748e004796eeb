#include "pipeline/process/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace reenact::pipeline {
namespace {

std::string clock_text(double seconds) {
  const auto s = static_cast<int64_t>(std::max(0.0, std::round(seconds)));
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

}  // namespace

bool progress_wanted(bool quiet) { return !quiet && isatty(STDOUT_FILENO) && isatty(STDERR_FILENO); }

std::string format_progress(const std::string& label, int64_t done, int64_t total, double elapsed_s,
                            const std::string& unit, int width) {
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  if (total <= 0)  // unknown length: count, rate and elapsed time only
    return fmt::format("{}  {}  {:.1f} {}  {}", label, done, rate, unit, clock_text(elapsed_s));
  const double fraction = std::clamp(static_cast<double>(done) / static_cast<double>(total), 0.0, 1.0);
  const int filled = static_cast<int>(fraction * width);
  std::string bar(filled, '#');
  bar.append(width - filled, '.');
  std::string eta = rate > 0 ? clock_text(static_cast<double>(total - done) / rate) : "?";
  return fmt::format("{}  [{}] {:3.0f}%  {}/{}  {:.1f} {}  ETA {}", label, bar, fraction * 100.0, done, total, rate,
                     unit, eta);
}

ProgressBar::ProgressBar(std::string label, int64_t total, bool enabled)
    : label_(std::move(label)), total_(total), enabled_(enabled),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(int64_t done) {
  done_ = done;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  draw();
}

void ProgressBar::draw() {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string line = format_progress(label_, done_, total_, elapsed);
  if (!note_.empty()) line += "  " + note_;
  std::fprintf(stderr, "\r%s\x1b[K", line.c_str());  // \x1b[K clears what a longer line left
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  draw();
  std::fputc('\n', stderr);
}

}  // namespace reenact::pipeline
