// VideoWriter: decode -> encode -> decode round trips on real video, exact frame rates, odd sizes,
// audio copy; ffprobe is the outside reference for what was written.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "io/video/video_reader.h"
#include "io/video/video_writer.h"
#include "tests/support/test_support.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;
using test::ffmpeg;
using test::ffprobe;
using test::shell_quote;
using test::TempDir;

TEST(VideoWriter, RealVideoRoundTripKeepsFramesFpsAndQuality) {
  TempDir tmp;
  const std::string out = tmp.file("vtest.mp4");
  VideoReader in(test::vtest_avi());
  std::vector<cv::Mat> originals;
  {
    WriterOptions o;
    o.fps = in.info().fps;
    VideoWriter writer(out, in.frame_width(), in.frame_height(), o);
    for (Frame f; in.read(f);) {
      writer.write(f.bgr);
      if (f.index % 5 == 0) originals.push_back(f.bgr.clone());
    }
    writer.close();
  }
  EXPECT_FALSE(fs::exists(out + ".part"));
  VideoReader back(out);
  EXPECT_EQ(back.info().codec, "h264");
  EXPECT_EQ(back.info().pixel_format, "yuv420p");
  EXPECT_EQ(back.info().fps, in.info().fps);
  EXPECT_EQ(back.info().frame_count, in.info().frame_count);
  double psnr_sum = 0, psnr_min = 1e9;
  int64_t n = 0;
  size_t k = 0;
  for (Frame f; back.read(f); ++n) {
    if (n % 5 != 0) continue;
    const double p = test::psnr(f.bgr, originals.at(k++));
    psnr_sum += p;
    psnr_min = std::min(psnr_min, p);
  }
  EXPECT_EQ(n, 795);
  EXPECT_GE(psnr_sum / k, 35.0) << "mean PSNR at the default CRF";
  EXPECT_GE(psnr_min, 30.0);
  RecordProperty("mean_psnr_db", std::to_string(psnr_sum / k));
  std::cout << "round trip vtest.avi -> h264: mean PSNR " << psnr_sum / k << " dB, min " << psnr_min << " dB\n";
}

TEST(VideoWriter, NtscRateIsExactAndNoFrameIsLost) {
  TempDir tmp;
  const std::string out = tmp.file("ntsc.mp4");
  WriterOptions o;
  o.fps = {30000, 1001};
  o.preset = "ultrafast";
  VideoWriter w(out, 96, 64, o);
  for (int i = 0; i < 31; ++i) w.write(cv::Mat(64, 96, CV_8UC3, cv::Scalar(8 * i, 255 - 8 * i, 128)));
  w.close();
  const auto probe = ffprobe("-select_streams v:0 -count_frames -show_streams", out);
  const auto& s = probe["streams"][0];
  EXPECT_EQ(s["r_frame_rate"], "30000/1001");
  EXPECT_EQ(s["avg_frame_rate"], "30000/1001");
  EXPECT_EQ(s["nb_read_frames"], "31");
  EXPECT_NEAR(std::stod(s["duration"].get<std::string>()), 31 * 1001 / 30000.0, 1e-3);
  EXPECT_EQ(probe_video(out).fps, (Rational{30000, 1001}));
}

TEST(VideoWriter, OddSizeIsPaddedToEvenAndKeepsContent) {
  TempDir tmp;
  const std::string out = tmp.file("odd.mp4");
  VideoReader source(test::vtest_avi());
  Frame f;
  ASSERT_TRUE(source.read(f));
  const cv::Mat image = f.bgr(cv::Rect(100, 100, 321, 241)).clone();  // a real picture, odd size
  VideoWriter w(out, 321, 241);
  for (int i = 0; i < 5; ++i) w.write(image);
  w.close();
  VideoReader back(out);
  EXPECT_EQ(back.info().width, 322);
  EXPECT_EQ(back.info().height, 242);
  ASSERT_TRUE(back.read(f));
  EXPECT_GT(test::psnr(f.bgr(cv::Rect(0, 0, 321, 241)), image), 35.0);
}

TEST(VideoWriter, CopiesAudioOfAnotherFileCutToTheVideo) {
  TempDir tmp;
  const std::string source = tmp.file("source.mp4"), out = tmp.file("with_audio.mp4");
  ffmpeg("-f lavfi -i testsrc2=size=160x120:rate=25 -f lavfi -i sine=frequency=440:duration=5 -t 5 "
         "-c:v libx264 -pix_fmt yuv420p -c:a aac -shortest " + shell_quote(source));
  WriterOptions o;
  o.audio_from = source;
  o.preset = "ultrafast";
  VideoReader in(source);
  VideoWriter w(out, 160, 120, o);
  for (Frame f; in.read(f) && f.index < 50;) w.write(f.bgr);  // 2 s of the 5 s
  w.close();
  const auto probe = ffprobe("-show_streams -count_frames", out);
  ASSERT_EQ(probe["streams"].size(), 2u);
  bool audio_seen = false;
  for (const auto& s : probe["streams"]) {
    if (s["codec_type"] == "audio") {
      audio_seen = true;
      EXPECT_EQ(s["codec_name"], "aac");
      EXPECT_NEAR(std::stod(s["duration"].get<std::string>()), 2.0, 0.05);
    } else {
      EXPECT_EQ(s["nb_read_frames"], "50");
    }
  }
  EXPECT_TRUE(audio_seen);
  EXPECT_TRUE(probe_video(out).has_audio);
}

}  // namespace
}  // namespace reenact::io

namespace reenact::io {
namespace {

TEST(VideoWriter, CopiedAudioKeepsItsOffsetToThePicture) {
  // Music that starts 0.5 s after the picture must still start 0.5 s in.
  test::TempDir tmp;
  const std::string source = tmp.file("late_audio.mp4"), out = tmp.file("out.mp4");
  test::ffmpeg("-f lavfi -i testsrc2=size=160x120:rate=25 -itsoffset 0.5 -f lavfi -i sine=frequency=440:duration=3 "
               "-t 3 -c:v libx264 -pix_fmt yuv420p -c:a aac " + test::shell_quote(source));
  WriterOptions o;
  o.audio_from = source;
  o.preset = "ultrafast";
  VideoReader in(source);
  VideoWriter w(out, 160, 120, o);
  for (Frame f; in.read(f);) w.write(f.bgr);
  w.close();
  const auto probe = test::ffprobe("-select_streams a -show_entries stream=start_time", out);
  ASSERT_EQ(probe["streams"].size(), 1u);
  EXPECT_NEAR(std::stod(probe["streams"][0]["start_time"].get<std::string>()), 0.5, 0.05);
}

}  // namespace
}  // namespace reenact::io
