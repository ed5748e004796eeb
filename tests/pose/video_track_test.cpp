// pose::track_video, the one pose track of a video: a cached track is the track computed (every
// array, the masks, the reports), its cache key is the settings rather than the file they came
// from, and a caller's frame visitor sees every frame on a miss and on a hit alike.
#include "pose/video_track.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include <opencv2/core.hpp>

#include "io/video/video_reader.h"
#include "pose/pose_config.h"
#include "tests/support/test_support.h"

namespace reenact::pose {
namespace {

const std::string kClip = std::string(REENACT_SOURCE_DIR) + "/demo/target_aerobics.mp4";

TEST(VideoTrack, ACachedTrackIsTheTrackComputedAndTheVisitorSeesEveryFrameBothTimes) {
  test::TempDir tmp;
  setenv("XDG_CACHE_HOME", tmp.path().c_str(), 1);
  TrackOptions o;
  o.masks = true;
  o.max_frames = 40;
  int64_t visited = 0, with_mask = 0;
  TrackCallbacks cb;
  cb.visit = [&](const io::Frame& f, const FramePose& p, const cv::Mat& mask) {
    EXPECT_EQ(f.index, visited);
    ++visited;
    if (!mask.empty()) {
      EXPECT_EQ(mask.size(), f.bgr.size());
      with_mask += p.found;
    }
  };
  const VideoTrack fresh = track_video(kClip, o, cb);
  EXPECT_FALSE(fresh.from_cache);
  EXPECT_EQ(fresh.frames(), 40);
  EXPECT_EQ(visited, 40);
  EXPECT_GT(with_mask, 35);
  visited = with_mask = 0;
  const VideoTrack cached = track_video(kClip, o, cb);
  EXPECT_TRUE(cached.from_cache);
  EXPECT_EQ(visited, 40) << "a hit replays the frames to the visitor";
  EXPECT_GT(with_mask, 35);

  ASSERT_EQ(cached.frames(), fresh.frames());
  EXPECT_EQ(cached.key, fresh.key);
  EXPECT_EQ(cached.track.body.xyz, fresh.track.body.xyz);
  EXPECT_EQ(cached.track.body.valid, fresh.track.body.valid);
  EXPECT_EQ(cached.track.body.fps, fresh.track.body.fps);
  EXPECT_EQ(cached.track.camera.focal_px, fresh.track.camera.focal_px);
  EXPECT_EQ(cached.track.camera.up_from_camera, fresh.track.camera.up_from_camera);
  EXPECT_EQ(cached.track.camera.focal_estimate.note, fresh.track.camera.focal_estimate.note);
  EXPECT_EQ(cached.track.sides.output.jumps, fresh.track.sides.output.jumps);
  EXPECT_EQ(cached.track.sides.model.mean_motion, fresh.track.sides.model.mean_motion);
  EXPECT_EQ(cached.track.landmark_model, "blazepose-full");
  EXPECT_EQ(cached.integrity.frames_decoded, fresh.integrity.frames_decoded);
  EXPECT_DOUBLE_EQ(cached.mask_scale, fresh.mask_scale);
  for (int64_t t = 0; t < fresh.frames(); ++t) {
    const FramePose &a = fresh.track.frames[t], &b = cached.track.frames[t];
    ASSERT_EQ(a.found, b.found) << t;
    EXPECT_EQ(a.pts_s, b.pts_s);
    EXPECT_EQ(a.sides_swapped, b.sides_swapped);
    for (int j = 0; a.found && j < 33; ++j) {
      EXPECT_EQ(a.landmarks.body[j].image_px, b.landmarks.body[j].image_px) << t << " " << j;
      EXPECT_EQ(a.landmarks.body[j].visibility, b.landmarks.body[j].visibility);
      EXPECT_EQ(a.landmarks.world_m[j], b.landmarks.world_m[j]);
    }
    ASSERT_EQ(a.found, !fresh.masks[t].empty());
    if (a.found) EXPECT_EQ(cv::norm(fresh.masks[t], cached.masks[t], cv::NORM_INF), 0) << t;
  }
  // The masks are the person: most of the frame is background, the mask holds the tracked hips.
  const cv::Mat m = cached.full_mask(20);
  ASSERT_EQ(m.size(), cv::Size(cached.width, cached.height));
  EXPECT_LT(cv::countNonZero(m), m.total() / 2);
  const Eigen::Vector3f hip = cached.track.frames[20].landmarks.body[23].image_px;
  EXPECT_GT(m.at<uint8_t>(int(hip.y()), int(hip.x())), 127);
}

TEST(VideoTrack, TheKeyIsTheSettingsNotTheFileTheyCameFrom) {
  TrackOptions defaults;
  TrackOptions from_file;
  from_file.config = read_pose_config(std::string(REENACT_SOURCE_DIR) + "/configs/pose/default.yaml");
  EXPECT_EQ(track_key(kClip, defaults), track_key(kClip, from_file)) << "the shipped config holds the defaults";
  TrackOptions lite = defaults;
  lite.landmark_model = "lite";
  TrackOptions masks = defaults;
  masks.masks = true;
  TrackOptions smoother = defaults;
  smoother.config.tracker.landmark_filter.beta *= 2;
  for (const TrackOptions* o : {&lite, &masks, &smoother}) EXPECT_NE(track_key(kClip, *o), track_key(kClip, defaults));
}

}  // namespace
}  // namespace reenact::pose
