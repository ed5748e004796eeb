// Helpers shared by reenact's tests: where the real test data is, temporary folders, running
// external commands (ffmpeg/ffprobe make fixtures and references), image comparison.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

namespace reenact::test {

// ../shared/data, or $REENACT_TEST_DATA. A missing file fails the calling test (never skips).
std::filesystem::path data_dir();
std::string data_file(const std::string& relative);

// The opencv-doc sample video (installed by scripts/setup.sh).
std::string vtest_avi();

// A fresh folder under the system temp dir, removed with everything in it on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Runs a shell command line, capturing stdout and stderr separately.
CommandResult run_command(const std::string& command);
// Runs ffmpeg with the given arguments (quiet, overwrite); throws std::runtime_error if ffmpeg fails,
// which ends the calling test as failed (an assertion would end only this helper).
void ffmpeg(const std::string& args);
// ffprobe -of json with the given arguments on a file.
nlohmann::json ffprobe(const std::string& args, const std::string& file);

// Quotes a path for the shell.
std::string shell_quote(const std::string& s);

// PSNR in dB between two same-sized 8-bit images (inf when identical).
double psnr(const cv::Mat& a, const cv::Mat& b);

// Parses a rational "30000/1001" into {num, den}.
std::pair<int64_t, int64_t> parse_rational(const std::string& text);

// The part files a writer left in `dir` (names ending ".part": io/file_lock.h unique_part_path and
// the video writer's "<out>.part"), to check that an atomic write left none behind.
std::vector<std::string> part_files(const std::filesystem::path& dir);

}  // namespace reenact::test
