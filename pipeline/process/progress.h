// ProgressBar: one line on stderr for long work ("pose  [#####.....]  45%  123/456  30.1 fps  ETA 0:04").
// Drawn only when enabled (see progress_wanted); redraws at most ~10 times a second so it costs
// nothing on hot loops. Libraries report progress through callbacks; only the binary draws.
//
//   ProgressBar bar("frames", total, progress_wanted(quiet));
//   for (...) bar.update(++done);
//   bar.finish();
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>

namespace reenact::pipeline {

// True when a bar is useful: not --quiet, and both stdout and stderr are terminals (a bar in a
// log file or in front of piped --json output is noise).
bool progress_wanted(bool quiet);

// The bar's text for `done` of `total` units (total <= 0: unknown) after `elapsed_s` seconds,
// `width` characters of bar. Pure, for tests.
std::string format_progress(const std::string& label, int64_t done, int64_t total, double elapsed_s,
                            const std::string& unit = "fps", int width = 30);

class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, bool enabled);
  ~ProgressBar();  // finishes the line if finish() was not called
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(int64_t done);
  void set_total(int64_t total) { total_ = total; }
  void set_note(std::string note) { note_ = std::move(note); }  // shown after the bar (e.g. a loss)
  void finish();  // final redraw and newline

 private:
  void draw();
  std::string label_, note_;
  int64_t total_;
  int64_t done_ = 0;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace reenact::pipeline
