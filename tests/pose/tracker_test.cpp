// The whole pose stage on the real videos of ../shared/data: a pose on most frames, no NaN, left and
// right never swapped between consecutive frames, a 3D skeleton with stable bone lengths, and
// agreement with MoveNet-thunder on the COCO-17 joints. Prints the per-video table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "io/video/video_reader.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/pose_config.h"
#include "pose/pose_track.h"
#include "tests/support/test_support.h"

namespace reenact::pose {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<const PoseModels> models() {
  static const auto m = PoseModels::load(default_models_dir(), LandmarkModelKind::kFull);
  return m;
}

struct VideoCase {
  std::string file;
  double min_pose_fraction;  // the person is fully in the picture on about this share of frames
};

void PrintTo(const VideoCase& c, std::ostream* os) { *os << c.file; }

class TrackerOnVideo : public ::testing::TestWithParam<VideoCase> {};

TEST_P(TrackerOnVideo, PosesAreCompleteFiniteConsistentAndStable) {
  const std::string path = test::data_file("videos/" + GetParam().file);
  io::VideoReader reader(path);
  TrackerOptions options;
  options.segmentation = false;
  PoseTracker tracker(options, models());
  std::vector<FramePose> frames;
  for (io::Frame f; reader.read(f);) frames.push_back(tracker.process(f));
  const PoseTrack track = assemble_track(std::move(frames), reader.frame_width(), reader.frame_height(),
                                         reader.info().fps.value(), path, {});
  const double fraction = static_cast<double>(track.found()) / track.frames.size();
  EXPECT_GE(fraction, GetParam().min_pose_fraction);
  int swaps = 0;
  const FramePose* previous = nullptr;
  for (const FramePose& f : track.frames) {
    if (!f.found) {
      previous = nullptr;
      continue;
    }
    for (const auto& l : f.landmarks.body) ASSERT_TRUE(l.image_px.allFinite());
    for (const auto& w : f.landmarks.world_m) ASSERT_TRUE(w.allFinite());
    if (previous) {  // left/right swap: the hip axis turning over by more than 120 deg in one frame
      auto across = [](const FramePose& p) {
        return Eigen::Vector3f(p.landmarks.world_m[blazepose::kLHip] - p.landmarks.world_m[blazepose::kRHip]).normalized();
      };
      swaps += across(f).dot(across(*previous)) < -0.5f;
    }
    previous = &f;
  }
  EXPECT_EQ(swaps, 0);
  for (const float v : track.body.xyz) ASSERT_TRUE(std::isfinite(v));
  // Bone-length stability of the lifted 3D skeleton: coefficient of variation per bone.
  double cv_sum = 0, cv_max = 0;
  for (const auto& [p, c] : track.body.skeleton.bones()) {
    double s = 0, sq = 0;
    int n = 0;
    for (int64_t t = 0; t < track.body.frames; ++t) {
      if (!track.body.is_valid(t)) continue;
      const double l = (track.body.at(t, c) - track.body.at(t, p)).norm();
      s += l, sq += l * l, ++n;
    }
    const double mean = s / n, cv = std::sqrt(std::max(sq / n - mean * mean, 0.0)) / mean;
    cv_sum += cv, cv_max = std::max(cv_max, cv);
  }
  const double cv_mean = cv_sum / track.body.skeleton.bones().size();
  EXPECT_LT(cv_mean, 0.15);
  std::printf("| %s | %zu | %.1f %% | %d | %.3f | %.3f |\n", GetParam().file.c_str(), track.frames.size(),
              100 * fraction, swaps, cv_mean, cv_max);
}

// Thresholds: the person is in full view on (nearly) every frame of these clips, except the
// side-view walk, which enters and leaves the picture: about a quarter of its frames show half
// a person or none, which the detector does not pick up (measured: pose on 76 % of frames).
INSTANTIATE_TEST_SUITE_P(SharedData, TrackerOnVideo,
                         ::testing::Values(VideoCase{"romp_sample_video2_aerobics.mp4", 0.95},
                                           VideoCase{"sports2d_demo4_walk_sideview.mp4", 0.70},
                                           VideoCase{"sports2d_demo5_dumbbell_lateral_raise.mp4", 0.95},
                                           VideoCase{"ubc_fashion/91-3003CN5S.mp4", 0.95},
                                           VideoCase{"ubc_fashion/91BjuE6irxS.mp4", 0.95},
                                           VideoCase{"musepose_dance.mp4", 0.95},
                                           VideoCase{"openpose_video.avi", 0.95}),
                         [](const auto& info) {
                           std::string n = fs::path(info.param.file).stem().string();
                           for (char& c : n) if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// MoveNet-thunder on the ROI's axis-aligned square against BlazePose-full on the COCO-17 joints.
TEST(TrackerVsMoveNet, CocoJointsAgreeOnRealImages) {
  const GraphModel movenet = load_pose_model(default_models_dir(), "movenet-thunder");
  // basketball1: its left half, the fully visible man (the detector, biased to one person per
  // window, picks the man on the right, who is cut off by the frame and turned away).
  for (const auto& [image, width] : {std::pair{"messi5.jpg", 0}, std::pair{"basketball1.png", 320}}) {
    const cv::Mat full = cv::imread(std::string("/usr/share/doc/opencv-doc/examples/data/") + image);
    ASSERT_FALSE(full.empty()) << image;
    const cv::Mat bgr = width > 0 ? full(cv::Rect(0, 0, width, full.rows)).clone() : full;
    TrackerOptions options;
    options.smoothing = false;
    options.segmentation = false;
    PoseTracker tracker(options, models());
    io::Frame frame{bgr, 0.0, 0};
    FramePose pose = tracker.process(frame);
    ASSERT_TRUE(pose.found) << image;
    pose = tracker.process(io::Frame{bgr, 0.04, 1});  // second pass on the landmark ROI (tighter crop)
    ASSERT_TRUE(pose.found) << image;
    // A square around BlazePose's landmarks (1.2x their extent), inside the image, so that
    // MoveNet sees the same person.
    Eigen::Vector2f lo(1e9f, 1e9f), hi(-1e9f, -1e9f);
    for (const auto& l : pose.landmarks.body) lo = lo.cwiseMin(l.image_px.head<2>()), hi = hi.cwiseMax(l.image_px.head<2>());
    const Eigen::Vector2f centre = 0.5f * (lo + hi);
    const int side = std::min({static_cast<int>(1.2f * (hi - lo).maxCoeff()), bgr.cols, bgr.rows});
    const int x0 = std::clamp(static_cast<int>(centre.x()) - side / 2, 0, bgr.cols - side);
    const int y0 = std::clamp(static_cast<int>(centre.y()) - side / 2, 0, bgr.rows - side);
    cv::Mat square, rgb;
    cv::resize(bgr(cv::Rect(x0, y0, side, side)), square, cv::Size(256, 256), 0, 0, cv::INTER_LINEAR);
    cv::cvtColor(square, rgb, cv::COLOR_BGR2RGB);
    std::vector<int32_t> input(rgb.data, rgb.data + 256 * 256 * 3);
    const auto out = movenet.run({HostTensor::from_ints({1, 256, 256, 3}, input)});
    const std::vector<float>& yxs = out.at(0).floats;  // [1, 1, 17, 3] = (y, x, score), normalised
    const auto& body = pose.landmarks.body;
    const float torso = (0.5f * (body[11].image_px + body[12].image_px) - 0.5f * (body[23].image_px + body[24].image_px)).head<2>().norm();
    std::vector<float> d;
    for (int k = 0; k < 17; ++k) {
      const Eigen::Vector2f m(x0 + yxs[k * 3 + 1] * side, y0 + yxs[k * 3] * side);
      d.push_back((m - body[kBlazePoseFromCoco[k]].image_px.head<2>()).norm() / torso);
    }
    std::nth_element(d.begin(), d.begin() + 8, d.end());
    std::printf("MoveNet-thunder vs BlazePose-full on %s: median distance %.3f torso lengths\n", image, d[8]);
    EXPECT_LT(d[8], 0.10) << image;
  }
}

}  // namespace
}  // namespace reenact::pose

namespace reenact::pose {
namespace {

TEST(PoseConfigFile, ShippedDefaultsEqualTheBuiltInOnes) {
  const PoseConfig c = read_pose_config(std::string(REENACT_SOURCE_DIR) + "/configs/pose/default.yaml");
  const TrackerOptions d;
  EXPECT_EQ(c.tracker.min_detection_score, d.min_detection_score);
  EXPECT_EQ(c.tracker.smoothing, d.smoothing);
  EXPECT_EQ(c.tracker.landmark_filter.beta, d.landmark_filter.beta);
  EXPECT_EQ(c.tracker.aux_filter.min_cutoff_hz, d.aux_filter.min_cutoff_hz);
  EXPECT_EQ(c.tracker.world_filter.min_cutoff_hz, d.world_filter.min_cutoff_hz);
  EXPECT_EQ(c.tracker.keep_sides, d.keep_sides);
  EXPECT_EQ(c.tracker.side_override_cost, d.side_override_cost);
  EXPECT_EQ(c.tracker.side_jump_margin, d.side_jump_margin);
  EXPECT_EQ(c.lifting.horizontal_fov_deg, LiftOptions{}.horizontal_fov_deg);
  EXPECT_EQ(c.lifting.estimate_focal, LiftOptions{}.estimate_focal);
}

TEST(PoseConfigFile, BadKeysAndValuesNameTheField) {
  test::TempDir tmp;
  auto expect_error = [&](const std::string& yaml, const std::string& part) {
    const std::string path = tmp.file("p.yaml");
    std::ofstream(path) << yaml;
    try {
      read_pose_config(path);
      FAIL() << yaml;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kConfig);
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error("smoothing:\n  landmarks:\n    min_cuttoff_hz: 1\n", "min_cuttoff_hz");
  expect_error("tracker:\n  min_pose_score: 2\n", "min_pose_score");
  expect_error("lifting:\n  horizontal_fov_deg: 500\n", "horizontal_fov_deg");
  expect_error("trackr: {}\n", "trackr");
  expect_error("lifting:\n  estimate_focal: sometimes\n", "estimate_focal");
  expect_error("tracker:\n  side_override_cost: 0\n", "side_override_cost");
}

}  // namespace
}  // namespace reenact::pose

namespace reenact::pose {
namespace {

// OpenCV's vtest.avi is PETS 2009 S2L1 View_001 (same scene, 768x576, 795 frames), a calibrated
// camera 7 m up, looking 16.5° down. From its published projection matrix (derived in
// bench/focal_check.cpp): fx = 1185.0 px, world up in camera axes (x right, y down, z away):
const Eigen::Vector3d kPetsUp(-0.05165, -0.95751, -0.28372);
constexpr double kPetsFocal = 1185.0;

TEST(PetsCalibration, FocalLengthAndUpFromTheWalkMatchThePublishedCalibration) {
  io::VideoReader reader(test::vtest_avi());
  TrackerOptions options;
  options.segmentation = false;
  PoseTracker tracker(options, models());
  std::vector<FramePose> frames;
  for (io::Frame f; reader.read(f);) frames.push_back(tracker.process(f));
  const PoseTrack track = assemble_track(std::move(frames), reader.frame_width(), reader.frame_height(),
                                         reader.info().fps.value(), test::vtest_avi(), {});
  const LiftedCamera& cam = track.camera;
  const Eigen::Vector3d up = cam.up_from_camera.transpose() * Eigen::Vector3d::UnitY();
  const double up_error = std::acos(std::clamp(up.dot(kPetsUp.normalized()), -1.0, 1.0)) * 180 / M_PI;
  std::printf("focal %.0f px (%s; 68%% %.0f-%.0f), calibration %.0f: %+.1f %%; up %.1f deg off\n", cam.focal_px,
              cam.focal_source.c_str(), cam.focal_estimate.low_px, cam.focal_estimate.high_px, kPetsFocal,
              100 * (cam.focal_px / kPetsFocal - 1), up_error);
  EXPECT_EQ(cam.focal_source, "floor") << cam.focal_estimate.note;
  EXPECT_NEAR(cam.focal_px / kPetsFocal, 1.0, 0.12);  // the 60° default is 44 % short
  EXPECT_LT(up_error, 5.0);                           // 9° with the 60° default
}

}  // namespace
}  // namespace reenact::pose
