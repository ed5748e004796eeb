// Resampling and the canonical frame on real mocap: durations kept, transforms exact both ways,
// canonical poses face +z at the reference frame with the floor at y = 0.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "io/mocap/bvh.h"
#include "io/core/error.h"
#include "io/core/motion.h"
#include "io/mocap/rig_mapping.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

PoseSequence body(const std::string& rel, double fps = 0) {
  io::BvhOptions o;
  o.fps = fps;
  const PoseSequence rig = io::read_bvh(test::data_file(rel), o);
  return io::map_to_h36m(rig, io::find_rig_mapping(rig.skeleton));
}

TEST(Resample, KeepsDurationAndHitsSourceFrames) {
  const PoseSequence s = body("cmu_mocap/bvh_cgspeed/131_01.bvh");  // 120 fps, 994 frames
  const PoseSequence r = resample(s, 25.0);
  const double source_s = (s.frames - 1) / s.fps, out_s = (r.frames - 1) / r.fps;
  EXPECT_LE(source_s - out_s, 1.0 / 25.0);
  EXPECT_GE(source_s - out_s, 0.0);
  EXPECT_EQ(r.frames, 207);  // floor(993 / 120 * 25) + 1
  // 120 / 25 = 4.8: output frame 5 is source frame 24 exactly; frame 1 is 4.8 -> 0.2 a + 0.8 b.
  for (int j = 0; j < 17; ++j) {
    EXPECT_TRUE(r.at(5, j).isApprox(s.at(24, j), 1e-6f));
    EXPECT_TRUE(r.at(1, j).isApprox(0.2f * s.at(4, j) + 0.8f * s.at(5, j), 1e-5f));
  }
  EXPECT_THROW(resample(s, 0.0), Error);
}

TEST(Resample, SalsaAtItsTrueRateLastsTwiceAsLong) {
  const PoseSequence claimed = body("cmu_mocap/bvh_salsa_60_61/60_01_scaled.bvh");
  const PoseSequence real = body("cmu_mocap/bvh_salsa_60_61/60_01_scaled.bvh", 60.0);
  EXPECT_NEAR(real.duration_s(), 2.0 * claimed.duration_s(), 0.05);
  EXPECT_NEAR(resample(real, 25.0).duration_s(), real.duration_s(), 0.05);
}

TEST(Resample, InvalidFramesStayInvalid) {
  PoseSequence s(Skeleton::h36m17(), 10.0, 5);
  s.valid = {1, 1, 0, 1, 1};
  const PoseSequence r = resample(s, 20.0);  // times 0, .05, ..., .4
  ASSERT_EQ(r.frames, 9);
  const std::vector<uint8_t> expected = {1, 1, 1, 0, 0, 0, 1, 1, 1};
  EXPECT_EQ(r.valid, expected);
}

TEST(Canonical, ReferenceFrameFacesPlusZOnTheFloorAtReferenceSize) {
  for (const char* rel : {"cmu_mocap/bvh_cgspeed/01_01.bvh", "cmu_mocap/bvh_iclone_ccrig/005_02.bvh",
                          "bandai_namco/dataset-1/data/dataset-1_walk-left_happy_001.bvh"}) {
    SCOPED_TRACE(rel);
    const PoseSequence s = resample(body(rel), 25.0);
    for (int64_t t0 : {int64_t{0}, s.frames / 2}) {
      const CanonicalTransform c = canonical_transform(s, t0, {});
      const PoseSequence k = apply(c, s);
      EXPECT_NEAR(k.at(t0, h36m::kPelvis).x(), 0.0f, 1e-5);
      EXPECT_NEAR(k.at(t0, h36m::kPelvis).z(), 0.0f, 1e-5);
      EXPECT_NEAR(facing_heading_rad(k, t0), 0.0f, 1e-4);
      EXPECT_NEAR(median_stature_m(k), 1.70f, 1e-3);
      EXPECT_NEAR(floor_height_m(k), 0.0f, 1e-4);
      // Pelvis of a standing or walking person: about half its stature above the floor.
      EXPECT_GT(k.at(t0, h36m::kPelvis).y(), 0.6f);
      EXPECT_LT(k.at(t0, h36m::kPelvis).y(), 1.1f);
      // Inverse gets the world back.
      const PoseSequence back = apply(c.inverse(), k);
      for (int64_t t = 0; t < s.frames; t += 7)
        for (int j = 0; j < 17; ++j) ASSERT_TRUE(back.at(t, j).isApprox(s.at(t, j), 1e-4f));
    }
  }
}

TEST(Canonical, HandComputedTransform) {
  CanonicalTransform c;
  c.origin = {1, 0, 2};
  c.heading_rad = static_cast<float>(M_PI / 2);  // facing +x
  c.scale = 2.0f;
  // A point 1 m in front (+x) of the origin lands 2 m along +z.
  EXPECT_TRUE(c.apply({2, 0, 2}).isApprox(Eigen::Vector3f(0, 0, 2), 1e-6f));
  EXPECT_TRUE(c.inverse().apply({0, 0, 2}).isApprox(Eigen::Vector3f(2, 0, 2), 1e-6f));
  CanonicalOptions absolute;
  absolute.mode = CanonicalOptions::Mode::kAbsolute;
  const PoseSequence s = body("cmu_mocap/bvh_cgspeed/01_01.bvh");
  const PoseSequence same = apply(canonical_transform(s, 3, absolute), s);
  EXPECT_EQ(same.xyz, s.xyz);
  CanonicalOptions bad;
  bad.reference_stature_m = 17;
  EXPECT_THROW(canonical_transform(s, 0, bad), Error);
  EXPECT_THROW(canonical_transform(s, s.frames, {}), Error);
}

}  // namespace
}  // namespace reenact
