// Where the re-enacted body goes (pipeline/transfer/placement.h), on synthetic scenes with known
// cameras: a narrow portrait frame, a camera looking down at a body walking towards it, a target
// standing at the frame's edge; and the source / in-place modes.
#include "pipeline/transfer/placement.h"

#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "pipeline/transfer/clean_plate.h"
#include "pipeline/transfer/reenactment_video.h"

namespace reenact::pipeline {
namespace {

// A camera `height_m` above the floor, pitched down by `pitch_deg`, looking along -z.
pose::LiftedCamera camera(int w, int h, double focal, double pitch_deg) {
  pose::LiftedCamera c;
  c.width = w, c.height = h, c.focal_px = focal;
  c.principal_px = {w / 2.0, h / 2.0};
  const double a = pitch_deg * M_PI / 180;
  c.up_from_camera << 1, 0, 0,                        //
      0, -std::cos(a), -std::sin(a),                  //
      0, std::sin(a), -std::cos(a);
  c.up_source = "feet";
  return c;
}

// A standing body, pelvis at (x, floor + 0.95, z), ankles 7 cm above the floor.
std::array<Eigen::Vector3f, 17> standing(float x, float floor, float z) {
  const float o[17][3] = {{0, 0.95f, 0},     {-0.1f, 0.92f, 0},  {-0.1f, 0.5f, 0},   {-0.1f, 0.07f, 0},
                          {0.1f, 0.92f, 0},  {0.1f, 0.5f, 0},    {0.1f, 0.07f, 0},   {0, 1.2f, 0},
                          {0, 1.45f, 0},     {0, 1.6f, 0.05f},   {0, 1.75f, 0},      {0.18f, 1.45f, 0},
                          {0.25f, 1.2f, 0},  {0.28f, 0.97f, 0},  {-0.18f, 1.45f, 0}, {-0.25f, 1.2f, 0},
                          {-0.28f, 0.97f, 0}};
  std::array<Eigen::Vector3f, 17> j;
  for (int k = 0; k < 17; ++k) j[k] = {x + o[k][0], floor + o[k][1], z + o[k][2]};
  return j;
}

// The target: a person standing at (x, z) for 10 frames, seen by `cam`.
TrackedVideo scene_target(const pose::LiftedCamera& cam, float x, float floor, float z) {
  TrackedVideo v;
  v.video = "synthetic";
  v.width = cam.width, v.height = cam.height, v.fps = 25;
  v.camera = cam;
  v.body = PoseSequence(Skeleton::h36m17(), 25, 10);
  v.body.valid.assign(10, 1);
  const auto j = standing(x, floor, z);
  for (int64_t t = 0; t < 10; ++t) {
    appearance::BodyKeypoints k;
    for (int i = 0; i < 17; ++i) {
      v.body.set(t, i, j[i]);
      k.px[i] = cam.project(j[i].cast<double>()).cast<float>();
      k.visibility[i] = 0.9f;
    }
    v.joints.push_back(k);
  }
  return v;
}

// The standing body carried along `velocity` (m/s, floor plane) for `seconds`, bobbing 3 cm.
PoseSequence walk(const TrackedVideo& target, const Eigen::Vector2f& velocity, double seconds) {
  const int64_t T = std::lround(seconds * 25) + 1;
  PoseSequence m(Skeleton::h36m17(), 25, T);
  for (int64_t t = 0; t < T; ++t)
    for (int i = 0; i < 17; ++i) {
      const Eigen::Vector3f p = target.body.at(0, i);
      m.set(t, i, {p.x() + velocity.x() * t / 25.0f, p.y() + 0.03f * std::sin(t * 0.5f), p.z() + velocity.y() * t / 25.0f});
    }
  return m;
}

// Frames with a joint outside the picture, and the nearest pelvis depth.
std::pair<int64_t, double> check(const PoseSequence& m, const TrackedVideo& target) {
  const ImageAlignment a = start_alignment(target, 0);
  int64_t outside = 0;
  double nearest = 1e9;
  for (int64_t t = 0; t < m.frames; ++t) {
    bool out = false;
    for (int j = 0; j < 17; ++j) {
      const Eigen::Vector2d q = a.scale * target.camera.project(m.at(t, j).cast<double>()) + a.offset;
      out |= q.x() < 0 || q.y() < 0 || q.x() >= target.width || q.y() >= target.height;
    }
    outside += out;
    nearest = std::min(nearest, (target.camera.up_from_camera.transpose() * m.at(t, 0).cast<double>()).z());
  }
  return {outside, nearest};
}

PlacementOptions no_planting() {
  PlacementOptions o;
  o.plant_feet = false;
  return o;
}

TEST(Placement, ANarrowFrameKeepsAWalkerInsideWhereTheSourcesMetresLeaveIt) {
  const TrackedVideo target = scene_target(camera(360, 640, 560, 0), 0, -1.5f, -3.5f);
  const PoseSequence walker = walk(target, {1.4f, 0}, 4);  // 5.6 m to the right
  const Placement source = place_motion(walker, target, 0, RootMode::kSource, no_planting());
  EXPECT_EQ(source.motion.xyz, walker.xyz) << "source: the model's metres as they are";
  EXPECT_GT(check(source.motion, target).first, 60);
  const Placement scene = place_motion(walker, target, 0, RootMode::kScene, no_planting());
  // Frame 0 is the target's posture, turned about the vertical through its pelvis to face the way
  // the plan walks (face_the_plan): the same heights, the same distances from the pelvis.
  ASSERT_NE(scene.planned_turn_deg, 0) << "a walk out of a narrow frame turns into its depth";
  const double a = scene.planned_turn_deg * M_PI / 180;
  const Eigen::Vector3f pelvis = walker.at(0, h36m::kPelvis);
  for (int j = 0; j < 17; ++j) {
    const Eigen::Vector3f d = walker.at(0, j) - pelvis, e = scene.motion.at(0, j) - pelvis;
    EXPECT_NEAR(e.y(), d.y(), 1e-6);
    EXPECT_NEAR(e.x(), std::cos(a) * d.x() + std::sin(a) * d.z(), 1e-5);
    EXPECT_NEAR(e.z(), -std::sin(a) * d.x() + std::cos(a) * d.z(), 1e-5);
  }
  EXPECT_NEAR(scene.max_turn_deg, std::abs(scene.planned_turn_deg), 1e-9) << "the plan held: no further turn";
  EXPECT_EQ(check(scene.motion, target).first, 0);
  // Turned on the way instead (the body walks the turn in its first window): frame 0 is the
  // target's posture as it is.
  PlacementOptions walked = no_planting();
  walked.face_the_plan = false;
  const Placement turning = place_motion(walker, target, 0, RootMode::kScene, walked);
  for (int j = 0; j < 17; ++j) EXPECT_EQ(turning.motion.at(0, j), walker.at(0, j)) << "frame 0 is the target's posture";
  EXPECT_EQ(check(turning.motion, target).first, 0);
  EXPECT_EQ(scene.region, "picture");
  EXPECT_TRUE(scene.max_turn_deg > 10 || scene.scale < 1) << "it turned or shortened its stride";
  // The vertical motion is the source's, on the target's floor (a constant shift, eased in over 0.5 s).
  const double shift = scene.motion.at(20, 0).y() - walker.at(20, 0).y();
  EXPECT_NEAR(shift, scene.floor_shift_m, 1e-5);
  for (int64_t t = 13; t < walker.frames; t += 7)
    EXPECT_NEAR(scene.motion.at(t, 0).y() - walker.at(t, 0).y(), shift, 1e-5);
  EXPECT_FALSE(scene.region_outline.empty());
}

// Without a measured floor (up from the trunk), a walk is held where the target person stood — but
// not in front of a plain backdrop (a seamless studio wall), where nothing shows the floor: the
// same walk as above then travels through the picture.
TEST(Placement, WithoutAFloorTheWalkIsHeldUnlessTheBackdropIsPlain) {
  pose::LiftedCamera cam = camera(360, 640, 560, 0);
  cam.up_source = "trunk";
  TrackedVideo target = scene_target(cam, 0, -1.5f, -3.5f);
  const PoseSequence walker = walk(target, {1.4f, 0}, 4);
  auto travelled = [](const Placement& p) { return (p.placed_path.back() - p.placed_path.front()).norm(); };
  cv::Mat room(640, 360, CV_8UC3, cv::Scalar(200, 200, 200));
  for (int x = 0; x < 360; x += 24) cv::line(room, {x, 0}, {x, 639}, cv::Scalar(60, 60, 60), 2);  // boards, door frames
  target.plate = room;
  EXPECT_GT(edge_share(room), 0.05);
  const Placement held = place_motion(walker, target, 0, RootMode::kScene, no_planting());
  EXPECT_EQ(held.region, "footprint");
  EXPECT_LT(travelled(held), 0.36) << "within 0.25 m of where she stood (both axes)";
  target.plate = cv::Mat(640, 360, CV_8UC3, cv::Scalar(245, 245, 245));
  EXPECT_LT(edge_share(target.plate), 1e-6);
  const Placement free = place_motion(walker, target, 0, RootMode::kScene, no_planting());
  EXPECT_EQ(free.region, "picture");
  EXPECT_NE(free.note.find("plain"), std::string::npos) << free.note;
  EXPECT_GT(travelled(free), 1.0);
  EXPECT_EQ(check(free.motion, target).first, 0);
  EXPECT_EQ(edge_share(cv::Mat()), 1.0) << "no plate: not known to be plain";
}

TEST(Placement, ACameraLookingDownNeverHasTheWalkerComeNearerThanTheTargetCame) {
  const TrackedVideo target = scene_target(camera(1280, 720, 900, 25), 0, -2.5f, -5);
  const PoseSequence walker = walk(target, {0, 1.2f}, 4);  // 4.8 m straight at the camera
  EXPECT_LT(check(walker, target).second, 2.0) << "the source's metres come within 2 m of the camera";
  const Placement scene = place_motion(walker, target, 0, RootMode::kScene, no_planting());
  const auto [outside, nearest] = check(scene.motion, target);
  EXPECT_EQ(outside, 0);
  EXPECT_GE(nearest, scene.nearest_depth_m - 0.03) << "at most the body's own 3 cm bob nearer";
  EXPECT_NEAR(scene.nearest_depth_m, 0.9 * (target.camera.up_from_camera.transpose() * target.body.at(0, 0).cast<double>()).z(), 1e-6);
}

TEST(Placement, ATargetAtTheFramesEdgeWalkingOutwardsStaysInTheFrame) {
  const pose::LiftedCamera cam = camera(1280, 720, 900, 5);
  const TrackedVideo target = scene_target(cam, -2.0f, -1.6f, -4.5f);  // near the left edge
  const PoseSequence walker = walk(target, {-1.0f, 0}, 4);
  EXPECT_GT(check(walker, target).first, 40);
  const Placement scene = place_motion(walker, target, 0, RootMode::kScene, no_planting());
  EXPECT_EQ(check(scene.motion, target).first, 0);
}

TEST(Placement, InPlaceKeepsTheRootOnTheSpotAndItsVerticalMotion) {
  const TrackedVideo target = scene_target(camera(640, 360, 500, 0), 0, -1.5f, -4);
  const PoseSequence walker = walk(target, {0.8f, 0.3f}, 3);
  const Placement p = place_motion(walker, target, 0, RootMode::kInPlace, no_planting());
  for (int64_t t = 0; t < walker.frames; ++t) {
    EXPECT_NEAR(p.motion.at(t, 0).x(), walker.at(0, 0).x(), 1e-5);
    EXPECT_NEAR(p.motion.at(t, 0).z(), walker.at(0, 0).z(), 1e-5);
    EXPECT_NEAR(p.motion.at(t, 0).y(), walker.at(t, 0).y(), 1e-5);
  }
}

TEST(Placement, PlantedFeetStopSlidingOnTheFloor) {
  // Both feet on the floor while the body glides: the planted root holds them (and the body) still.
  const TrackedVideo target = scene_target(camera(1280, 720, 900, 0), 0, -1.5f, -5);
  const PoseSequence glide = walk(target, {0.15f, 0}, 3);
  const double floor = floor_height(target.body);
  EXPECT_NEAR(floor, -1.5 + 0.07, 1e-5);
  const FootStats before = foot_stats(glide, floor);
  EXPECT_NEAR(before.skate_mm, 6, 0.5);  // 0.15 m/s at 25 fps
  const Placement p = place_motion(glide, target, 0, RootMode::kScene, {});
  EXPECT_LT(p.feet_after.skate_mm, 0.5 * before.skate_mm) << p.feet_after.skate_mm;
}

TEST(Placement, AStartPostureLeaningBeyondTheSourcesTiltIsStraightenedAfterFrameZero) {
  // The target leans 15° sideways (rotated about her ankles, as against a railing); the source's
  // trunk leans 3° on average.
  TrackedVideo target = scene_target(camera(1280, 720, 900, 0), 0, -1.5f, -5);
  const Eigen::Matrix3f lean = Eigen::AngleAxisf(15 * M_PI / 180, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  for (int64_t t = 0; t < target.body.frames; ++t) {
    const Eigen::Vector3f pivot = 0.5f * (target.body.at(t, h36m::kLAnkle) + target.body.at(t, h36m::kRAnkle));
    for (int j = 0; j < 17; ++j) target.body.set(t, j, pivot + lean * (target.body.at(t, j) - pivot));
  }
  const PoseSequence walker = walk(target, {0.3f, 0}, 3);
  PlacementOptions o = no_planting();
  o.allowed_tilt_deg = 3;
  const Placement p = place_motion(walker, target, 0, RootMode::kScene, o);
  EXPECT_NEAR(p.start_tilt_deg, 15, 0.5);
  EXPECT_NEAR(p.straightened_deg, 12, 0.5);
  for (int j = 0; j < 17; ++j) EXPECT_EQ(p.motion.at(0, j), walker.at(0, j)) << "frame 0 is the target's posture";
  auto tilt = [](const PoseSequence& m, int64_t t) {
    const Eigen::Vector3f d = m.at(t, h36m::kThorax) - m.at(t, h36m::kPelvis);
    return std::acos(d.normalized().y()) * 180 / M_PI;
  };
  EXPECT_NEAR(tilt(p.motion, 12), 15 - 12 * 12 / 25.0, 0.5) << "half-way through the second it eases over";
  for (int64_t t = 25; t < p.motion.frames; ++t) EXPECT_NEAR(tilt(p.motion, t), 3, 0.5) << t;
  // A rigid rotation: bone lengths kept.
  for (const auto& [a, b] : Skeleton::h36m17().bones())
    EXPECT_NEAR((p.motion.at(40, a) - p.motion.at(40, b)).norm(), (walker.at(40, a) - walker.at(40, b)).norm(), 1e-5);
  // `source` keeps the model's motion; an upright start is left as it is.
  EXPECT_EQ(place_motion(walker, target, 0, RootMode::kSource, o).motion.xyz, walker.xyz);
  const TrackedVideo upright = scene_target(camera(1280, 720, 900, 0), 0, -1.5f, -5);
  EXPECT_EQ(place_motion(walk(upright, {0.3f, 0}, 3), upright, 0, RootMode::kScene, o).straightened_deg, 0);
}

TEST(Placement, ALeanTheModelMakesIsStraightenedAndABowIsKept) {
  // An upright start; the body leans 12° forward into its walk over the first second, and bows 35°
  // for a fifth of a second at 2 s.
  const TrackedVideo target = scene_target(camera(1280, 720, 900, 0), 0, -1.5f, -5);
  PoseSequence walker = walk(target, {0.3f, 0}, 3);
  for (int64_t t = 0; t < walker.frames; ++t) {
    double deg = 12 * std::min(1.0, t / 25.0);
    if (std::abs(t - 50) <= 2) deg = 35;
    const Eigen::Matrix3f r = Eigen::AngleAxisf(static_cast<float>(deg * M_PI / 180), Eigen::Vector3f::UnitX()).toRotationMatrix();
    const Eigen::Vector3f pivot = 0.5f * (walker.at(t, h36m::kLAnkle) + walker.at(t, h36m::kRAnkle));
    for (int j = 0; j < 17; ++j) walker.set(t, j, pivot + r * (walker.at(t, j) - pivot));
  }
  PlacementOptions o = no_planting();
  o.allowed_tilt_deg = 3;
  const Placement p = place_motion(walker, target, 0, RootMode::kScene, o);
  auto tilt = [](const PoseSequence& m, int64_t t) {
    const Eigen::Vector3f d = m.at(t, h36m::kThorax) - m.at(t, h36m::kPelvis);
    return std::acos(d.normalized().y()) * 180 / M_PI;
  };
  for (int64_t t : {30, 40, 65, 74}) EXPECT_NEAR(tilt(p.motion, t), 3, 1.0) << t;
  EXPECT_GT(tilt(p.motion, 50), 25) << "the bow stays";
}

TEST(Placement, UnknownRootModeNamesTheChoices) {
  try {
    parse_root_mode("floor");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kUsage);
    EXPECT_NE(std::string(e.what()).find("scene, source or in-place"), std::string::npos);
  }
}

// A posture that does not fit the picture even where the target stood (arms raised wide in a
// tight frame) is not the path's fault: no turn, no shortened stride.
TEST(Placement, ArmsRaisedBeyondATightFrameTurnNobody) {
  const TrackedVideo target = scene_target(camera(360, 640, 560, 0), 0, -1.5f, -3.5f);
  PoseSequence raise = walk(target, {0, 0}, 3);  // in place, as a dumbbell raise
  for (int64_t t = 10; t < raise.frames; ++t)
    for (int j : {h36m::kLWrist, h36m::kRWrist}) {
      Eigen::Vector3f w = raise.at(t, j);
      w.x() *= 6, w.y() = raise.at(t, h36m::kThorax).y();  // out to the sides, at shoulder height
      raise.set(t, j, w);
    }
  ASSERT_GT(check(raise, target).first, 30) << "the raise itself leaves the picture";
  const Placement scene = place_motion(raise, target, 0, RootMode::kScene, no_planting());
  EXPECT_EQ(scene.planned_turn_deg, 0);
  EXPECT_EQ(scene.max_turn_deg, 0);
  EXPECT_EQ(scene.scale, 1);
}

// The lifted body's projection is not the picture's (BlazePose's world landmarks have their own
// proportions): the projected bones take the lengths the tracked pixels show at the start posture,
// so frame 0 is the person as the picture shows her and every frame keeps her proportions.
TEST(Placement, TheProjectedBonesTakeTheTrackedProportions) {
  TrackedVideo target = scene_target(camera(480, 640, 700, 10), 0, -1.4f, -3.0f);
  // The picture shows longer shins and a higher head than the lift (as on UBC-Fashion A).
  auto& k = *target.joints[4];
  for (int j : {h36m::kRAnkle, h36m::kLAnkle}) k.px[j].y() += 30;
  k.px[h36m::kHeadTop].y() -= 15;
  k.visibility[h36m::kRWrist] = 0.3f;  // unseen: its bone keeps the lift's length
  k.px[h36m::kRWrist].x() += 40;
  const std::array<float, 17> r = image_bone_ratios(target, 4);
  EXPECT_GT(r[h36m::kRAnkle], 1.1f);
  EXPECT_GT(r[h36m::kHeadTop], 1.1f);
  EXPECT_EQ(r[h36m::kRWrist], 1.0f);
  EXPECT_NEAR(r[h36m::kLShoulder], 1.0f, 0.1f);  // (relative to the similarity's scale, which the legs raise)
  const double before = start_image_residual_px(target, 4, false), after = start_image_residual_px(target, 4, true);
  EXPECT_GT(before, 3);
  EXPECT_LT(after, 0.5 * before);
  // Every projected frame: the shin as long as the picture's, relative to the thigh.
  const PoseSequence still = walk(target, {0, 0}, 1);
  const ProjectedMotion m = project_into(still, target, 4, 25);
  for (const appearance::BodyKeypoints& q : m.joints) {
    const double shin = (q.px[h36m::kRAnkle] - q.px[h36m::kRKnee]).norm(), thigh = (q.px[h36m::kRKnee] - q.px[h36m::kRHip]).norm();
    EXPECT_NEAR(shin / thigh, (k.px[h36m::kRAnkle] - k.px[h36m::kRKnee]).norm() / (k.px[h36m::kRKnee] - k.px[h36m::kRHip]).norm(), 0.03);
  }
  target.joints[2].reset();
  EXPECT_THROW(image_bone_ratios(target, 2), Error);
}

}  // namespace
}  // namespace reenact::pipeline
