// The shipped appearance model (models/appearance/default.pt): loads, renders the person it was
// trained on in a pose of a later frame — alpha where the body is and nowhere else, the top in the
// colour of the real one — and rejects a crop of another size; bf16 renders what float32 renders.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/person_crop.h"
#include "appearance/renderer.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"
#include "io/video/video_reader.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/tracker.h"
#include "tests/support/test_support.h"

namespace reenact::appearance {
namespace {

struct PosedCrop {
  cv::Mat crop;
  BodyKeypoints joints;  // crop px
};

// Frame `index` of the aerobics clip, cropped around its BlazePose body.
PosedCrop posed_frame(int64_t index, int size) {
  io::VideoReader reader(test::data_file("videos/romp_sample_video2_aerobics.mp4"));
  reader.seek_frame(index);
  io::Frame f;
  EXPECT_TRUE(reader.read(f));
  pose::TrackerOptions t;
  t.segmentation = false;
  pose::PoseTracker tracker(t, pose::PoseModels::load(pose::default_models_dir(), pose::LandmarkModelKind::kFull));
  const pose::FramePose p = tracker.process(f);
  EXPECT_TRUE(p.found);
  std::array<Eigen::Vector2f, 33> px;
  for (int j = 0; j < 33; ++j) px[j] = p.landmarks.body[j].image_px.head<2>();
  BodyKeypoints kp;
  kp.px = pose::h36m_from_blazepose(px);
  kp.visibility.fill(1);
  const CropBox box = crop_box_for(kp, {});
  return {crop_image(f.bgr, box, size), to_crop(kp, box, size)};
}

TEST(ShippedAppearanceModel, RendersThePersonInANewPose) {
  auto model = std::make_shared<AppearanceModel>(load_appearance_model(default_appearance_model_path()));
  ASSERT_EQ(model->resolution(), 128);
  ASSERT_FALSE(model->trained_on.empty());
  EXPECT_EQ(model->trained_on[0], "romp_sample_video2_aerobics.mp4");
  EXPECT_TRUE(model->options.network.warp_appearance);  // warp.yaml: the render below goes through the part warp
  const PosedCrop reference = posed_frame(10, 128), later = posed_frame(280, 128);  // 280: held out
  Renderer renderer(model);
  renderer.set_appearance({reference.crop}, {reference.joints});
  const RenderedCrop r = renderer.render({later.joints}).at(0);
  // Alpha: on the torso (between hips and shoulders) and not in the corners.
  using namespace reenact::h36m;
  const Eigen::Vector2f torso = (later.joints.px[kThorax] + later.joints.px[kPelvis]) / 2;
  EXPECT_GT(r.alpha.at<uint8_t>(int(torso.y()), int(torso.x())), 200);
  for (const cv::Point c : {cv::Point(2, 2), cv::Point(125, 2), cv::Point(2, 125), cv::Point(125, 125)})
    EXPECT_LT(r.alpha.at<uint8_t>(c), 30) << c;
  // The rendered chest has the colour of the real one in the held-out frame (a pink top).
  const Eigen::Vector2f chest = later.joints.px[kSpine] * 0.4f + later.joints.px[kThorax] * 0.6f;
  const cv::Rect patch(int(chest.x()) - 2, int(chest.y()) - 2, 5, 5);
  const cv::Scalar rendered = cv::mean(r.bgr(patch)), real = cv::mean(later.crop(patch));
  EXPECT_LT(cv::norm(rendered - real), 60) << rendered << " vs " << real;
  // Another crop size is a model error naming the fix.
  try {
    renderer.set_appearance({cv::Mat(256, 256, CV_8UC3, cv::Scalar::all(0))}, {reference.joints});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("--size 128"), std::string::npos) << e.what();
  }
}

// The bf16 path (a bf16 NHWC copy of the network) draws the same picture as float32 to within a few
// grey levels, alpha included, on real poses of the held-out part of the clip. Runs on any CPU: where
// bf16 is not native, oneDNN or ATen emulate it (slowly; kAuto would not choose it there).
TEST(ShippedAppearanceModel, Bf16RendersWhatFloat32Renders) {
  auto model = std::make_shared<AppearanceModel>(load_appearance_model(default_appearance_model_path()));
  const PosedCrop reference = posed_frame(10, 128);
  std::vector<BodyKeypoints> poses;
  for (int64_t f : {250, 270, 290}) poses.push_back(posed_frame(f, 128).joints);
  Renderer fp32(model, RenderPrecision::kFloat32), bf16(model, RenderPrecision::kBFloat16);
  EXPECT_EQ(fp32.precision(), RenderPrecision::kFloat32);
  EXPECT_EQ(bf16.precision(), RenderPrecision::kBFloat16);
  EXPECT_EQ(Renderer(model).precision(),
            cpu_has_native_bf16() ? RenderPrecision::kBFloat16 : RenderPrecision::kFloat32);
  fp32.set_appearance({reference.crop}, {reference.joints});
  bf16.set_appearance({reference.crop}, {reference.joints});
  const std::vector<RenderedCrop> a = fp32.render(poses), b = bf16.render(poses, 2);  // 2: a batch of 2 and of 1
  ASSERT_EQ(b.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    cv::Mat d, da;
    cv::absdiff(a[i].bgr, b[i].bgr, d);
    cv::absdiff(a[i].alpha, b[i].alpha, da);
    double max_d = 0, max_da = 0;
    cv::minMaxLoc(d.reshape(1), nullptr, &max_d);
    cv::minMaxLoc(da, nullptr, &max_da);
    const double mean_d = cv::mean(d.reshape(1))[0];
    EXPECT_LT(mean_d, 1.0) << "pose " << i;  // grey levels of 255; measured 0.22
    EXPECT_LT(max_d, 12) << "pose " << i;  // measured 2
    EXPECT_LT(cv::mean(da)[0], 1.0) << "pose " << i;
    EXPECT_GT(cv::mean(d.reshape(1))[0] + max_d, 0) << "pose " << i << ": bf16 gave the float32 bits, no bf16 ran";
    RecordProperty("pose" + std::to_string(i) + "_mean_max_alpha_max",
                   std::to_string(mean_d) + " " + std::to_string(max_d) + " " + std::to_string(max_da));
    std::printf("pose %zu: |bf16 - fp32| BGR mean %.3f max %.0f, alpha max %.0f\n", i, mean_d, max_d, max_da);
  }
  EXPECT_THROW(parse_render_precision("fp16"), Error);
  EXPECT_EQ(parse_render_precision("bf16"), RenderPrecision::kBFloat16);
  EXPECT_EQ(render_precision_name(parse_render_precision("auto")), "auto");
}

}  // namespace
}  // namespace reenact::appearance
