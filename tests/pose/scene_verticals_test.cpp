// The scene's vertical vanishing direction: recovered from segments of a synthetic camera whose
// tilt is known, among edges that are not vertical; refused where the edges say too little; and on
// a real calibrated video (OpenCV's vtest.avi = PETS 2009 S2L1 View_001) against its calibration.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "bench/pets09.h"
#include "io/video/video_reader.h"
#include "pose/scene_verticals.h"
#include "tests/support/test_support.h"

namespace reenact::pose {
namespace {

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

struct Camera {
  int width = 1280, height = 720;
  double f = 900;
  Eigen::Vector2d c{640, 360};
  Eigen::Matrix3d R;  // world (x right, y down, z away; gravity +y) -> camera
  Eigen::Vector2d px(const Eigen::Vector3d& w) const {
    const Eigen::Vector3d q = R * w;
    return {c.x() + f * q.x() / q.z(), c.y() + f * q.y() / q.z()};
  }
  Eigen::Vector3d up() const { return R * -Eigen::Vector3d::UnitY(); }
};

Camera tilted(double pitch_deg, double roll_deg) {
  Camera cam;
  cam.R = (Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(-pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
  return cam;
}

// Vertical edges 2-3 m tall at `n` places across the view, plus walls' level edges and clutter.
std::vector<SceneSegment> scene_of(const Camera& cam, int n, double x_from, double x_to, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SceneSegment> s;
  for (int k = 0; k < n; ++k) {
    const double x = x_from + (x_to - x_from) * k / std::max(1, n - 1), z = 4 + 6 * u(rng);
    const Eigen::Vector3d bottom(x * z / 5, 1.5, z);
    s.push_back({cam.px(bottom), cam.px(bottom - Eigen::Vector3d(0, 2 + u(rng), 0))});
  }
  for (int k = 0; k < 6; ++k) {  // a level edge, and one 20° off vertical (a leaning ladder)
    const Eigen::Vector3d a(-3 + u(rng), 1.5 - 2 * u(rng), 6), b = a + Eigen::Vector3d(3, 0, 0);
    s.push_back({cam.px(a), cam.px(b)});
    const Eigen::Vector3d l(-2 + 4 * u(rng), 1.5, 5 + 3 * u(rng));
    s.push_back({cam.px(l), cam.px(l + Eigen::Vector3d(0.7, -2, 0))});
  }
  return s;
}

TEST(SceneVerticals, TheVanishingDirectionOfAKnownCameraIsRecovered) {
  std::mt19937 rng(3);
  for (const auto& [pitch, roll] : {std::pair{0.0, 0.0}, {15.0, 3.0}, {35.0, -6.0}, {-10.0, 2.0}}) {
    const Camera cam = tilted(pitch, roll);
    const SceneVerticals v = vertical_direction(scene_of(cam, 12, -3, 3, rng), cam.f, cam.c, cam.width);
    std::printf("pitch %.0f roll %.0f: %s (%.3f deg off)\n", pitch, roll, v.note.c_str(), angle_deg(v.up, cam.up()));
    EXPECT_TRUE(v.found) << v.note;
    EXPECT_EQ(v.inliers, 12);
    EXPECT_LT(angle_deg(v.up, cam.up()), 0.05);
    EXPECT_LT(v.up.y(), 0);  // up points to the image's top
  }
}

TEST(SceneVerticals, TooFewOrBunchedEdgesAreNotUsed) {
  std::mt19937 rng(4);
  const Camera cam = tilted(10, 2);
  const SceneVerticals few = vertical_direction(scene_of(cam, 5, -3, 3, rng), cam.f, cam.c, cam.width);
  EXPECT_FALSE(few.found);
  EXPECT_NE(few.note.find("needed"), std::string::npos) << few.note;
  // One pillar's edges, a few pixels apart: they fix the direction poorly.
  const SceneVerticals bunched = vertical_direction(scene_of(cam, 12, 0.4, 0.5, rng), cam.f, cam.c, cam.width);
  EXPECT_FALSE(bunched.found);
  EXPECT_NE(bunched.note.find("width"), std::string::npos) << bunched.note;
  EXPECT_FALSE(vertical_direction({}, cam.f, cam.c, cam.width).found);
}

// PETS 2009 View_001: a lamp post, window frames and building edges, a camera 16.5° down and
// rolled 3.1°. The roll is what the verticals measure well (the feet's floor missed it: 2-3°); the
// pitch less so (their vanishing point lies ~4000 px below the picture: measured 12-13° for 16.5°,
// bench/up_check --pets09), so the bound is the measured error plus a margin.
TEST(SceneVerticals, AgreesWithTheCalibrationOfARealCamera) {
  const bench::Calibration truth = bench::pets09_view001();
  io::VideoReader reader(test::vtest_avi());
  io::Frame frame;
  std::vector<SceneSegment> segments;
  for (int64_t n = 0; reader.read(frame) && n <= 400; ++n)
    if (n % 200 == 0) {
      const auto s = scene_segments(frame.bgr, cv::Mat());
      segments.insert(segments.end(), s.begin(), s.end());
    }
  const SceneVerticals v = vertical_direction(segments, truth.K(0, 0), {truth.K(0, 2), truth.K(1, 2)}, reader.frame_width());
  const double error = angle_deg(v.up, truth.up);
  auto roll = [](const Eigen::Vector3d& u) { return std::atan2(u.x(), -u.y()) * 180 / M_PI; };
  std::printf("vtest.avi: %s; %.2f deg from the calibrated up, roll %.2f (calibrated %.2f)\n", v.note.c_str(), error,
              roll(v.up), roll(truth.up));
  EXPECT_TRUE(v.found) << v.note;
  EXPECT_LT(error, 6.0);
  EXPECT_NEAR(roll(v.up), roll(truth.up), 0.5);
}

}  // namespace
}  // namespace reenact::pose
