// Lifting against synthetic cameras whose translation, focal length and tilt are known: the
// translation is recovered exactly, the up direction is found, and lifted points project back onto
// the image landmarks.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "io/core/error.h"
#include "pose/lifting.h"

namespace reenact::pose {
namespace {

// A standing body's 33 landmarks, hip-centred metres in camera axes (x right, y down, z away).
std::vector<Eigen::Vector3f> standing_body(std::mt19937& rng) {
  std::vector<Eigen::Vector3f> w(33);
  std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
  for (int j = 0; j < 33; ++j) w[j] = {jitter(rng), -0.5f + jitter(rng), jitter(rng)};  // head region default
  w[11] = {0.17f, -0.5f, 0}, w[12] = {-0.17f, -0.5f, 0.02f};      // shoulders (left = +x from the camera's view? any)
  w[23] = {0.1f, 0, 0}, w[24] = {-0.1f, 0, 0};                    // hips
  w[25] = {0.1f, 0.45f, -0.05f}, w[26] = {-0.1f, 0.45f, 0.03f};   // knees
  w[27] = {0.1f, 0.88f, 0}, w[28] = {-0.1f, 0.88f, 0.01f};        // ankles
  w[15] = {0.3f, -0.1f, 0.1f}, w[16] = {-0.3f, -0.1f, -0.1f};     // wrists
  return w;
}

LiftInput project(const std::vector<Eigen::Vector3f>& world, const Eigen::Vector3d& t, double f, const Eigen::Vector2d& c) {
  LiftInput in;
  in.world_m = world;
  for (const auto& w : world) {
    const Eigen::Vector3d p = w.cast<double>() + t;
    in.image_px.push_back(Eigen::Vector2f(c.x() + f * p.x() / p.z(), c.y() + f * p.y() / p.z()));
    in.visibility.push_back(0.9f);
  }
  return in;
}

TEST(Lifting, TranslationIsRecoveredExactly) {
  std::mt19937 rng(1);
  const auto body = standing_body(rng);
  const Eigen::Vector2d c(640, 360);
  for (const Eigen::Vector3d t : {Eigen::Vector3d(0, 0, 4), Eigen::Vector3d(-1.2, 0.3, 6.5), Eigen::Vector3d(2, -0.5, 3)}) {
    const Eigen::Vector3d got = solve_translation(project(body, t, 1100.0, c), 1100.0, c);
    EXPECT_LT((got - t).norm(), 1e-6) << got.transpose();
  }
}

TEST(Lifting, InvisibleLandmarksDoNotCountAndTooFewIsAnError) {
  std::mt19937 rng(2);
  const auto body = standing_body(rng);
  const Eigen::Vector2d c(320, 240);
  LiftInput in = project(body, {0.5, 0, 5}, 800.0, c);
  in.image_px[27] += Eigen::Vector2f(300, 300);  // a wild landmark...
  in.visibility[27] = 0;                         // ...that is marked invisible
  EXPECT_LT((solve_translation(in, 800.0, c) - Eigen::Vector3d(0.5, 0, 5)).norm(), 1e-6);
  for (auto& v : in.visibility) v = 0;
  in.visibility[0] = 1;
  EXPECT_THROW(solve_translation(in, 800.0, c), Error);
}

TEST(Lifting, TiltedCameraGivesUprightWalkThatProjectsBack) {
  // The camera looks 20 deg down at a person walking 2 m to its right at 5 m distance.
  std::mt19937 rng(3);
  const int width = 1280, height = 720;
  LiftOptions options;
  options.horizontal_fov_deg = 60;
  const double f = 0.5 * width / std::tan(M_PI / 6);
  const Eigen::Vector2d c(640, 360);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(-20 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  std::vector<LiftInput> frames;
  for (int k = 0; k < 20; ++k) {
    std::vector<Eigen::Vector3f> body = standing_body(rng);
    for (auto& w : body) w = (tilt * w.cast<double>()).cast<float>();  // the body appears tilted to the camera
    const Eigen::Vector3d path = tilt * Eigen::Vector3d(-1 + 0.1 * k, 0, 0) + Eigen::Vector3d(0, 0, 5);
    frames.push_back(project(body, path, f, c));
  }
  const LiftedCamera cam = estimate_camera(frames, width, height, options);
  EXPECT_NEAR(cam.focal_px, f, 1e-6);
  std::vector<std::vector<Eigen::Vector3f>> lifted;
  for (const auto& fr : frames) lifted.push_back(lift_frame(fr, cam));
  // Upright: shoulders straight above hips in the output frame (y up).
  const Eigen::Vector3f spine = 0.5f * (lifted[5][11] + lifted[5][12]) - 0.5f * (lifted[5][23] + lifted[5][24]);
  EXPECT_GT(spine.normalized().y(), 0.999f);
  // The walk is horizontal: the hip centre keeps its height and moves 1.9 m.
  const Eigen::Vector3f h0 = 0.5f * (lifted[0][23] + lifted[0][24]), h19 = 0.5f * (lifted[19][23] + lifted[19][24]);
  EXPECT_NEAR(h0.y(), h19.y(), 1e-3);
  EXPECT_NEAR((h19 - h0).norm(), 1.9, 1e-3);
  // Projection back onto the image landmarks.
  for (int j : {0, 11, 27}) {
    const Eigen::Vector2d px = cam.project(lifted[7][j].cast<double>());
    EXPECT_LT((px - frames[7].image_px[j].cast<double>()).norm(), 1e-2) << j;
  }
}

TEST(Lifting, BadOptionsAreConfigErrors) {
  LiftOptions o;
  o.horizontal_fov_deg = 0;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.focal_px = -5;
  EXPECT_THROW(o.validate(), Error);
}

}  // namespace
}  // namespace reenact::pose

namespace reenact::pose {
namespace {

// A person leaning 20° forward walks 1.8 m to the right in front of a camera tilted 15° down; the
// feet step (each still for a while, both still in between) on a level floor. Up must come from
// the floor, not the trunk: within 1°, where the trunk alone is off by the lean.
TEST(Lifting, UpComesFromTheFeetWhenTheTrunkLeans) {
  const int width = 1280, height = 720;
  const double f = 0.5 * width / std::tan(M_PI / 6);
  const Eigen::Vector2d c(640, 360);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(-15 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const double lean = 20 * M_PI / 180;
  // Floor frame: camera axes before the tilt (x right, y down, z away); the floor is y = 0.95 below
  // the hip; the walk goes along +x, the person's left is towards the camera (-z).
  auto foot_x = [](int k, int side) {  // each foot: still 14 frames, then moving 6 (steps of 0.6 m)
    const int phase = k + (side == 0 ? 0 : 10);
    const int step = phase / 20, in = phase % 20;
    const double from = -1.2 + 0.6 * step + (side == 0 ? 0.0 : -0.3);
    return in < 14 ? from : from + 0.6 * (in - 13) / 6.0;
  };
  auto foot_up = [](int k, int side) {
    const int in = (k + (side == 0 ? 0 : 10)) % 20;
    return in < 14 ? 0.0 : 0.08 * std::sin(M_PI * (in - 13) / 6.0);
  };
  std::vector<LiftInput> frames;
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector3d hip(-1.0 + 0.03 * k, 0, 0);
    std::vector<Eigen::Vector3d> g(33, hip + Eigen::Vector3d(0.5 * std::sin(lean), -0.55 * std::cos(lean), 0));  // head
    const Eigen::Vector3d shoulders = hip + Eigen::Vector3d(0.5 * std::sin(lean), -0.5 * std::cos(lean), 0);
    g[11] = shoulders + Eigen::Vector3d(0, 0, -0.17), g[12] = shoulders + Eigen::Vector3d(0, 0, 0.17);
    g[23] = hip + Eigen::Vector3d(0, 0, -0.1), g[24] = hip + Eigen::Vector3d(0, 0, 0.1);
    g[0] = shoulders + Eigen::Vector3d(0.12, -0.15, 0);
    for (int side = 0; side < 2; ++side) {
      const double z = side == 0 ? -0.1 : 0.1, x = foot_x(k, side), up = foot_up(k, side);
      g[29 + side] = {x, 0.92 - up, z};        // heel, a few cm above the floor
      g[31 + side] = {x + 0.2, 0.95 - up, z};  // toe on it
      g[27 + side] = {x + 0.02, 0.85 - up, z};
      g[25 + side] = 0.5 * (g[27 + side] + g[23 + side]) + Eigen::Vector3d(0.05, 0, 0);
    }
    for (int j : {13, 15, 17, 19, 21}) g[j] = shoulders + Eigen::Vector3d(0.1, 0.3, -0.2);
    for (int j : {14, 16, 18, 20, 22}) g[j] = shoulders + Eigen::Vector3d(-0.1, 0.3, 0.2);
    std::vector<Eigen::Vector3f> world;
    for (const auto& p : g) world.push_back((tilt * (p - hip)).cast<float>());
    frames.push_back(project(world, tilt * hip + Eigen::Vector3d(0, 0, 5), f, c));
  }
  const LiftedCamera cam = estimate_camera(frames, width, height, {});
  EXPECT_EQ(cam.up_source, "feet");
  const Eigen::Vector3d up_camera = cam.up_from_camera.transpose() * Eigen::Vector3d::UnitY();  // in camera axes
  const Eigen::Vector3d truth = tilt * -Eigen::Vector3d::UnitY();  // camera y points down
  const double error = std::acos(std::clamp(up_camera.dot(truth), -1.0, 1.0)) * 180 / M_PI;
  std::printf("up from the feet: %.2f deg off (lean %.1f deg, residual %.2f deg, %d floor vectors)\n", error,
              cam.lean_deg, cam.up_residual_deg, cam.floor_vectors);
  EXPECT_LT(error, 1.0);
  EXPECT_NEAR(cam.lean_deg, 20.0, 1.0);
  // Without still feet the trunk decides: off by the lean.
  for (auto& fr : frames)
    for (int j = 27; j < 33; ++j) fr.visibility[j] = 0;
  const LiftedCamera trunk = estimate_camera(frames, width, height, {});
  EXPECT_EQ(trunk.up_source, "trunk");
  const Eigen::Vector3d trunk_up = trunk.up_from_camera.transpose() * Eigen::Vector3d::UnitY();
  EXPECT_GT(std::acos(std::clamp(trunk_up.dot(truth), -1.0, 1.0)) * 180 / M_PI, 15.0);
  // With the scene's vertical edges (door frames and pillars 3-9 m away, 2.5 m tall, across the
  // picture) the scene decides, not the leaning trunk.
  std::vector<SceneSegment> scene;
  for (int k = 0; k < 10; ++k) {
    const Eigen::Vector3d bottom(-3.0 + 0.65 * k, 1.0, 3.0 + 0.6 * k), top = bottom - Eigen::Vector3d(0, 2.5, 0);
    auto px = [&](const Eigen::Vector3d& floor_frame) {
      const Eigen::Vector3d q = tilt * floor_frame;
      return Eigen::Vector2d(c.x() + f * q.x() / q.z(), c.y() + f * q.y() / q.z());
    };
    scene.push_back({px(bottom), px(top)});
  }
  const LiftedCamera seen = estimate_camera(frames, width, height, {}, scene);
  EXPECT_EQ(seen.up_source, "verticals");
  const Eigen::Vector3d seen_up = seen.up_from_camera.transpose() * Eigen::Vector3d::UnitY();
  EXPECT_LT(std::acos(std::clamp(seen_up.dot(truth), -1.0, 1.0)) * 180 / M_PI, 0.5);
  EXPECT_NEAR(seen.lean_deg, 20.0, 1.5);
  LiftOptions off;
  off.scene_verticals = false;
  EXPECT_EQ(estimate_camera(frames, width, height, off, scene).up_source, "trunk");
}

}  // namespace
}  // namespace reenact::pose

namespace reenact::pose {
namespace {

// A person walks 3 m on a level floor, diagonally away from a camera that looks `pitch_deg` down
// with a 40° lens; the feet step (each still for a while). Landmarks get 1 px and 1 cm of noise.
std::vector<LiftInput> diagonal_walk(double pitch_deg, double focal, const Eigen::Vector2d& c, double heading_deg) {
  std::mt19937 rng(7);
  std::normal_distribution<double> px_noise(0, 1.0), m_noise(0, 0.01);
  // Floor frame (x right, y down, z away) to camera axes: down turns towards +z (a camera looking down).
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const double a = heading_deg * M_PI / 180;
  const Eigen::Vector3d along(std::sin(a), 0, std::cos(a)), side(std::cos(a), 0, -std::sin(a));  // floor frame: y down
  auto foot_s = [](int k, int leg) {  // distance walked by each foot: still 14 frames, then moving 6
    const int phase = k + (leg == 0 ? 0 : 10);
    const int step = phase / 20, in = phase % 20;
    const double from = 0.6 * step + (leg == 0 ? 0.18 : -0.12);  // on average under the hips
    return in < 14 ? from : from + 0.6 * (in - 13) / 6.0;
  };
  std::vector<LiftInput> frames;
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d start(-1.0, 1.5, 5.0);  // the camera 1.5 m above the hips
    const Eigen::Vector3d hip = start + along * (0.03 * k);
    std::vector<Eigen::Vector3d> g(33, hip + Eigen::Vector3d(0, -0.6, 0));  // head region
    const Eigen::Vector3d shoulders = hip + Eigen::Vector3d(0, -0.5, 0);
    g[11] = shoulders + 0.17 * side, g[12] = shoulders - 0.17 * side;
    g[23] = hip + 0.1 * side, g[24] = hip - 0.1 * side;
    for (int leg = 0; leg < 2; ++leg) {
      const Eigen::Vector3d at = start + along * foot_s(k, leg) + (leg == 0 ? 0.1 : -0.1) * side;
      g[29 + leg] = at + Eigen::Vector3d(0, 0.92, 0);                // heel
      g[31 + leg] = at + along * 0.2 + Eigen::Vector3d(0, 0.95, 0);  // toe on the floor
      g[27 + leg] = at + Eigen::Vector3d(0, 0.85, 0);                // ankle
      g[25 + leg] = 0.5 * (g[27 + leg] + g[23 + leg]);
    }
    for (int j : {13, 15, 17, 19, 21}) g[j] = shoulders + 0.2 * side + Eigen::Vector3d(0, 0.3, 0);
    for (int j : {14, 16, 18, 20, 22}) g[j] = shoulders - 0.2 * side + Eigen::Vector3d(0, 0.3, 0);
    LiftInput in;
    for (const Eigen::Vector3d& p : g) {
      const Eigen::Vector3d cam = tilt * p;
      in.image_px.push_back(Eigen::Vector2f(c.x() + focal * cam.x() / cam.z() + px_noise(rng),
                                            c.y() + focal * cam.y() / cam.z() + px_noise(rng)));
      const Eigen::Vector3d w = tilt * (p - hip) + Eigen::Vector3d(m_noise(rng), m_noise(rng), m_noise(rng));
      in.world_m.push_back(w.cast<float>());
      in.visibility.push_back(0.9f);
    }
    frames.push_back(std::move(in));
  }
  return frames;
}

TEST(LiftingFocal, FloorOfADiagonalWalkGivesTheFocalLengthAndItsInterval) {
  const int width = 1280, height = 720;
  const double f = 0.5 * width / std::tan(20 * M_PI / 180);  // 40° horizontal field of view
  const Eigen::Vector2d c(640, 360);
  const auto frames = diagonal_walk(20, f, c, 45);
  const LiftedCamera cam = estimate_camera(frames, width, height, {});
  const FocalEstimate& e = cam.focal_estimate;
  std::printf("focal %.0f px (truth %.0f), 68%% interval %.0f-%.0f; %s\n", cam.focal_px, f, e.low_px, e.high_px, e.note.c_str());
  EXPECT_EQ(cam.focal_source, "floor") << e.note;
  EXPECT_NEAR(cam.focal_px / f, 1.0, 0.05);
  EXPECT_LE(e.low_px, cam.focal_px);
  EXPECT_GE(e.high_px, cam.focal_px);
  // With the right focal length the walk comes out level and its length right.
  const auto first = lift_frame(frames.front(), cam), last = lift_frame(frames.back(), cam);
  const Eigen::Vector3f h0 = 0.5f * (first[23] + first[24]), h1 = 0.5f * (last[23] + last[24]);
  EXPECT_NEAR((h1 - h0).norm(), 0.03 * 99, 0.15);
  EXPECT_NEAR(h1.y() - h0.y(), 0.0, 0.05);
  // The 60° assumption on the same video: the walk's depth is off by the focal length's error.
  LiftOptions assumed;
  assumed.estimate_focal = false;
  const LiftedCamera wrong = estimate_camera(frames, width, height, assumed);
  EXPECT_EQ(wrong.focal_source, "given fov");
  const auto w0 = lift_frame(frames.front(), wrong), w1 = lift_frame(frames.back(), wrong);
  EXPECT_GT(std::abs((0.5f * (w1[23] + w1[24]) - 0.5f * (w0[23] + w0[24])).norm() - 0.03f * 99), 0.3f);
}

TEST(LiftingFocal, LevelCameraOrWalkAcrossLeavesTheFocalLengthToTheAssumedLens) {
  const int width = 1280, height = 720;
  const double f = 0.5 * width / std::tan(20 * M_PI / 180);
  const Eigen::Vector2d c(640, 360);
  const double assumed = 0.5 * width / std::tan(30 * M_PI / 180);  // the default 60°
  for (const auto& [pitch, heading] : {std::pair{0.0, 45.0}, std::pair{20.0, 90.0}}) {
    const LiftedCamera cam = estimate_camera(diagonal_walk(pitch, f, c, heading), width, height, {});
    std::printf("pitch %.0f heading %.0f: %s\n", pitch, heading, cam.focal_estimate.note.c_str());
    EXPECT_EQ(cam.focal_source, "assumed") << pitch << " " << heading;
    EXPECT_FALSE(cam.focal_estimate.determined);
    EXPECT_NEAR(cam.focal_px, assumed, 1e-6);
    EXPECT_FALSE(cam.focal_estimate.note.empty());
  }
}

TEST(LiftingFocal, GivenFocalAndMetadataComeFirst) {
  const int width = 1280, height = 720;
  const double f = 0.5 * width / std::tan(20 * M_PI / 180);
  const auto frames = diagonal_walk(20, f, {640, 360}, 45);
  LiftOptions o;
  o.metadata_focal_px = 1500;
  LiftedCamera cam = estimate_camera(frames, width, height, o);
  EXPECT_EQ(cam.focal_source, "metadata");
  EXPECT_EQ(cam.focal_px, 1500);
  o.focal_px = 1234;
  cam = estimate_camera(frames, width, height, o);
  EXPECT_EQ(cam.focal_source, "given");
  EXPECT_EQ(cam.focal_px, 1234);
}

}  // namespace
}  // namespace reenact::pose
