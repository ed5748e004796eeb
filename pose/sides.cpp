#include "pose/sides.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "pose/pose_smoother.h"

namespace reenact::pose {
namespace {

constexpr double kCap = 1.5;          // torso lengths: a landmark moving more is an outlier, not evidence
constexpr double kMinWeight = 2.0;    // visibility-weighted pairs needed to compare two frames

Eigen::Vector2f image_xy(const PoseLandmarks& p, int j) { return p.body[j].image_px.head<2>(); }

double torso_px(const PoseLandmarks& p) {
  return (0.5f * (image_xy(p, 11) + image_xy(p, 12)) - 0.5f * (image_xy(p, 23) + image_xy(p, 24))).norm();
}

double torso_m(const PoseLandmarks& p) {
  return (0.5f * (p.world_m[11] + p.world_m[12]) - 0.5f * (p.world_m[23] + p.world_m[24])).norm();
}

}  // namespace

SideGroup side_group(int pair_index) {
  const int l = kSidePairs[pair_index].first;
  if (l >= 25) return kLegs;
  if (l >= 13 && l <= 21) return kArms;
  return kTrunk;  // face 1-9, shoulders 11, hips 23
}

const char* to_string(SideGroup g) {
  switch (g) {
    case kTrunk: return "trunk";
    case kArms: return "arms";
    case kLegs: return "legs";
    default: return "?";
  }
}

void swap_sides(PoseLandmarks& p, unsigned groups) {
  for (int k = 0; k < static_cast<int>(std::size(kSidePairs)); ++k) {
    if (!(groups & (1u << side_group(k)))) continue;
    const auto [l, r] = kSidePairs[k];
    std::swap(p.body[l], p.body[r]);
    std::swap(p.world_m[l], p.world_m[r]);
  }
}

void mirror_depth(PoseLandmarks& p) {
  for (auto& w : p.world_m) w.z() = -w.z();
  for (auto& l : p.body) l.image_px.z() = -l.image_px.z();
}

LimbMotion limb_motion(const PoseLandmarks& a, const PoseLandmarks& b, int group) {
  LimbMotion m;
  const double s_px = 0.5 * (torso_px(a) + torso_px(b)), s_m = 0.5 * (torso_m(a) + torso_m(b));
  if (!(s_px > 1.0) || !(s_m > 0.05)) return m;
  // Image and world movement, each in torso lengths, averaged: the image separates limbs that are
  // apart in the picture, the world landmarks those that are apart in depth (profile views).
  auto d = [&](int i, int j, int mirror) {
    const double image = (image_xy(a, i) - image_xy(b, j)).norm() / s_px;
    Eigen::Vector3f wb = b.world_m[j];
    if (mirror) wb.z() = -wb.z();
    const double world = (a.world_m[i] - wb).norm() / s_m;
    return std::min(kCap, 0.5 * (image + world));
  };
  double weight = 0, left[2] = {0, 0}, right[2] = {0, 0}, left_swapped[2] = {0, 0}, right_swapped[2] = {0, 0};
  auto add = [&](int l, int r, float w) {
    for (int mirror = 0; mirror < 2; ++mirror) {
      left[mirror] += w * d(l, l, mirror), right[mirror] += w * d(r, r, mirror);
      left_swapped[mirror] += w * d(r, l, mirror), right_swapped[mirror] += w * d(l, r, mirror);  // b's left where a's right was
    }
    weight += w;
  };
  for (int k = 0; k < static_cast<int>(std::size(kSidePairs)); ++k) {
    if (group >= 0 && side_group(k) != group) continue;
    const auto [l, r] = kSidePairs[k];
    const float w = std::min({a.body[l].visibility, a.body[r].visibility, b.body[l].visibility, b.body[r].visibility});
    if (w > 0) add(l, r, w);
  }
  // The nose has no side, but says where the face points: the depth's best witness.
  if (group < 0 || group == kTrunk) {
    const float w = std::min(a.body[0].visibility, b.body[0].visibility);
    if (w > 0) add(0, 0, w);
  }
  if (weight < kMinWeight) return LimbMotion{};
  for (int mirror = 0; mirror < 2; ++mirror) {
    m.cost[0][mirror] = 0.5 * (left[mirror] + right[mirror]) / weight;
    m.cost[1][mirror] = 0.5 * (left_swapped[mirror] + right_swapped[mirror]) / weight;
  }
  const int best = m.cost[1][1] < m.cost[1][0] ? 1 : 0;
  m.each_side_closer_swapped = left_swapped[best] < left[best] && right_swapped[best] < right[best];
  m.valid = std::isfinite(m.cost[0][0]) && std::isfinite(m.cost[0][1]) && std::isfinite(m.cost[1][0]) &&
            std::isfinite(m.cost[1][1]);
  return m;
}

SideContinuity side_continuity(const std::vector<const PoseLandmarks*>& landmarks, double jump_margin) {
  SideContinuity c;
  for (size_t t = 1; t < landmarks.size(); ++t) {
    if (!landmarks[t - 1] || !landmarks[t]) continue;
    const LimbMotion m = limb_motion(*landmarks[t - 1], *landmarks[t]);
    if (!m.valid) continue;
    ++c.pairs;
    bool jump = false;
    for (int g = 0; g < kSideGroupCount; ++g) {
      const LimbMotion mg = limb_motion(*landmarks[t - 1], *landmarks[t], g);
      jump |= mg.valid && mg.each_side_closer_swapped && mg.swapped() < mg.unswapped() - jump_margin;
    }
    c.jumps += jump;
    c.depth_flips += m.cost[0][1] < m.cost[0][0] - jump_margin && m.cost[0][1] <= m.swapped();
    c.mean_motion += m.same(), c.mean_mirrored += m.cost[1][0];
  }
  if (c.pairs > 0) c.mean_motion /= c.pairs, c.mean_mirrored /= c.pairs;
  return c;
}

std::vector<SideDecision> decide_sides(const std::vector<FramePose>& frames, double override_cost) {
  // One Viterbi over 16 states per frame: bit g (0..2) = the labels of group g swapped, bit 3 = the
  // depth mirrored. The groups' motions add up; the depth is shared by all of them (the trunk alone
  // cannot see a mirror in profile, the striding legs can).
  constexpr int kStates = 1 << (kSideGroupCount + 1);
  constexpr int kMirrorBit = 1 << kSideGroupCount;
  const size_t T = frames.size();
  std::vector<SideDecision> decided(T);
  std::array<double, kStates> unary{};
  // One price per frame whatever is overridden: the model's mirror interpretation is one mistake.
  for (int s = 1; s < kStates; ++s) unary[s] = override_cost;
  for (size_t begin = 0; begin < T;) {
    if (!frames[begin].found) {
      ++begin;
      continue;
    }
    size_t end = begin + 1;
    while (end < T && frames[end].found) ++end;
    // transition[t][x]: the cost from frame t-1 to t when their states differ by x.
    std::vector<std::array<double, kStates>> transition(end - begin);
    for (size_t t = begin + 1; t < end; ++t) {
      LimbMotion m[kSideGroupCount];
      for (int g = 0; g < kSideGroupCount; ++g) m[g] = limb_motion(frames[t - 1].raw, frames[t].raw, g);
      for (int x = 0; x < kStates; ++x) {
        double c = 0;
        for (int g = 0; g < kSideGroupCount; ++g)
          if (m[g].valid) c += m[g].cost[(x >> g) & 1][(x & kMirrorBit) ? 1 : 0];
        transition[t - begin][x] = c;
      }
    }
    std::vector<std::array<uint8_t, kStates>> from(end - begin);
    std::array<double, kStates> cost = unary;
    for (size_t t = begin + 1; t < end; ++t) {
      std::array<double, kStates> next{};
      for (int s = 0; s < kStates; ++s) {
        int arg = s;  // ties keep the state
        double best = cost[s] + transition[t - begin][0];
        for (int p = 0; p < kStates; ++p) {
          const double c = cost[p] + transition[t - begin][p ^ s];
          if (c < best) best = c, arg = p;
        }
        next[s] = best + unary[s];
        from[t - begin][s] = static_cast<uint8_t>(arg);
      }
      cost = next;
    }
    int s = 0;
    for (int k = 1; k < kStates; ++k)
      if (cost[k] < cost[s]) s = k;
    for (size_t t = end; t-- > begin;) {
      decided[t].swapped = static_cast<unsigned>(s) & (kMirrorBit - 1);
      decided[t].depth_mirrored = (s & kMirrorBit) != 0;
      s = from[t - begin][s];
    }
    begin = end;
  }
  return decided;
}

SideReport finish_track(std::vector<FramePose>& frames, const TrackerOptions& options) {
  SideReport report;
  auto continuity = [&](bool raw) {
    std::vector<const PoseLandmarks*> p(frames.size(), nullptr);
    for (size_t t = 0; t < frames.size(); ++t)
      if (frames[t].found) p[t] = raw ? &frames[t].raw : &frames[t].landmarks;
    return side_continuity(p, options.side_jump_margin);
  };
  report.model = continuity(true);
  if (options.keep_sides) {
    const std::vector<SideDecision> decided = decide_sides(frames, options.side_override_cost);
    for (size_t t = 0; t < frames.size(); ++t) {
      const SideDecision& d = decided[t];
      if (d.swapped) {
        swap_sides(frames[t].raw, d.swapped);
        ++report.swapped_frames;
        for (int g = 0; g < kSideGroupCount; ++g) report.swapped[g] += (d.swapped >> g) & 1u;
      }
      if (d.depth_mirrored) mirror_depth(frames[t].raw), ++report.depth_mirrored_frames;
      frames[t].sides_swapped = d.swapped;
      frames[t].depth_mirrored = d.depth_mirrored;
    }
  }
  PoseSmoother smoother(options);
  for (FramePose& f : frames) {
    if (!f.found) {
      smoother.reset();
      continue;
    }
    if (options.smoothing)
      smoother.apply(f.raw, f.pts_s, f.landmarks);
    else
      f.landmarks = f.raw;
  }
  report.output = continuity(false);
  return report;
}

}  // namespace reenact::pose
