// Skeleton render: camera maths against hand-computed pixels, name heuristics, and a real rendered
// and decoded video of a hand-built H36M-17 figure walking 2 m along +x.
#include "pipeline/render/skeleton_render.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

using Eigen::Vector2f;
using Eigen::Vector3f;

// A standing H36M-17 figure facing +z (so its left is +x), metres, y up, feet near the floor.
std::vector<Vector3f> standing_figure() {
  return {{0, 0.95f, 0},       {-0.12f, 0.95f, 0},  {-0.12f, 0.52f, 0.02f}, {-0.12f, 0.08f, 0},
          {0.12f, 0.95f, 0},   {0.12f, 0.52f, 0.02f}, {0.12f, 0.08f, 0},    {0, 1.18f, 0},
          {0, 1.42f, 0},       {0, 1.55f, 0.05f},   {0, 1.72f, 0},          {0.18f, 1.42f, 0},
          {0.22f, 1.15f, 0},   {0.24f, 0.9f, 0.05f}, {-0.18f, 1.42f, 0},    {-0.22f, 1.15f, 0},
          {-0.24f, 0.9f, 0.05f}};
}

// The figure walking (sliding) 2 m along +x over 50 frames at 25 fps, turned by yaw_deg about y.
PoseSequence walk(double yaw_deg = 0, int64_t frames = 50) {
  PoseSequence seq(Skeleton::h36m17(), 25.0, frames);
  const Eigen::Matrix3f yaw = Eigen::AngleAxisf(static_cast<float>(yaw_deg * M_PI / 180), Vector3f::UnitY()).matrix();
  const auto figure = standing_figure();
  for (int64_t t = 0; t < frames; ++t)
    for (int j = 0; j < seq.joints(); ++j)
      seq.set(t, j, yaw * (figure[j] + Vector3f(2.0f * t / (frames - 1), 0, 0)));
  seq.action = "walk";
  seq.source = "/data/hand_built_walk.npz";
  return seq;
}

// Skeleton pixels are the saturated ones (blue left, red right); grid, trail, shadow and text are grey.
// The top band holding the text line and colour key is left out.
bool is_limb(const cv::Vec3b& p) {
  return std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60;
}
struct LimbPixels {
  int count = 0;
  double mean_x = 0;
};
LimbPixels limb_pixels(const cv::Mat& bgr) {
  LimbPixels out;
  for (int y = static_cast<int>(0.07 * bgr.rows); y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      if (is_limb(bgr.at<cv::Vec3b>(y, x))) ++out.count, out.mean_x += x;
  if (out.count > 0) out.mean_x /= out.count;
  return out;
}

void expect_near(const Vector2f& got, const Vector2f& want) {
  EXPECT_NEAR(got.x(), want.x(), 1e-3) << "x";
  EXPECT_NEAR(got.y(), want.y(), 1e-3) << "y";
}

TEST(Camera, PointStraightAheadProjectsToTheImageCentre) {
  const Camera cam = Camera::look_at({0, 0, 5}, {0, 0, 0}, 90, 640, 480);
  expect_near(cam.project({0, 0, 0}), {319.5f, 239.5f});
  expect_near(cam.project({0, 0, -20}), {319.5f, 239.5f});
  EXPECT_NEAR(cam.depth({0, 0, 0}), 5.0f, 1e-5);
  EXPECT_NEAR(cam.depth({0, 0, 7}), -2.0f, 1e-5);
}

TEST(Camera, KnownOffsetsProjectToHandComputedPixels) {
  // fov 90 on 480 rows: focal = 240 / tan(45) = 240 px; 1 m at 5 m is 48 px, at 10 m 24 px; y grows down.
  const Camera cam = Camera::look_at({0, 0, 5}, {0, 0, 0}, 90, 640, 480);
  EXPECT_NEAR(cam.focal_px, 240.0f, 1e-3);
  expect_near(cam.project({1, 0, 0}), {367.5f, 239.5f});
  expect_near(cam.project({0, 1, 0}), {319.5f, 191.5f});
  expect_near(cam.project({1, 1, -5}), {343.5f, 215.5f});
  // Camera on +x looking at the origin: its right is -z. fov 60: focal = 240 / tan(30) = 415.692 px.
  const Camera side = Camera::look_at({3, 0, 0}, {0, 0, 0}, 60, 640, 480);
  expect_near(side.project({0, 0, -1}), {319.5f + 415.692f / 3, 239.5f});
  expect_near(side.project({0, -0.5f, 0}), {319.5f, 239.5f + 415.692f * 0.5f / 3});
}

TEST(Camera, FrameMotionKeepsEveryJointInsideTheMarginAndFillsTheImage) {
  for (double yaw : {0.0, 37.0, 90.0})
    for (double elevation : {-20.0, 0.0, 15.0, 60.0})
      for (double azimuth : {double(NAN), 10.0, 135.0}) {
        const PoseSequence seq = walk(yaw);
        RenderOptions o;
        o.elevation_deg = elevation, o.azimuth_deg = azimuth, o.width = 640, o.height = 360;
        const Camera cam = frame_motion(seq, o);
        Vector2f lo(1e9f, 1e9f), hi(-1e9f, -1e9f);
        for (int64_t t = 0; t < seq.frames; ++t)
          for (int j = 0; j < seq.joints(); ++j) {
            ASSERT_GT(cam.depth(seq.at(t, j)), 0.1f);
            const Vector2f p = cam.project(seq.at(t, j));
            lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
          }
        // The margin edges are 0.1 W - 0.5 and 0.9 W - 0.5: OpenCV puts integer coordinates at pixel centres.
        SCOPED_TRACE("yaw " + std::to_string(yaw) + " elevation " + std::to_string(elevation));
        EXPECT_GE(lo.x(), 0.1f * 640 - 0.55f);
        EXPECT_LE(hi.x(), 0.9f * 640 - 0.45f);
        EXPECT_GE(lo.y(), 0.1f * 360 - 0.55f);
        EXPECT_LE(hi.y(), 0.9f * 360 - 0.45f);
        // Framed tightly: the motion reaches the margin in one direction, centred in both.
        EXPECT_TRUE(hi.x() - lo.x() > 0.8f * 640 - 2 || hi.y() - lo.y() > 0.8f * 360 - 2) << (hi - lo).transpose();
        EXPECT_NEAR((lo.x() + hi.x()) / 2, 319.5f, 3.0f);
        EXPECT_NEAR((lo.y() + hi.y()) / 2, 179.5f, 3.0f);
      }
}

TEST(Camera, AutomaticAzimuthLooksAtTheFrontAndTurnsWithThePerson) {
  // Facing +z: the camera goes on +z (azimuth 0); turned to face -x: azimuth -90.
  EXPECT_NEAR(facing_azimuth_deg(walk(0)), 0.0, 1e-3);
  EXPECT_NEAR(facing_azimuth_deg(walk(-90)), -90.0, 1e-3);
  RenderOptions o;
  EXPECT_NEAR(frame_motion(walk(0), o).azimuth_deg - frame_motion(walk(-90), o).azimuth_deg, 90.0, 1e-3);
  // The front view mirrors: the left hip (+x) is on the image's right.
  const Camera cam = frame_motion(walk(0), o);
  EXPECT_GT(cam.project(walk(0).at(0, h36m::kLHip)).x(), cam.project(walk(0).at(0, h36m::kRHip)).x());
}

TEST(Camera, FacingOfAMocapRigFromItsNamesAndOfANamelessOneFromItsShape) {
  // Mixamo-like names, the person facing +x, so its left is -z.
  Skeleton rig("rig", {"mixamorig:Hips", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:RightUpLeg",
                       "mixamorig:RightLeg", "mixamorig:Spine", "mixamorig:Head"},
               {-1, 0, 1, 0, 3, 0, 5});
  PoseSequence seq(rig, 30.0, 3);
  const std::vector<Vector3f> pose = {{0, 1, 0}, {0, 1, -0.1f}, {0.05f, 0.5f, -0.1f}, {0, 1, 0.1f},
                                      {-0.05f, 0.5f, 0.1f}, {0, 1.4f, 0}, {0, 1.7f, 0}};
  for (int64_t t = 0; t < 3; ++t)
    for (int j = 0; j < 7; ++j) seq.set(t, j, pose[j]);
  EXPECT_NEAR(facing_azimuth_deg(seq), 90.0, 1e-3);
  // No side names: a body wide along x and thin along z faces +-z; the sign is chosen towards +z.
  PoseSequence blob(Skeleton("blob", {"a", "b", "c", "d"}, {-1, 0, 0, 0}), 30.0, 1);
  const std::vector<Vector3f> wide = {{0, 1, 0}, {-0.4f, 1, 0.02f}, {0.4f, 1, -0.02f}, {0, 1.6f, 0.05f}};
  for (int j = 0; j < 4; ++j) blob.set(0, j, wide[j]);
  EXPECT_NEAR(std::abs(facing_azimuth_deg(blob)), 0.0, 5.0);
}

TEST(SkeletonRender, BodySideFromJointNamesOfCommonRigs) {
  for (const char* left : {"l_hip", "LeftUpLeg", "mixamorig:LeftHand", "Bip01 L Thigh", "thigh_l", "lfemur",
                           "lhipjoint", "lShldr", "LHip", "left_ankle", "L_Knee", "LEFT_WRIST"})
    EXPECT_EQ(body_side(left), BodySide::kLeft) << left;
  for (const char* right : {"r_wrist", "RightArm", "mixamorig:RightToeBase", "Bip01 R Foot", "hand_r", "rradius",
                            "rShin", "RKnee", "right_shoulder"})
    EXPECT_EQ(body_side(right), BodySide::kRight) << right;
  for (const char* centre : {"pelvis", "lowerback", "lowerneck", "root", "Spine1", "Hips", "head_top", "thorax",
                             "LowerBack", "neck_nose"})
    EXPECT_EQ(body_side(centre), BodySide::kCentre) << centre;
}

TEST(SkeletonRender, JointsWithoutASideInheritTheirParents) {
  Skeleton rig("rig", {"root", "lfemur", "ltibia", "end_site", "spine", "head"}, {-1, 0, 1, 2, 0, 4});
  const std::vector<BodySide> want = {BodySide::kCentre, BodySide::kLeft, BodySide::kLeft,
                                      BodySide::kLeft, BodySide::kCentre, BodySide::kCentre};
  EXPECT_EQ(body_sides(rig), want);
  const std::vector<BodySide> h36m = body_sides(Skeleton::h36m17());
  EXPECT_EQ(h36m[h36m::kLElbow], BodySide::kLeft);
  EXPECT_EQ(h36m[h36m::kRKnee], BodySide::kRight);
  EXPECT_EQ(h36m[h36m::kSpine], BodySide::kCentre);
}

TEST(SkeletonRender, VideoFrameRateIsExact) {
  auto rate = [](double fps) { return video_frame_rate(fps).str(); };
  EXPECT_EQ(rate(25), "25/1");
  EXPECT_EQ(rate(30), "30/1");
  EXPECT_EQ(rate(120), "120/1");
  EXPECT_EQ(rate(29.97), "30000/1001");
  EXPECT_EQ(rate(30000.0 / 1001), "30000/1001");
  EXPECT_EQ(rate(59.94), "60000/1001");
  EXPECT_EQ(rate(23.976), "24000/1001");
  EXPECT_EQ(rate(12.5), "25/2");
  EXPECT_EQ(rate(7.3), "73/10");
}

// One rendered and decoded video shared by the output checks: the walk, 640x480, frame 20 without a pose.
class SkeletonRenderVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    seq_ = new PoseSequence(walk());
    seq_->valid.assign(seq_->frames, 1);
    seq_->valid[kNoPose] = 0;
    options_.width = 640, options_.height = 480;
    dir_ = new test::TempDir;
    path_ = dir_->file("walk.mp4");
    render_video(*seq_, path_, options_, [](int64_t done, int64_t total) {
      EXPECT_EQ(total, 50);
      progress_calls_ = done;
    });
    io::VideoReader reader(path_);
    fps_ = reader.info().fps;
    frames_ = new std::vector<cv::Mat>;
    for (io::Frame f; reader.read(f);) frames_->push_back(f.bgr.clone());
  }
  static void TearDownTestSuite() {
    delete frames_, delete dir_, delete seq_;
  }
  static constexpr int64_t kNoPose = 20;
  static inline PoseSequence* seq_ = nullptr;
  static inline RenderOptions options_;
  static inline test::TempDir* dir_ = nullptr;
  static inline std::string path_;
  static inline io::Rational fps_;
  static inline std::vector<cv::Mat>* frames_ = nullptr;
  static inline int64_t progress_calls_ = 0;
};

TEST_F(SkeletonRenderVideo, DecodesTo50FramesAt25fpsOfTheRequestedSize) {
  EXPECT_TRUE(std::filesystem::exists(path_));
  EXPECT_FALSE(std::filesystem::exists(path_ + ".part"));
  EXPECT_EQ(progress_calls_, 50);
  EXPECT_EQ(fps_.str(), "25/1");
  ASSERT_EQ(frames_->size(), 50u);
  EXPECT_EQ((*frames_)[0].cols, 640);
  EXPECT_EQ((*frames_)[0].rows, 480);
}

TEST_F(SkeletonRenderVideo, FigureMovesLeftToRightAcrossTheFrame) {
  ASSERT_EQ(frames_->size(), 50u);
  double previous = -1;
  for (int64_t t = 0; t < 50; t += 7) {
    if (t == kNoPose) continue;
    const LimbPixels limbs = limb_pixels((*frames_)[t]);
    ASSERT_GT(limbs.count, 500) << "frame " << t;
    EXPECT_GT(limbs.mean_x, previous + 20) << "frame " << t;
    previous = limbs.mean_x;
  }
  EXPECT_LT(limb_pixels((*frames_)[0]).mean_x, 0.35 * 640);
  EXPECT_GT(limb_pixels((*frames_)[49]).mean_x, 0.65 * 640);
}

TEST_F(SkeletonRenderVideo, LeftBonesAreBlueAndRightBonesRed) {
  ASSERT_EQ(frames_->size(), 50u);
  const Camera cam = frame_motion(*seq_, options_);
  for (int64_t t : {0, 25, 49}) {
    auto pixel_at = [&](int a, int b) {
      const Vector2f p = cam.project((seq_->at(t, a) + seq_->at(t, b)) / 2);
      return (*frames_)[t].at<cv::Vec3b>(static_cast<int>(std::lround(p.y())), static_cast<int>(std::lround(p.x())));
    };
    for (auto [a, b] : {std::pair{h36m::kLHip, h36m::kLKnee}, {h36m::kLShoulder, h36m::kLElbow}}) {
      const cv::Vec3b p = pixel_at(a, b);
      EXPECT_GT(p[0], p[2] + 80) << "left bone at frame " << t << ": BGR " << p;
    }
    for (auto [a, b] : {std::pair{h36m::kRHip, h36m::kRKnee}, {h36m::kRShoulder, h36m::kRElbow}}) {
      const cv::Vec3b p = pixel_at(a, b);
      EXPECT_GT(p[2], p[0] + 80) << "right bone at frame " << t << ": BGR " << p;
    }
    const cv::Vec3b spine = pixel_at(h36m::kSpine, h36m::kThorax);
    EXPECT_LT(std::max({spine[0], spine[1], spine[2]}) - std::min({spine[0], spine[1], spine[2]}), 30);
    EXPECT_LT(spine[1], 180) << "centre bones are a visible grey";
  }
}

TEST_F(SkeletonRenderVideo, InvalidFrameShowsNoSkeletonButSaysNoPose) {
  ASSERT_EQ(frames_->size(), 50u);
  EXPECT_EQ(limb_pixels((*frames_)[kNoPose]).count, 0);
  EXPECT_GT(limb_pixels((*frames_)[kNoPose - 1]).count, 500);
  // "no pose" is written in grey in the middle of the picture.
  const cv::Mat centre = (*frames_)[kNoPose](cv::Rect(220, 200, 200, 80));
  cv::Mat gray;
  cv::extractChannel(centre, gray, 1);
  EXPECT_GT(cv::countNonZero(gray < 190), 100);
}

TEST(SkeletonRender, RenderFrameHasTheRequestedSizeAndDrawsAMocapRig) {
  // A CMU-like rig without H36M names still gets coloured sides.
  Skeleton rig("cmu", {"root", "lfemur", "ltibia", "rfemur", "rtibia", "lowerback", "head"}, {-1, 0, 1, 0, 3, 0, 5});
  PoseSequence seq(rig, 120.0, 2);
  const std::vector<Vector3f> pose = {{0, 1, 0},         {0.1f, 0.6f, 0}, {0.1f, 0.1f, 0}, {-0.1f, 0.6f, 0},
                                      {-0.1f, 0.1f, 0}, {0, 1.4f, 0},    {0, 1.7f, 0}};
  for (int64_t t = 0; t < 2; ++t)
    for (int j = 0; j < 7; ++j) seq.set(t, j, pose[j]);
  RenderOptions o;
  o.width = 320, o.height = 240;
  const cv::Mat img = render_frame(seq, 1, frame_motion(seq, o), o);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 320);
  EXPECT_EQ(img.rows, 240);
  int blue = 0, red = 0;
  for (int y = 20; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      blue += p[0] > p[2] + 80, red += p[2] > p[0] + 80;
    }
  EXPECT_GT(blue, 100);
  EXPECT_GT(red, 100);
}

TEST(SkeletonRender, BadOptionsAreConfigErrorsNamingTheField) {
  const std::vector<std::pair<std::string, std::function<void(RenderOptions&)>>> cases = {
      {"render.width", [](RenderOptions& o) { o.width = 0; }},
      {"render.height", [](RenderOptions& o) { o.height = 100000; }},
      {"render.elevation_deg", [](RenderOptions& o) { o.elevation_deg = 90; }},
      {"render.azimuth_deg", [](RenderOptions& o) { o.azimuth_deg = INFINITY; }},
      {"render.fov_deg", [](RenderOptions& o) { o.fov_deg = 0; }},
      {"render.margin", [](RenderOptions& o) { o.margin = 0.5; }},
      {"render.bone_width_m", [](RenderOptions& o) { o.bone_width_m = -1; }},
  };
  test::TempDir dir;
  for (const auto& [field, spoil] : cases) {
    RenderOptions o;
    spoil(o);
    try {
      render_video(walk(), dir.file("bad.mp4"), o);
      ADD_FAILURE() << field << ": no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kConfig) << field;
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.mp4")));
  RenderOptions automatic;
  EXPECT_NO_THROW(automatic.validate());
}

TEST(SkeletonRender, UnwritableOutputIsOutputErrorNamingTheFile) {
  try {
    render_video(walk(), "/nonexistent/folder/walk.mp4", RenderOptions{});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kOutput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/folder/walk.mp4"), std::string::npos) << e.what();
  }
}

TEST(SkeletonRender, EmptySequenceIsInputError) {
  test::TempDir dir;
  PoseSequence empty(Skeleton::h36m17(), 25.0, 0);
  try {
    render_video(empty, dir.file("empty.mp4"), RenderOptions{});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("no frames"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("empty.mp4")));
}

}  // namespace
}  // namespace reenact::pipeline
