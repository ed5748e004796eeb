// The whole-track left/right decision (pose/sides.h) on a real clip with planted label swaps: a
// block swapped at an oblique angle with the depth mirrored (what the landmark model does there,
// and what the old 120° rule could not see), single-frame swaps, and a legs-only swap. Every
// planted swap must be undone, nothing else touched, and the side-jump metric must see them.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "io/video/video_reader.h"
#include "pose/pose_models.h"
#include "pose/sides.h"
#include "tests/support/test_support.h"

namespace reenact::pose {
namespace {

constexpr unsigned kAll = (1u << kSideGroupCount) - 1;

// The aerobics clip, frames 0..219 as the tracker gives them (raw = the model's labels). From
// frame 84 on the body is turned 30-60° from the image plane for 189 frames: an oblique view.
const std::vector<FramePose>& clip() {
  static const std::vector<FramePose> frames = [] {
    io::VideoReader reader(test::data_file("videos/romp_sample_video2_aerobics.mp4"));
    TrackerOptions options;
    options.segmentation = false;
    PoseTracker tracker(options, PoseModels::load(default_models_dir(), LandmarkModelKind::kFull));
    std::vector<FramePose> out;
    for (io::Frame f; reader.frames_read() < 220 && reader.read(f);) out.push_back(tracker.process(f));
    return out;
  }();
  return frames;
}

// The model's mirror interpretation: left and right labels exchanged and the depth mirrored.
void plant(FramePose& f, unsigned groups, bool mirror) {
  swap_sides(f.raw, groups);
  if (mirror) mirror_depth(f.raw);
}

PoseLandmarks apply(PoseLandmarks p, const SideDecision& d) {
  swap_sides(p, d.swapped);
  if (d.depth_mirrored) mirror_depth(p);
  return p;
}

// How far apart two readings of one frame are: image and world, torso lengths per landmark.
double distance(const PoseLandmarks& a, const PoseLandmarks& b) {
  const LimbMotion m = limb_motion(a, b);
  return m.same();
}

Eigen::Vector3f hip_axis(const PoseLandmarks& p) { return (p.world_m[23] - p.world_m[24]).normalized(); }
Eigen::Vector3f shoulder_axis(const PoseLandmarks& p) { return (p.world_m[11] - p.world_m[12]).normalized(); }

// The rule this replaced, for comparison: swap every pair when the hip and the shoulder axes both
// turn by more than 120° from the last (corrected) frame.
std::vector<bool> old_rule(const std::vector<FramePose>& frames) {
  std::vector<bool> swap(frames.size(), false);
  std::optional<PoseLandmarks> last;
  for (size_t t = 0; t < frames.size(); ++t) {
    if (!frames[t].found) {
      last.reset();
      continue;
    }
    PoseLandmarks p = frames[t].raw;
    if (last && hip_axis(p).dot(hip_axis(*last)) < -0.5f && shoulder_axis(p).dot(shoulder_axis(*last)) < -0.5f)
      swap_sides(p), swap[t] = true;
    last = p;
  }
  return swap;
}

TEST(Sides, PlantedSwapsAreUndoneAndNothingElse) {
  std::vector<FramePose> frames = clip();
  ASSERT_EQ(frames.size(), 220u);
  int found = 0;
  for (const FramePose& f : frames) found += f.found;
  ASSERT_GT(found, 150);
  const std::vector<SideDecision> base = decide_sides(frames, TrackerOptions{}.side_override_cost);
  int base_changed = 0;
  for (const SideDecision& b : base) base_changed += b.swapped != 0 || b.depth_mirrored;
  EXPECT_LE(base_changed, 15) << "the model's own output is right on (almost) every frame of this clip";
  auto plant_range = [&](int from, int to, unsigned groups, bool mirror) {
    for (int t = from; t <= to; ++t) {
      ASSERT_TRUE(frames[t].found) << "frame " << t;
      plant(frames[t], groups, mirror);
    }
  };
  // 1. 15 frames swapped with the depth mirrored. At this oblique view the hip axis then turns less
  //    than 120° between two frames, so the old rule would have kept the swap.
  const Eigen::Vector3f before = hip_axis(frames[129].raw);
  plant_range(130, 144, kAll, true);
  EXPECT_GT(before.dot(hip_axis(frames[130].raw)), -0.5f) << "the planted swap must look like a turn of < 120°";
  // 2. Single frames.
  for (int t : {160, 170, 180}) plant_range(t, t, kAll, false);
  // 3. The legs alone, three frames.
  plant_range(195, 197, 1u << kLegs, false);
  // 4. At the very start of the track: no early decision may rule the rest.
  int first = 0;
  while (!frames[first].found) ++first;
  plant_range(first, first + 5, kAll, true);

  auto raw_of = [](const std::vector<FramePose>& f) {
    std::vector<const PoseLandmarks*> p(f.size(), nullptr);
    for (size_t t = 0; t < f.size(); ++t)
      if (f[t].found) p[t] = &f[t].raw;
    return p;
  };
  const double margin = TrackerOptions{}.side_jump_margin;
  const SideContinuity clean = side_continuity(raw_of(clip()), margin);
  const SideContinuity dirty = side_continuity(raw_of(frames), margin);
  std::printf("side jumps: clip %lld, with the planted swaps %lld\n", static_cast<long long>(clean.jumps),
              static_cast<long long>(dirty.jumps));
  EXPECT_GE(dirty.jumps, clean.jumps + 10) << "the metric must see the planted swaps";

  // Every frame ends where the clip's own decision puts it (label swaps at the moments where the
  // two sides coincide, e.g. crossing legs, move nothing and so do not count).
  const std::vector<SideDecision> decided = decide_sides(frames, TrackerOptions{}.side_override_cost);
  int wrong = 0, checked = 0;
  double worst = 0;
  for (size_t t = 0; t < frames.size(); ++t) {
    if (!frames[t].found) continue;
    ++checked;
    const double d = distance(apply(frames[t].raw, decided[t]), apply(clip()[t].raw, base[t]));
    worst = std::max(worst, d);
    if (d > 0.05) {
      ++wrong;
      ADD_FAILURE() << "frame " << t << ": " << d << " torso lengths from the clip's own result (decided swap "
                    << decided[t].swapped << " depth " << decided[t].depth_mirrored << ")";
    }
  }
  std::printf("planted: %d of %d frames off, worst %.3f torso lengths\n", wrong, checked, worst);
  EXPECT_EQ(wrong, 0) << "of " << checked << " frames";
  const std::vector<bool> old = old_rule(frames);
  int old_wrong = 0;
  for (size_t t = 0; t < frames.size(); ++t) {
    if (!frames[t].found) continue;
    PoseLandmarks p = frames[t].raw;
    if (old[t]) swap_sides(p);
    old_wrong += distance(p, apply(clip()[t].raw, base[t])) > 0.05;
  }
  std::printf("the old 120-degree rule: %d of %d frames off\n", old_wrong, checked);
  EXPECT_GT(old_wrong, 20) << "the plant must be one the old rule could not see";

  // finish_track applies it: the output has no more side jumps than the clip's own.
  TrackerOptions options;
  const SideReport report = finish_track(frames, options);
  EXPECT_EQ(report.model.jumps, dirty.jumps);
  EXPECT_LE(report.output.jumps, clean.jumps);
}

TEST(Sides, WithoutKeepSidesTheModelsLabelsStay) {
  std::vector<FramePose> frames = clip();
  plant(frames[150], kAll, false);
  TrackerOptions options;
  options.keep_sides = false;
  options.smoothing = false;
  const SideReport report = finish_track(frames, options);
  EXPECT_EQ(report.swapped_frames, 0);
  EXPECT_EQ(frames[150].landmarks.body[11].image_px, clip()[150].raw.body[12].image_px);
}

TEST(Sides, OfflineSmoothingEqualsTheTrackersOwnWhenNothingIsSwapped) {
  std::vector<FramePose> frames = clip();
  TrackerOptions options;
  options.keep_sides = false;
  finish_track(frames, options);
  for (size_t t = 0; t < frames.size(); ++t) {
    if (!frames[t].found) continue;
    for (int j = 0; j < kBodyLandmarkCount; ++j) {
      ASSERT_EQ(frames[t].landmarks.body[j].image_px, clip()[t].landmarks.body[j].image_px) << t << " " << j;
      ASSERT_EQ(frames[t].landmarks.world_m[j], clip()[t].landmarks.world_m[j]) << t << " " << j;
    }
  }
}

TEST(Sides, SwapIsItsOwnInverseAndKeepsTheAuxLandmarks) {
  PoseLandmarks p;
  for (int j = 0; j < kBodyLandmarkCount; ++j) p.body[j].image_px = {float(j), 0, 0}, p.world_m[j] = {0, float(j), 0};
  p.aux[0].image_px = {5, 6, 0};
  PoseLandmarks q = p;
  swap_sides(q, 1u << kLegs);
  EXPECT_EQ(q.body[25].image_px.x(), 26);
  EXPECT_EQ(q.body[11].image_px.x(), 11) << "the trunk is not in the legs group";
  swap_sides(q, 1u << kLegs);
  for (int j = 0; j < kBodyLandmarkCount; ++j) EXPECT_EQ(q.body[j].image_px, p.body[j].image_px);
  swap_sides(q);
  EXPECT_EQ(q.body[0].image_px.x(), 0) << "the nose has no side";
  EXPECT_EQ(q.world_m[11].y(), 12);
  EXPECT_EQ(q.aux[0].image_px, p.aux[0].image_px);
}

}  // namespace
}  // namespace reenact::pose
