// Every way an input or output can be wrong gives Error with the right code and a message that
// names the file and the problem; nothing crashes and no partial output is left behind.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "io/video/video_writer.h"
#include "tests/support/test_support.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;
using test::ffmpeg;
using test::shell_quote;
using test::TempDir;

// Runs fn, expects Error with `code` whose message contains every one of `parts`.
template <typename Fn>
void expect_error(Fn fn, ErrorCode code, std::initializer_list<std::string> parts) {
  try {
    fn();
    FAIL() << "no error thrown";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(BadInput, MissingFileIsInputErrorNamingFile) {
  expect_error([] { VideoReader r("/nonexistent/clip.mp4"); }, ErrorCode::kInput,
               {"/nonexistent/clip.mp4", "no such file"});
}

TEST(BadInput, EmptyFileIsInputErrorNamingFile) {
  TempDir tmp;
  write_text(tmp.file("empty.mp4"), "");
  expect_error([&] { VideoReader r(tmp.file("empty.mp4")); }, ErrorCode::kInput, {"empty.mp4", "empty"});
}

TEST(BadInput, DirectoryIsInputError) {
  TempDir tmp;
  expect_error([&] { probe_video(tmp.path().string()); }, ErrorCode::kInput, {"directory"});
}

TEST(BadInput, TextFileNamedMp4IsInputErrorNotAVideo) {
  TempDir tmp;
  write_text(tmp.file("notes.mp4"), "these are my notes, not a video\n");
  expect_error([&] { VideoReader r(tmp.file("notes.mp4")); }, ErrorCode::kInput, {"notes.mp4", "not a video"});
}

TEST(BadInput, TruncatedMp4IsInputError) {
  // An mp4 as encoders write it keeps its index (moov) at the end: cut in half, it has none.
  TempDir tmp;
  const std::string full = tmp.file("full.mp4"), half = tmp.file("half.mp4");
  ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -t 4 -c:v libx264 -pix_fmt yuv420p " + shell_quote(full));
  fs::copy_file(full, half);
  fs::resize_file(half, fs::file_size(full) / 2);
  expect_error([&] { VideoReader r(half); }, ErrorCode::kInput, {"half.mp4"});
}

TEST(BadInput, TruncatedFaststartMp4DecodesWhatIsThere) {
  // With the index in front (-movflags faststart), the header promises frames the file lacks:
  // the reader returns the frames present and stops, without crashing.
  TempDir tmp;
  const std::string full = tmp.file("full.mp4"), half = tmp.file("half.mp4");
  ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -t 4 -c:v libx264 -pix_fmt yuv420p -movflags +faststart " +
         shell_quote(full));
  fs::copy_file(full, half);
  fs::resize_file(half, fs::file_size(full) / 2);
  VideoReader reader(half);
  EXPECT_EQ(reader.info().frame_count, 100);
  Frame frame;
  int64_t n = 0;
  while (reader.read(frame)) ++n;
  EXPECT_GT(n, 10);
  EXPECT_LT(n, 100);
}

TEST(BadInput, AudioOnlyFileIsInputErrorSayingSo) {
  TempDir tmp;
  const std::string audio = tmp.file("song.m4a");
  ffmpeg("-f lavfi -i sine=frequency=440:duration=1 -c:a aac " + shell_quote(audio));
  expect_error([&] { VideoReader r(audio); }, ErrorCode::kInput, {"song.m4a", "no video stream", "audio only"});
}

TEST(BadOutput, MissingFolderIsOutputErrorNamingFolder) {
  expect_error([] { VideoWriter w("/nonexistent/dir/out.mp4", 64, 64); }, ErrorCode::kOutput,
               {"/nonexistent/dir", "does not exist"});
}

TEST(BadOutput, UnwritableFolderIsOutputErrorNamingFile) {
  TempDir tmp;
  // Root ignores permission bits, so as root use a folder no one can create files in.
  std::string dir = tmp.file("locked");
  if (geteuid() == 0) {
    dir = "/proc/self";
  } else {
    fs::create_directory(dir);
    fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec);
  }
  const std::string out = dir + "/out.mp4";
  expect_error([&] { VideoWriter w(out, 64, 64); }, ErrorCode::kOutput, {out});
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".part"));
}

TEST(BadOutput, BadOptionsAreConfigErrorsNamingTheField) {
  TempDir tmp;
  WriterOptions o;
  o.crf = 60;
  expect_error([&] { VideoWriter w(tmp.file("a.mp4"), 64, 64, o); }, ErrorCode::kConfig, {"crf", "60"});
  o = {};
  o.preset = "fastest";
  expect_error([&] { VideoWriter w(tmp.file("a.mp4"), 64, 64, o); }, ErrorCode::kConfig, {"preset", "fastest"});
  o = {};
  o.fps = {0, 1};
  expect_error([&] { VideoWriter w(tmp.file("a.mp4"), 64, 64, o); }, ErrorCode::kConfig, {"fps"});
  expect_error([&] { VideoWriter w(tmp.file("a.avi"), 64, 64); }, ErrorCode::kUsage, {"a.avi", ".mp4"});
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

TEST(BadOutput, AudioSourceWithoutAudioIsInputError) {
  TempDir tmp;
  WriterOptions o;
  o.audio_from = test::vtest_avi();
  expect_error([&] { VideoWriter w(tmp.file("a.mp4"), 64, 64, o); }, ErrorCode::kInput, {"vtest.avi", "no audio"});
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

TEST(BadOutput, WrongFrameSizeIsRejected) {
  TempDir tmp;
  VideoWriter w(tmp.file("a.mp4"), 64, 64);
  expect_error([&] { w.write(cv::Mat(32, 64, CV_8UC3)); }, ErrorCode::kInternal, {"64x32", "expected 64x64"});
}

TEST(BadOutput, WriterDestroyedBeforeCloseLeavesNothing) {
  TempDir tmp;
  {
    VideoWriter w(tmp.file("a.mp4"), 64, 64);
    for (int i = 0; i < 10; ++i) w.write(cv::Mat(64, 64, CV_8UC3, cv::Scalar(i * 20, 0, 0)));
    EXPECT_TRUE(fs::exists(tmp.file("a.mp4.part")));
    EXPECT_FALSE(fs::exists(tmp.file("a.mp4")));
  }
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

}  // namespace
}  // namespace reenact::io
