// Hand-held targets (issue 16) on a real static-camera clip (the dumbbell video: a furnished room)
// made hand-held by a known synthetic shake: a random similarity per frame (±12 px, ±1°, ±1 %
// zoom) and a random exposure gain (±6 %). The pose pass must recover every frame's transform to
// within 1 px at the corners and the exposure to 2 %, see the original as static, and build a
// plate from the shaken clip that matches the original's plate; the backdrop puts that plate back
// into each shaken frame.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "io/video/video_reader.h"
#include "io/video/video_writer.h"
#include "pipeline/transfer/camera_motion.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/backdrop.h"
#include "pipeline/transfer/tracked_video.h"
#include "pose/pose_models.h"
#include "pose/tracker.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

constexpr int kFrames = 75;

struct Shaken {
  test::TempDir dir;
  std::string original = dir.file("still.mp4"), shaken = dir.file("shaken.mp4");
  std::vector<cv::Matx33d> shake;  // shaken px -> original px, per frame
  std::vector<double> gain;
  cv::Size size;
  TrackedVideo still, moving;
  Shaken() {
    io::VideoReader reader(test::data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4"));
    size = {reader.frame_width(), reader.frame_height()};
    io::WriterOptions w;
    w.fps = reader.info().fps;
    w.crf = 12;
    w.preset = "veryfast";
    io::VideoWriter a(original, size.width, size.height, w), b(shaken, size.width, size.height, w);
    std::mt19937 rng(16);
    std::uniform_real_distribution<double> u(-1, 1);
    const cv::Point2d c(size.width / 2.0, size.height / 2.0);
    io::Frame f;
    for (int t = 0; t < kFrames && reader.read(f); ++t) {
      const double z = 0.9 * (1 + 0.01 * u(rng)), th = u(rng) * CV_PI / 180, dx = 12 * u(rng), dy = 12 * u(rng);
      const double ca = z * std::cos(th), sa = z * std::sin(th);
      // p_orig = c + z R (p - c) + d
      const cv::Matx33d s(ca, -sa, c.x - ca * c.x + sa * c.y + dx, sa, ca, c.y - sa * c.x - ca * c.y + dy, 0, 0, 1);
      shake.push_back(s);
      gain.push_back(1 + 0.06 * u(rng));
      cv::Mat out;
      cv::warpPerspective(f.bgr, out, s, size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
      out.convertTo(out, -1, gain.back());
      a.write(f.bgr);
      b.write(out);
    }
    a.close(), b.close();
    TrackingRequest r;
    r.clean_plate = true;
    r.use_cache = false;
    still = track_video(original, r);
    moving = track_video(shaken, r);
  }
};

Shaken& shaken() {
  static Shaken s;
  return s;
}

// Failed frames between aligned ones take an interpolated camera; at the video's ends the nearest
// aligned one; beyond kBridgeFrames none (that frame alone falls back to inpainting).
TEST(CameraMotion, FailedFramesAreBridgedFromTheirAlignedNeighbours) {
  CameraMotion m;
  for (int f = 0; f < 100; ++f) {
    FrameAlignment a;
    a.to_reference = cv::Matx33d(1, 0, f, 0, 1, -2.0 * f, 0, 0, 1);
    a.gain = {1 + 0.01 * f, 1, 1};
    a.ok = !(f >= 4 && f <= 6) && f < 60;  // a short failure, then the last 40 frames fail
    m.frames.push_back(a);
  }
  const std::optional<FrameAlignment> mid = alignment_at(m, 5);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->to_reference(0, 2), 5, 1e-9);
  EXPECT_NEAR(mid->to_reference(1, 2), -10, 1e-9);
  EXPECT_NEAR(mid->gain[0], 1.05, 1e-9);
  EXPECT_TRUE(mid->ok);
  EXPECT_NEAR(alignment_at(m, 3)->to_reference(0, 2), 3, 1e-12);  // an aligned frame is its own
  // Past the last aligned frame (59): its camera for kBridgeFrames frames, then none.
  EXPECT_NEAR(alignment_at(m, 59 + kBridgeFrames)->to_reference(0, 2), 59, 1e-12);
  EXPECT_FALSE(alignment_at(m, 60 + kBridgeFrames));
  EXPECT_FALSE(alignment_at(m, 100));
}

TEST(CameraMotion, RecoversASyntheticShakeToWithinAPixelAtTheCornersAndSeesTheOriginalAsStatic) {
  Shaken& s = shaken();
  const CameraMotion& m = s.moving.camera_motion;
  ASSERT_EQ(static_cast<int>(m.frames.size()), kFrames);
  EXPECT_FALSE(m.is_static);
  EXPECT_TRUE(m.aligned) << m.summary();
  EXPECT_EQ(m.failed, 0) << m.summary();
  double worst = 0, worst_gain = 0, mean = 0;
  for (int t = 0; t < kFrames; ++t) {
    const cv::Matx33d truth = s.shake[0].inv() * s.shake[t];  // shaken t -> shaken 0
    const double e = corner_distance(m.frames[t].to_reference, truth, s.size);
    worst = std::max(worst, e), mean += e / kFrames;
    // The exposure model against the applied gain, at a dark and a bright grey.
    for (int c = 0; c < 3; ++c)
      for (double v : {60.0, 180.0})
        worst_gain = std::max(worst_gain, std::abs((m.frames[t].gain[c] * v + m.frames[t].offset[c]) / (v * s.gain[t] / s.gain[0]) - 1));
  }
  std::printf("[ camera ] %s\n[ camera ] corner error vs the applied shake: mean %.3f px, worst %.3f px; exposure "
              "error worst %.2f %%; %.1f ms per frame\n", m.summary().c_str(), mean, worst, 100 * worst_gain,
              1000 * m.seconds / kFrames);
  EXPECT_LT(worst, 1.0);
  EXPECT_LT(worst_gain, 0.02);
  // The same frames unshaken: a static camera.
  const CameraMotion& still = s.still.camera_motion;
  std::printf("[ camera ] original: %s\n", still.summary().c_str());
  EXPECT_TRUE(still.is_static) << still.summary();
  EXPECT_EQ(Backdrop::mode_for(s.still), Backdrop::Mode::kStatic);
}

TEST(CameraMotion, ThePlateOfTheShakenClipMatchesTheOriginalsAndGoesBackIntoEachFrame) {
  Shaken& s = shaken();
  // The original's plate seen by the shaken clip's reference camera (frame 0, its exposure).
  cv::Mat expected;
  cv::warpPerspective(s.still.plate, expected, s.shake[0], s.size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  expected.convertTo(expected, -1, s.gain[0]);
  // Compared away from the border (a 1 % zoom or 1° turn brings in unseen edge pixels).
  const cv::Rect inner(40, 40, s.size.width - 80, s.size.height - 80);
  auto error = [&](const cv::Mat& plate) {
    cv::Mat d;
    cv::absdiff(plate(inner), expected(inner), d);
    return cv::mean(d)[0] / 3 + cv::mean(d)[1] / 3 + cv::mean(d)[2] / 3;
  };
  const double aligned = error(s.moving.plate);
  // What the plate would be without alignment: the same samples, each frame's transform ignored.
  std::vector<cv::Mat> frames, masks;
  {
    io::VideoReader reader(s.shaken);
    io::Frame f;
    for (int t = 0; reader.read(f); ++t)
      if (t % 3 == 0) frames.push_back(f.bgr.clone()), masks.push_back(person_region(*s.moving.joints[t], s.size));
  }
  const double naive = error(build_clean_plate(frames, masks, {}).bgr);
  std::printf("[ camera ] plate vs the original's: mean abs error %.2f (unaligned median: %.2f) grey levels\n", aligned,
              naive);
  EXPECT_LT(aligned, 3.0);
  EXPECT_LT(aligned, 0.5 * naive);

  // The backdrop puts that plate back into each shaken frame.
  ASSERT_EQ(Backdrop::mode_for(s.moving), Backdrop::Mode::kAligned);
  Backdrop b(s.moving, 0, s.moving.fps);
  io::VideoReader reader(s.shaken);
  io::Frame f;
  double worst = 0;
  for (int t = 0; reader.read(f) && t < kFrames; ++t) {
    if (t % 10 != 0) continue;
    // Away from the person and the border, the backdrop is the shaken frame itself.
    cv::Mat keep = person_region(*s.moving.joints[t], s.size) == 0;
    cv::Mat border(s.size, CV_8U, cv::Scalar(0));
    border(cv::Rect(30, 30, s.size.width - 60, s.size.height - 60)).setTo(255);
    keep &= border;
    cv::Mat d, grey;
    cv::absdiff(b.frame(t), f.bgr, d);
    cv::cvtColor(d, grey, cv::COLOR_BGR2GRAY);
    worst = std::max(worst, cv::mean(grey, keep)[0]);
    // A joint at the reference's pixel p lands where the shaken frame t shows that point.
    appearance::BodyKeypoints k;
    k.px.fill({400, 300});
    const appearance::BodyKeypoints placed = b.place(t, k);
    const cv::Vec3d q = (s.shake[t].inv() * s.shake[0]) * cv::Vec3d(400, 300, 1);
    EXPECT_NEAR(placed.px[0].x(), q[0] / q[2], 1.0);
    EXPECT_NEAR(placed.px[0].y(), q[1] / q[2], 1.0);
  }
  std::printf("[ camera ] backdrop vs the shaken frames outside the person: worst mean abs error %.2f\n", worst);
  EXPECT_LT(worst, 4.0);
}

// Real clips. The walk clip's camera drifts by a few pixels over its 13 s (phase correlation of
// the wall agrees: 1-2 px); aligned, its plate must show no one: BlazePose finds no person on it.
TEST(CameraMotion, RealDriftingClipGivesAPlateWithoutAPersonGhost) {
  TrackingRequest r;
  r.clean_plate = true;
  r.use_cache = false;
  const TrackedVideo v = track_video(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"), r);
  std::printf("[ camera ] walk clip: %s\n", v.camera_motion.summary().c_str());
  EXPECT_FALSE(v.camera_motion.is_static);
  EXPECT_EQ(Backdrop::mode_for(v), Backdrop::Mode::kAligned);
  EXPECT_LT(v.camera_motion.max_corner_shift_px, 10.0);
  const auto models = pose::PoseModels::load(pose::default_models_dir(), pose::LandmarkModelKind::kFull);
  pose::TrackerOptions o;
  o.segmentation = false;
  pose::PoseTracker tracker(o, models);
  io::Frame plate;
  plate.bgr = v.plate;
  EXPECT_FALSE(tracker.process(plate).found) << "a person is left on the plate";
  // ... while the same detector finds the walker on a frame of the clip (the check can fail).
  io::VideoReader reader(test::data_file("videos/sports2d_demo4_walk_sideview.mp4"));
  io::Frame f;
  for (int i = 0; i < 200 && reader.read(f); ++i) {
  }
  pose::PoseTracker fresh(o, models);
  EXPECT_TRUE(fresh.process(f).found);
}

// A camera that pans after a dancer through a street (parallax, beyond the first frame): the
// alignment must say it failed, and the backdrop falls back to the target's own frames with the
// person inpainted — the frame itself outside the person's region.
TEST(CameraMotion, PanningClipFallsBackToInpaintedFrames) {
  TrackingRequest r;
  r.clean_plate = true;
  r.use_cache = false;
  const std::string clip = test::data_file("videos/openpose_video.avi");
  const TrackedVideo v = track_video(clip, r);
  std::printf("[ camera ] street clip: %s\n", v.camera_motion.summary().c_str());
  EXPECT_FALSE(v.camera_motion.aligned);
  ASSERT_EQ(Backdrop::mode_for(v), Backdrop::Mode::kInpainted);
  Backdrop b(v, 0, v.fps);
  io::VideoReader reader(clip);
  io::Frame f;
  for (int t = 0; reader.read(f) && t < 120; ++t) {
    const cv::Mat back = b.frame(t);
    ASSERT_EQ(back.size(), f.bgr.size());
    if (t % 40 != 0 || !v.joints[t]) continue;
    const cv::Mat region = b.inpainted_region(t);
    cv::Mat d, grey;
    cv::absdiff(back, f.bgr, d);
    cv::cvtColor(d, grey, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::countNonZero(grey & (region == 0)), 0) << "frame " << t << ": changed outside the person";
    EXPECT_GT(cv::mean(grey, region)[0], 10) << "frame " << t << ": the person is still there";
  }
}

}  // namespace
}  // namespace reenact::pipeline
