// VideoReader on real videos (../shared/data/videos, opencv-doc's vtest.avi) and on clips made by
// ffmpeg in every container/codec we promise; ffprobe and ffmpeg are the outside references.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/imgcodecs.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "tests/support/test_support.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;
using test::ffmpeg;
using test::ffprobe;
using test::shell_quote;
using test::TempDir;

std::vector<std::string> real_videos() {
  std::vector<std::string> files;
  const fs::path dir = test::data_dir() / "videos";
  if (fs::is_directory(dir))
    for (const auto& e : fs::recursive_directory_iterator(dir))
      if (e.is_regular_file() && (e.path().extension() == ".mp4" || e.path().extension() == ".avi"))
        files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  files.push_back("/usr/share/doc/opencv-doc/examples/data/vtest.avi");
  return files;
}

TEST(VideoReaderReal, DataFolderHoldsTheVideos) {
  // A missing data folder must fail loudly, not turn the parametrized tests into no-ops.
  EXPECT_GE(real_videos().size(), 8u) << "expected the 7 clips of " << test::data_dir() / "videos" << " + vtest.avi";
}

class RealVideo : public ::testing::TestWithParam<std::string> {};

TEST_P(RealVideo, MetadataEqualsFfprobe) {
  const std::string path = GetParam();
  ASSERT_TRUE(fs::exists(path)) << path;
  const VideoInfo info = probe_video(path);
  const auto probe = ffprobe("-select_streams v:0 -show_streams -show_format", path);
  const auto& s = probe["streams"][0];
  EXPECT_EQ(info.codec, s["codec_name"].get<std::string>());
  EXPECT_EQ(info.width, s["width"].get<int>());
  EXPECT_EQ(info.height, s["height"].get<int>());
  EXPECT_EQ(info.pixel_format, s["pix_fmt"].get<std::string>());
  EXPECT_EQ(info.container, probe["format"]["format_name"].get<std::string>());
  const auto [num, den] = test::parse_rational(s["r_frame_rate"].get<std::string>());
  EXPECT_EQ(info.fps, (Rational{num, den})) << info.fps.str() << " vs " << s["r_frame_rate"];
  const double duration = std::stod(s.value("duration", probe["format"]["duration"].get<std::string>()));
  EXPECT_NEAR(info.duration_s, duration, 1e-3);
  EXPECT_EQ(info.frame_count, std::stoll(s["nb_frames"].get<std::string>()));
  EXPECT_EQ(info.has_audio, !ffprobe("-select_streams a -show_streams", path)["streams"].empty());
}

TEST_P(RealVideo, DecodesExactlyTheFramesFfprobeCounts) {
  const std::string path = GetParam();
  ASSERT_TRUE(fs::exists(path)) << path;
  const auto probe = ffprobe("-select_streams v:0 -count_frames -show_entries stream=nb_read_frames", path);
  const int64_t expected = std::stoll(probe["streams"][0]["nb_read_frames"].get<std::string>());
  VideoReader reader(path);
  Frame frame;
  double last_pts = -1;
  int64_t n = 0;
  while (reader.read(frame)) {
    ASSERT_EQ(frame.bgr.type(), CV_8UC3);
    ASSERT_EQ(frame.bgr.cols, reader.frame_width());
    ASSERT_EQ(frame.bgr.rows, reader.frame_height());
    ASSERT_GT(frame.pts_s, last_pts) << "timestamps must increase, frame " << n;
    ASSERT_EQ(frame.index, n);
    last_pts = frame.pts_s;
    ++n;
  }
  EXPECT_EQ(n, expected);
  EXPECT_EQ(n, reader.info().frame_count);
  EXPECT_NEAR(last_pts, reader.info().duration_s - 1.0 / reader.info().fps.value(), 0.05);
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealVideo, ::testing::ValuesIn(real_videos()),
                         [](const auto& info) {
                           std::string name = fs::path(info.param).stem().string();
                           for (char& c : name) if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

// A container/codec pair made by ffmpeg from its test pattern.
struct Format {
  std::string name, ext, codec_args, expected_codec;
};

void PrintTo(const Format& f, std::ostream* os) { *os << f.name; }

class SyntheticFormat : public ::testing::TestWithParam<Format> {};

TEST_P(SyntheticFormat, MetadataFramesAndPixelsMatchFfmpeg) {
  const Format& f = GetParam();
  TempDir tmp;
  const std::string clip = tmp.file("clip." + f.ext);
  ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -t 2 " + f.codec_args + " " + shell_quote(clip));
  VideoReader reader(clip);
  EXPECT_EQ(reader.info().codec, f.expected_codec);
  EXPECT_EQ(reader.info().width, 320);
  EXPECT_EQ(reader.info().height, 240);
  EXPECT_EQ(reader.info().fps, (Rational{25, 1}));
  EXPECT_EQ(reader.info().frame_count, 50);
  // Frame 10 against ffmpeg's own decode of it to PNG (both go through swscale).
  ffmpeg("-i " + shell_quote(clip) + " -vf " + shell_quote("select=eq(n\\,10)") + " -frames:v 1 " + shell_quote(tmp.file("ref.png")));
  const cv::Mat ref = cv::imread(tmp.file("ref.png"));
  ASSERT_FALSE(ref.empty());
  Frame frame;
  int64_t n = 0;
  while (reader.read(frame)) {
    if (n == 10) {
      EXPECT_GT(test::psnr(frame.bgr, ref), 40.0) << "frame 10 differs from ffmpeg's decode";
    }
    ++n;
  }
  EXPECT_EQ(n, 50);
}

INSTANTIATE_TEST_SUITE_P(
    Containers, SyntheticFormat,
    ::testing::Values(Format{"mp4_h264", "mp4", "-c:v libx264 -pix_fmt yuv420p", "h264"},
                      Format{"webm_vp9", "webm", "-c:v libvpx-vp9 -deadline realtime -cpu-used 8", "vp9"},
                      Format{"avi_mpeg4", "avi", "-c:v mpeg4 -q:v 3", "mpeg4"},
                      Format{"mov_mjpeg", "mov", "-c:v mjpeg -q:v 3", "mjpeg"},
                      Format{"mkv_msmpeg4", "mkv", "-c:v msmpeg4 -q:v 3", "msmpeg4v3"},
                      Format{"mkv_hevc", "mkv", "-c:v libx265 -x265-params log-level=error", "hevc"}),
    [](const auto& info) { return info.param.name; });

TEST(VideoReader, OddSizeIsDecodedAtItsSize) {
  TempDir tmp;
  const std::string clip = tmp.file("odd.mkv");
  ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -t 1 -vf scale=321:241 -c:v ffv1 " + shell_quote(clip));
  VideoReader reader(clip);
  Frame frame;
  ASSERT_TRUE(reader.read(frame));
  EXPECT_EQ(frame.bgr.cols, 321);
  EXPECT_EQ(frame.bgr.rows, 241);
}

TEST(VideoReader, UnalignedWidthsMatchFfmpegDecode) {
  // Row sizes that are not multiples of 64 bytes (1080-wide portrait video is one) once came out
  // wrong past column 320; compare every pixel with ffmpeg's own decode.
  TempDir tmp;
  for (int width : {322, 324, 330, 1080}) {
    const std::string clip = tmp.file("w" + std::to_string(width) + ".mp4");
    const std::string png = tmp.file("w" + std::to_string(width) + ".png");
    ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -frames:v 1 -vf scale=" + std::to_string(width) +
           ":242 -c:v libx264 -pix_fmt yuv420p " + shell_quote(clip));
    ffmpeg("-i " + shell_quote(clip) + " " + shell_quote(png));
    VideoReader reader(clip);
    Frame frame;
    ASSERT_TRUE(reader.read(frame));
    EXPECT_TRUE(frame.bgr.isContinuous());
    EXPECT_GT(test::psnr(frame.bgr, cv::imread(png)), 50.0) << "width " << width;
  }
}

TEST(VideoReader, RotationFromDisplayMatrixIsReportedAndApplied) {
  TempDir tmp;
  const std::string plain = tmp.file("plain.mp4"), rotated = tmp.file("rotated.mp4");
  ffmpeg("-f lavfi -i testsrc2=size=320x240:rate=25 -t 1 -c:v libx264 -pix_fmt yuv420p " + shell_quote(plain));
  // A phone held upright stores landscape pixels plus a display matrix. FFmpeg 5.1 turns the tag
  // rotate=90 into a matrix of 90 deg counter-clockwise (ffprobe: rotation=90), i.e. 270 clockwise.
  ffmpeg("-i " + shell_quote(plain) + " -c copy -metadata:s:v:0 rotate=90 " + shell_quote(rotated));
  const auto side = ffprobe("-select_streams v:0 -show_entries stream_side_data=rotation", rotated);
  const int ccw = side["streams"][0]["side_data_list"][0]["rotation"].get<int>();
  const VideoInfo info = probe_video(rotated);
  EXPECT_EQ(info.rotation_deg, ((-ccw) % 360 + 360) % 360);
  EXPECT_EQ(info.rotation_deg, 270);
  EXPECT_EQ(info.display_width(), 240);
  EXPECT_EQ(info.display_height(), 320);

  VideoReader upright(rotated);
  ReaderOptions raw_options;
  raw_options.apply_rotation = false;
  VideoReader raw(rotated, raw_options);
  Frame a, b;
  ASSERT_TRUE(upright.read(a));
  ASSERT_TRUE(raw.read(b));
  EXPECT_EQ(a.bgr.size(), cv::Size(240, 320));
  EXPECT_EQ(b.bgr.size(), cv::Size(320, 240));
  cv::Mat expected;
  cv::rotate(b.bgr, expected, cv::ROTATE_90_COUNTERCLOCKWISE);
  EXPECT_EQ(cv::norm(a.bgr, expected, cv::NORM_INF), 0.0);
  // ffmpeg's own autorotation agrees on the direction.
  ffmpeg("-i " + shell_quote(rotated) + " -frames:v 1 " + shell_quote(tmp.file("auto.png")));
  EXPECT_GT(test::psnr(a.bgr, cv::imread(tmp.file("auto.png"))), 40.0);
}

// Phone cameras write the lens as a 35 mm-equivalent focal length (QuickTime key below); the pose
// stage uses it as the focal length. Other keys and non-numbers are ignored.
TEST(VideoReader, FocalLengthFromTheContainersMetadata) {
  TempDir tmp;
  const std::string tagged = tmp.file("tagged.mp4"), plain = tmp.file("plain.mp4"), junk = tmp.file("junk.mp4");
  const std::string src = "-f lavfi -i testsrc2=size=320x240:rate=10 -t 0.5 -c:v libx264 -pix_fmt yuv420p -movflags use_metadata_tags ";
  ffmpeg(src + "-metadata com.apple.quicktime.camera.focal_length.35mm_equivalent=26 " + shell_quote(tagged));
  ffmpeg(src + "-metadata comment=focal_length_35mm " + shell_quote(plain));
  ffmpeg(src + "-metadata camera.focal_length.35mm_equivalent=wide " + shell_quote(junk));
  const VideoInfo info = probe_video(tagged);
  EXPECT_DOUBLE_EQ(info.focal_length_35mm, 26.0);
  EXPECT_NEAR(info.metadata_focal_px(), 26.0 * 400 / 43.267, 1e-9);  // the 320x240 frame's diagonal is 400 px
  EXPECT_EQ(probe_video(plain).focal_length_35mm, 0.0);
  EXPECT_EQ(probe_video(plain).metadata_focal_px(), 0.0);
  EXPECT_EQ(probe_video(junk).focal_length_35mm, 0.0);
}

TEST(VideoReader, VariableFrameRateTimestampsEqualFfprobe) {
  TempDir tmp;
  const std::string clip = tmp.file("vfr.mkv");
  // 10 frames at 25 fps, then 10 at 10 fps.
  ffmpeg("-f lavfi -i testsrc2=size=160x120:rate=25 -frames:v 20 "
         "-vf \"setpts='if(lt(N,10),N*0.04,0.4+(N-10)*0.1)/TB'\" -fps_mode vfr -c:v libx264 -bf 0 " +
         shell_quote(clip));
  const auto probe = ffprobe("-select_streams v:0 -show_entries frame=best_effort_timestamp_time", clip);
  const auto& frames = probe["frames"];
  ASSERT_EQ(frames.size(), 20u);
  const double t0 = std::stod(frames[0]["best_effort_timestamp_time"].get<std::string>());
  VideoReader reader(clip);
  Frame frame;
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_TRUE(reader.read(frame)) << "frame " << i;
    const double t = std::stod(frames[i]["best_effort_timestamp_time"].get<std::string>()) - t0;
    EXPECT_NEAR(frame.pts_s, t, 1e-3) << "frame " << i;
  }
  EXPECT_FALSE(reader.read(frame));
  // The clip really is variable-rate: 25 fps at first, ~10 fps at the end.
  auto t = [&](size_t i) { return std::stod(frames[i]["best_effort_timestamp_time"].get<std::string>()); };
  EXPECT_NEAR(t(1) - t(0), 0.04, 1e-3);
  EXPECT_GE(t(19) - t(18), 0.08);
}

TEST(VideoReader, SeekToFrameAndTimeIsExact) {
  const std::string path = test::vtest_avi();
  std::vector<cv::Mat> sequential;
  {
    VideoReader reader(path);
    Frame f;
    while (static_cast<int>(sequential.size()) < 120 && reader.read(f)) sequential.push_back(f.bgr.clone());
  }
  ASSERT_EQ(sequential.size(), 120u);
  VideoReader reader(path);
  Frame f;
  for (int64_t target : {37, 5, 101, 0}) {  // forwards, backwards, past a keyframe, to the start
    reader.seek_frame(target);
    ASSERT_TRUE(reader.read(f));
    EXPECT_EQ(f.index, target);
    EXPECT_NEAR(f.pts_s, target / 10.0, 1e-6);
    EXPECT_EQ(cv::norm(f.bgr, sequential[target], cv::NORM_INF), 0.0) << "frame " << target;
  }
  reader.seek_time(4.25);  // between frames 42 and 43: the first at or after it is 43
  ASSERT_TRUE(reader.read(f));
  EXPECT_EQ(f.index, 43);
  EXPECT_EQ(cv::norm(f.bgr, sequential[43], cv::NORM_INF), 0.0);
  reader.seek_time(1000.0);  // past the end
  EXPECT_FALSE(reader.read(f));
}

TEST(VideoReader, ReusedFrameDoesNotOverwriteAKeptCopy) {
  VideoReader reader(test::vtest_avi());
  Frame f;
  ASSERT_TRUE(reader.read(f));
  cv::Mat kept = f.bgr;  // shares the buffer
  const cv::Mat first = f.bgr.clone();
  ASSERT_TRUE(reader.read(f));
  EXPECT_EQ(cv::norm(kept, first, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace reenact::io

namespace reenact::io {
namespace {

int64_t read_all(VideoReader& reader) {
  Frame f;
  while (reader.read(f)) {
  }
  return reader.frames_read();
}

// A damaged file is reported, not silently shortened: the real walk clip with its index moved to
// the front (so a cut file still opens), cut after 500 kB; and the clip as it is with 20 kB of
// garbage 500 kB in.
TEST(VideoReader, TruncatedAndCorruptFilesAreReported) {
  TempDir tmp;
  const std::string whole = tmp.file("faststart.mp4");
  ffmpeg("-i " + shell_quote(test::data_file("videos/sports2d_demo4_walk_sideview.mp4")) +
         " -c copy -movflags +faststart " + shell_quote(whole));
  {
    VideoReader reader(whole);
    read_all(reader);
    const ReadIntegrity r = reader.integrity();
    EXPECT_FALSE(r.damaged()) << r.describe();
    EXPECT_EQ(r.describe(), "intact");
  }
  const std::string cut = tmp.file("cut.mp4");
  EXPECT_EQ(test::run_command("dd if=" + shell_quote(whole) + " of=" + shell_quote(cut) + " bs=500000 count=1 status=none").exit_code, 0);
  {
    VideoReader reader(cut);
    const int64_t n = read_all(reader);
    const ReadIntegrity r = reader.integrity();
    EXPECT_GT(n, 50);
    EXPECT_LT(n, 300);
    EXPECT_EQ(r.frames_expected, 401);
    EXPECT_TRUE(r.truncated());
    EXPECT_NE(r.describe().find("ends at frame " + std::to_string(n) + " of the 401"), std::string::npos) << r.describe();
  }
  const std::string garbage = tmp.file("garbage.mp4");
  fs::copy_file(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"), garbage);
  EXPECT_EQ(test::run_command("dd if=/dev/urandom of=" + shell_quote(garbage) +
                              " bs=1 seek=500000 count=20000 conv=notrunc status=none").exit_code, 0);
  {
    VideoReader reader(garbage);
    read_all(reader);
    const ReadIntegrity r = reader.integrity();
    EXPECT_TRUE(r.damaged());
    EXPECT_GT(r.corrupt_packets, 0);
    EXPECT_GT(r.first_corrupt_s, 1.0) << "the garbage is half a megabyte into a 1 MB file";
  }
  {
    VideoReader reader(cut);  // a seek makes the count meaningless: no truncation claimed
    reader.seek_frame(10);
    read_all(reader);
    EXPECT_FALSE(reader.integrity().truncated());
  }
}

}  // namespace
}  // namespace reenact::io
