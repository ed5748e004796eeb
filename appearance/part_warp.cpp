#include "appearance/part_warp.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"

namespace reenact::appearance {
namespace {

static_assert(kPartWarpChannels == 4, "NetworkOptions::shape_channels counts 4 warp channels");
using namespace reenact::h36m;
using Vec = Eigen::Vector2f;

struct Limb {
  int a, b;
  float radius;     // x torso length
  float extension;  // the segment goes on past b by this fraction of its length (hands, feet, head)
};
// Arms first: where an arm crosses a leg region, the arm is usually in front.
constexpr std::array<Limb, 10> kLimbs = {{{kRShoulder, kRElbow, 0.14f, 0.f},
                                          {kRElbow, kRWrist, 0.12f, 0.35f},
                                          {kLShoulder, kLElbow, 0.14f, 0.f},
                                          {kLElbow, kLWrist, 0.12f, 0.35f},
                                          {kRHip, kRKnee, 0.18f, 0.f},
                                          {kRKnee, kRAnkle, 0.14f, 0.2f},
                                          {kLHip, kLKnee, 0.18f, 0.f},
                                          {kLKnee, kLAnkle, 0.14f, 0.2f},
                                          {kThorax, kNeckNose, 0.15f, 0.f},
                                          {kNeckNose, kHeadTop, 0.30f, 0.15f}}};
constexpr int kHeadLimbs = 2;          // the last two: checked after the torso
static_assert(kLimbs.size() + 1 == kTorsoPart && kLimbs.size() == kHeadPart, "PartLabel follows kLimbs");
constexpr float kTorsoRadius = 0.22f;  // about the torso axis, x torso length (side views)

Vec perpendicular(const Vec& e) { return {-e.y(), e.x()}; }

// A body's frame: the torso axis (mid-hip -> mid-shoulder), its length, the unit vector across it
// pointing from the body's right to its left, and the mean of shoulder and hip widths.
struct Torso {
  Vec hip, axis, across;
  float length, width;
};
Torso torso_of(const BodyKeypoints& k) {
  Torso t;
  t.hip = (k.px[kLHip] + k.px[kRHip]) / 2;
  const Vec shoulder = (k.px[kLShoulder] + k.px[kRShoulder]) / 2;
  const Vec d = shoulder - t.hip;
  t.length = std::max(d.norm(), 1.0f);
  t.axis = d.norm() > 1e-3f ? Vec(d / d.norm()) : Vec(0, -1);
  t.across = perpendicular(t.axis);
  const Vec right_to_left = (k.px[kLShoulder] - k.px[kRShoulder]) + (k.px[kLHip] - k.px[kRHip]);
  if (right_to_left.dot(t.across) < 0) t.across = -t.across;
  t.width = ((k.px[kLShoulder] - k.px[kRShoulder]).norm() + (k.px[kLHip] - k.px[kRHip]).norm()) / 2;
  return t;
}

// Distance from p to the segment a -> b, with the point's position along it (0 at a, 1 at b).
float segment_distance(const Vec& p, const Vec& a, const Vec& b, float* along) {
  const Vec d = b - a;
  const float l2 = d.squaredNorm();
  const float u = l2 > 1e-6f ? (p - a).dot(d) / l2 : 0.f;
  *along = u;
  return (p - (a + std::clamp(u, 0.f, 1.f) * d)).norm();
}

}  // namespace

PartWarpMaps part_warp_maps(const BodyKeypoints& from, const BodyKeypoints& to, int size) {
  const Torso tt = torso_of(to), ft = torso_of(from);
  const float scale = ft.length / tt.length;  // appearance px per target px
  // Across the torso, the widths' ratio, bounded so a side view next to a frontal one stays sane.
  const float across_scale = tt.width > 1 ? std::clamp(ft.width / tt.width, 0.5f * scale, 2.0f * scale) : scale;

  cv::Mat torso_mask = cv::Mat::zeros(size, size, CV_8U);
  const std::array<cv::Point, 4> quad = {cv::Point(cvRound(to.px[kLHip].x()), cvRound(to.px[kLHip].y())),
                                         cv::Point(cvRound(to.px[kLShoulder].x()), cvRound(to.px[kLShoulder].y())),
                                         cv::Point(cvRound(to.px[kRShoulder].x()), cvRound(to.px[kRShoulder].y())),
                                         cv::Point(cvRound(to.px[kRHip].x()), cvRound(to.px[kRHip].y()))};
  cv::fillConvexPoly(torso_mask, quad.data(), 4, cv::Scalar(255));

  cv::Mat map_x(size, size, CV_32F, cv::Scalar(-10)), map_y(size, size, CV_32F, cv::Scalar(-10));
  cv::Mat coverage = cv::Mat::zeros(size, size, CV_8U), contested = cv::Mat::zeros(size, size, CV_8U);
  cv::Mat part = cv::Mat::zeros(size, size, CV_8U);
  const Vec shoulder_t = tt.hip + tt.axis * tt.length;
  // Only pixels within reach of a part can be covered: loop over the parts' bounding box (at the
  // output's size this is a fraction of the square).
  float bx0 = tt.hip.x(), bx1 = bx0, by0 = tt.hip.y(), by1 = by0;
  auto extend = [&](const Vec& p) {
    bx0 = std::min(bx0, p.x()), bx1 = std::max(bx1, p.x()), by0 = std::min(by0, p.y()), by1 = std::max(by1, p.y());
  };
  float reach = kTorsoRadius;
  for (const Limb& l : kLimbs) {
    extend(to.px[l.a]), extend(to.px[l.b] + l.extension * (to.px[l.b] - to.px[l.a]));
    reach = std::max(reach, l.radius);
  }
  for (const int j : {kLHip, kRHip, kLShoulder, kRShoulder}) extend(to.px[j]);
  extend(shoulder_t);
  const float margin = reach * tt.length + 2;
  const int x_begin = std::clamp(static_cast<int>(std::floor(bx0 - margin)), 0, size);
  const int x_end = std::clamp(static_cast<int>(std::ceil(bx1 + margin)) + 1, 0, size);
  const int y_begin = std::clamp(static_cast<int>(std::floor(by0 - margin)), 0, size);
  const int y_end = std::clamp(static_cast<int>(std::ceil(by1 + margin)) + 1, 0, size);
  // Each limb's segment, its radius in px, and the segment's box grown by it: a pixel outside the
  // box is farther than the radius (ratio > 1), so the limb cannot be its part (the same maps,
  // a third of the distances).
  struct Reach {
    Vec a, b;
    float radius, x0, x1, y0, y1;
  };
  std::array<Reach, kLimbs.size()> limbs;
  for (size_t i = 0; i < kLimbs.size(); ++i) {
    const Limb& l = kLimbs[i];
    Reach& r = limbs[i];
    r.a = to.px[l.a], r.b = to.px[l.b] + l.extension * (to.px[l.b] - to.px[l.a]);
    r.radius = l.radius * tt.length;
    r.x0 = std::min(r.a.x(), r.b.x()) - r.radius, r.x1 = std::max(r.a.x(), r.b.x()) + r.radius;
    r.y0 = std::min(r.a.y(), r.b.y()) - r.radius, r.y1 = std::max(r.a.y(), r.b.y()) + r.radius;
  }
  for (int y = y_begin; y < y_end; ++y) {
    float* mx = map_x.ptr<float>(y);
    float* my = map_y.ptr<float>(y);
    uchar* cov = coverage.ptr<uchar>(y);
    uchar* label = part.ptr<uchar>(y);
    const uchar* in_torso = torso_mask.ptr<uchar>(y);
    for (int x = x_begin; x < x_end; ++x) {
      const Vec p(static_cast<float>(x), static_cast<float>(y));
      int best = -1;
      float best_ratio = 1, best_u = 0;
      auto consider = [&](int i) {
        const Reach& r = limbs[i];
        if (p.x() < r.x0 || p.x() > r.x1 || p.y() < r.y0 || p.y() > r.y1) return;
        float u;
        const float ratio = segment_distance(p, r.a, r.b, &u) / r.radius;
        if (ratio < best_ratio) best = i, best_ratio = ratio, best_u = u * (1 + kLimbs[i].extension);
      };
      for (int i = 0; i < static_cast<int>(kLimbs.size()) - kHeadLimbs; ++i) consider(i);
      Vec q;
      if (best < 0) {
        float u;
        const bool torso = in_torso[x] || segment_distance(p, tt.hip, shoulder_t, &u) < kTorsoRadius * tt.length;
        if (torso) {
          const Vec d = p - tt.hip;
          q = ft.hip + ft.axis * (d.dot(tt.axis) * scale) + ft.across * (d.dot(tt.across) * across_scale);
        } else {
          for (int i = static_cast<int>(kLimbs.size()) - kHeadLimbs; i < static_cast<int>(kLimbs.size()); ++i) consider(i);
          if (best < 0) continue;
        }
      }
      if (best >= 0) {
        const Limb& l = kLimbs[best];
        const Vec a = to.px[l.a], e = to.px[l.b] - to.px[l.a];
        const Vec af = from.px[l.a], ef = from.px[l.b] - from.px[l.a];
        const float len = e.norm(), len_f = ef.norm();
        const Vec n = len > 1e-3f ? Vec(perpendicular(e / len)) : tt.across;
        const Vec nf = len_f > 1e-3f ? Vec(perpendicular(ef / len_f)) : ft.across;
        q = af + best_u * ef + nf * ((p - a).dot(n) * scale);
      }
      // An arm over the torso: which is in front is the network's call (occlusion is not modelled).
      if (best >= 0 && best < 4 && in_torso[x]) {  // an arm's pixel in the torso: is its bone over it too?
        const Limb& l = kLimbs[best];
        const Vec a = to.px[l.a], b = to.px[l.b] + l.extension * (to.px[l.b] - to.px[l.a]);
        const Vec on_bone = a + std::clamp(best_u / (1 + l.extension), 0.f, 1.f) * (b - a);
        const int bx = cvRound(on_bone.x()), by = cvRound(on_bone.y());
        if (bx >= 0 && by >= 0 && bx < size && by < size && torso_mask.at<uchar>(by, bx))
          contested.at<uchar>(y, x) = 255;
      }
      mx[x] = q.x(), my[x] = q.y(), cov[x] = 255;
      label[x] = static_cast<uchar>(best >= 0 ? best + 1 : kTorsoPart);
    }
  }
  return {map_x, map_y, coverage, contested, part};
}

cv::Mat warp_parts(const cv::Mat& appearance, const BodyKeypoints& from, const BodyKeypoints& to, int size) {
  if (appearance.type() != CV_8UC3 || appearance.rows != size || appearance.cols != size)
    throw Error(ErrorCode::kInternal, "warp_parts: the appearance must be a " + std::to_string(size) + "² BGR crop");
  const PartWarpMaps m = part_warp_maps(from, to, size);
  const cv::Mat& coverage = m.coverage;
  cv::Mat bgr;
  cv::remap(appearance, bgr, m.map_x, m.map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  bgr.setTo(cv::Scalar::all(0), coverage == 0);
  std::vector<cv::Mat> planes;
  cv::split(bgr, planes);
  planes.push_back(coverage);
  cv::Mat out;
  cv::merge(planes, out);
  return out;
}

torch::Tensor decoder_shape_input(const AppearanceOptions& options, const std::vector<BodyKeypoints>& to,
                                  const std::vector<cv::Mat>& appearance, const std::vector<BodyKeypoints>& from) {
  const int S = options.network.resolution;
  const bool warp = options.network.warp_appearance;
  if (warp && (appearance.size() != to.size() || from.size() != to.size()))
    throw Error(ErrorCode::kInternal, "decoder_shape_input: one appearance crop and its joints per pose");
  // Each pose's pictures alone: over the cores (a batch's stickmen and warps were serial work
  // between the network's batches).
  const int n = static_cast<int>(to.size());
  std::vector<cv::Mat> sticks(n), warps(warp ? n : 0);
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      sticks[i] = draw_stickman(to[i], S, options.stickman);
      if (warp) warps[i] = warp_parts(appearance[i], from[i], to[i], S);
    }
  });
  const torch::Tensor stickman = stickman_tensor(sticks);
  if (!warp) return stickman;
  return torch::cat({stickman, part_warp_tensor(warps)}, 1);
}

torch::Tensor part_warp_tensor(const std::vector<cv::Mat>& warps) {
  std::vector<cv::Mat> bgr, coverage;
  for (const cv::Mat& w : warps) {
    if (w.type() != CV_8UC4) throw Error(ErrorCode::kInternal, "part_warp_tensor: CV_8UC4 warps expected");
    std::vector<cv::Mat> planes;
    cv::split(w, planes);
    coverage.push_back(planes[3]);
    planes.pop_back();
    cv::Mat b;
    cv::merge(planes, b);
    bgr.push_back(b);
  }
  const torch::Tensor cov = mask_tensor(coverage);
  return torch::cat({image_tensor(bgr) * cov, cov}, 1);
}

}  // namespace reenact::appearance
