#include "appearance/native_render.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "appearance/evaluation.h"
#include "appearance/part_warp.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"

namespace reenact::appearance {

void DetailOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw Error(ErrorCode::kConfig, "render.detail." + field + " = " + value + ": " + rule);
  };
  if (!(strength >= 0 && strength <= 2)) fail("strength", fmt::format("{}", strength), "must be in [0, 2]");
  if (!(colour >= 0 && colour <= 1)) fail("colour", fmt::format("{}", colour), "must be in [0, 1]");
  if (!(agreement_grey > 0 && agreement_grey <= 255))
    fail("agreement_grey", fmt::format("{}", agreement_grey), "must be in (0, 255]");
  if (cut_px < 0 || (cut_px > 0 && cut_px < 8)) fail("cut_px", std::to_string(cut_px), "must be 0 or >= 8");
  if (!(pose_near >= 0 && pose_far > pose_near))
    fail("pose_near/pose_far", fmt::format("{}/{}", pose_near, pose_far), "must be 0 <= pose_near < pose_far");
  if (max_side_px < 16 || max_side_px > 8192) fail("max_side_px", std::to_string(max_side_px), "must be in [16, 8192]");
}

double detail_strength_for(double at_one, double goal, double most) {
  if (!(at_one > 0) || !std::isfinite(at_one)) return 1;
  return std::clamp(std::sqrt(goal / at_one), 1.0, std::max(1.0, most));
}

int native_side(const CropBox& box, const DetailOptions& options) {
  return static_cast<int>(std::clamp<long>(std::lround(box.side_px), 16, options.max_side_px));
}

namespace {

cv::Mat gray_of(const cv::Mat& bgr32) {  // mean over the channels
  std::vector<cv::Mat> c;
  cv::split(bgr32, c);
  return (c[0] + c[1] + c[2]) / 3;
}

// The warp's maps moved along the optical flow from the render to the warp (DIS, at <= 256 px,
// where the render's own detail ends): map'(p) = map(p + flow(p)). Outside the coverage the
// warp is filled with the render, so its edge is no feature to follow.
PartWarpMaps aligned(const PartWarpMaps& maps, const cv::Mat& warp, const cv::Mat& render, int N) {
  const int F = std::min(N, 256);
  cv::Mat filled = render.clone();
  warp.copyTo(filled, maps.coverage);
  auto grey_at = [F](const cv::Mat& bgr) {
    cv::Mat g, small;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    cv::resize(g, small, cv::Size(F, F), 0, 0, cv::INTER_AREA);
    return small;
  };
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
  cv::Mat flow;
  dis->calc(grey_at(render), grey_at(filled), flow);
  cv::Mat big;
  cv::resize(flow, big, cv::Size(N, N), 0, 0, cv::INTER_LINEAR);
  big *= static_cast<double>(N) / F;
  cv::Mat fx(N, N, CV_32F), fy(N, N, CV_32F);
  for (int y = 0; y < N; ++y) {
    const cv::Vec2f* f = big.ptr<cv::Vec2f>(y);
    float* px = fx.ptr<float>(y);
    float* py = fy.ptr<float>(y);
    for (int x = 0; x < N; ++x) px[x] = x + f[x][0], py[x] = y + f[x][1];
  }
  PartWarpMaps out;
  cv::remap(maps.map_x, out.map_x, fx, fy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(maps.map_y, out.map_y, fx, fy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(maps.coverage, out.coverage, fx, fy, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::remap(maps.part, out.part, fx, fy, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

// A weight for the warp's detail over `roi` (the coverage's box): 0 on a seam, where two parts'
// warps meet and jump apart (transforms that disagree: a face cut off at the neck, a shoulder's
// edge across the dress), rising to 1 at `band` px from it, so the warp fades into the render there
// instead of ending in a line. Within a part the neighbours' maps differ by the size ratio; a jump
// counts from 1 % of the crop. Empty where there is no seam.
cv::Mat seam_fade(const PartWarpMaps& maps, const cv::Rect& roi) {
  const int N = maps.coverage.rows;
  const float jump = std::max(8.0f, 0.01f * N), band = std::max(4.0f, 0.015f * N);
  // The distance is taken at half the resolution (at full size the transform cost more than the
  // rest of the detail; at a quarter the fade's zero zone grew by up to 8 px: aerobics sharpness
  // 0.248 against 0.253, L1 0.06726 against 0.06718, the same time): a block with a seam pixel is
  // 0, and so is each block next to one, so the fade scaled back up is 0 on every seam pixel.
  constexpr int kBlock = 2;
  cv::Mat away((roi.height + kBlock - 1) / kBlock, (roi.width + kBlock - 1) / kBlock, CV_8U, cv::Scalar(255));
  bool any = false;
  for (int y = roi.y; y < roi.y + roi.height && y + 1 < N; ++y) {
    const float *mx = maps.map_x.ptr<float>(y), *my = maps.map_y.ptr<float>(y);
    const float *mx1 = maps.map_x.ptr<float>(y + 1), *my1 = maps.map_y.ptr<float>(y + 1);
    const uchar *c = maps.coverage.ptr<uchar>(y), *c1 = maps.coverage.ptr<uchar>(y + 1);
    const uchar *p = maps.part.ptr<uchar>(y), *p1 = maps.part.ptr<uchar>(y + 1);
    uchar* a = away.ptr<uchar>((y - roi.y) / kBlock);
    for (int x = roi.x; x < roi.x + roi.width && x + 1 < N; ++x) {
      if (!c[x]) continue;
      const bool right = c[x + 1] && p[x + 1] != p[x] && std::fabs(mx[x + 1] - mx[x]) + std::fabs(my[x + 1] - my[x]) > jump;
      const bool down = c1[x] && p1[x] != p[x] && std::fabs(mx1[x] - mx[x]) + std::fabs(my1[x] - my[x]) > jump;
      if (right || down) a[(x - roi.x) / kBlock] = 0, any = true;
    }
  }
  if (!any) return {};
  cv::Mat distance, fade;
  cv::distanceTransform(away, distance, cv::DIST_L2, 3);
  cv::resize(cv::max((distance - 1) * (kBlock / band), 0.0), fade, roi.size(), 0, 0, cv::INTER_LINEAR);
  fade = cv::min(fade, 1.0);
  // The face keeps its detail to its edge (faded, a face was a blur): the other side of its seam
  // fades, and the colour step the seam drew there goes with it.
  fade.setTo(1.0, (maps.part(roi) == kHeadPart) | (maps.part(roi) == kNeckPart));
  return fade;
}

}  // namespace

RenderedCrop native_crop(const RenderedCrop& low, const CropBox& box, const BodyKeypoints& pose,
                         const NativeReference* reference, const DetailOptions& options) {
  const int S = low.bgr.cols, N = native_side(box, options);
  RenderedCrop out;
  cv::resize(low.alpha, out.alpha, cv::Size(N, N), 0, 0, cv::INTER_LINEAR);
  cv::resize(low.bgr, out.bgr, cv::Size(N, N), 0, 0, cv::INTER_LINEAR);
  if (!reference || options.strength <= 0 || N <= S) return out;
  const double d = pose_distance(reference->joints, pose);
  const double strength =
      options.strength * std::clamp((options.pose_far - d) / (options.pose_far - options.pose_near), 0.0, 1.0);
  spdlog::trace("native detail: reference pose {:.3f} torso lengths away, strength {:.2f}", d, strength);
  if (strength <= 0) return out;
  const int cut = options.cut_px > 0 ? std::min(options.cut_px, N) : std::max(8, S / 2);

  // 1. The reference carried onto the pose at N px: the part warp in the reference crop's pixels,
  // taken to the reference frame's so the frame is resampled once (a second bilinear pass would
  // blur away what this is for); then (align) moved by the optical flow from the render to it.
  PartWarpMaps maps = part_warp_maps(to_crop(reference->joints, reference->box, N), to_crop(pose, box, N), N);
  auto sample = [&](PartWarpMaps& m) {
    const cv::Mat a = reference->box.image_from_crop(N);  // reference crop px -> frame px
    const cv::Mat fx = a.at<double>(0, 0) * m.map_x + a.at<double>(0, 1) * m.map_y + a.at<double>(0, 2);
    const cv::Mat fy = a.at<double>(1, 0) * m.map_x + a.at<double>(1, 1) * m.map_y + a.at<double>(1, 2);
    cv::Mat bgr;
    cv::remap(reference->frame, bgr, fx, fy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    if (!reference->mask.empty()) {
      cv::Mat person;
      cv::remap(reference->mask, person, fx, fy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
      const double scale = static_cast<double>(N) / reference->box.side_px;  // output px per frame px
      const int widen = static_cast<int>(std::lround(reference->mask_px * scale));
      person = person >= 128;
      if (widen > 0)
        cv::dilate(person, person, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * widen + 1, 2 * widen + 1)));
      m.coverage.setTo(0, person == 0);
    }
    bgr.setTo(cv::Scalar::all(0), m.coverage == 0);
    return bgr;
  };
  // An arm over the body takes no detail: the reference's pixels within an arm's radius may be the
  // dress beside it (a seam drawn along the arm), and in front or behind is the network's call.
  maps.coverage.setTo(0, maps.contested);
  cv::Mat warp = sample(maps);
  if (options.align) {
    maps = aligned(maps, warp, out.bgr, N);
    warp = sample(maps);
  }

  const cv::Rect roi = cv::boundingRect(maps.coverage);
  if (roi.empty()) return out;

  // 2. Low frequencies at `cut` px: the render's, and the warp's averaged over its coverage only
  // (the warp is 0 outside it).
  cv::Mat w32, c_low, warp_low, render_low;
  warp.convertTo(w32, CV_32FC3);
  maps.coverage.convertTo(c_low, CV_32F, 1.0 / 255);
  cv::resize(w32, warp_low, cv::Size(cut, cut), 0, 0, cv::INTER_AREA);
  cv::resize(c_low, c_low, cv::Size(cut, cut), 0, 0, cv::INTER_AREA);
  cv::Mat c_low3;
  cv::merge(std::vector<cv::Mat>{c_low, c_low, c_low}, c_low3);
  warp_low = warp_low / cv::max(c_low3, 1e-3);
  low.bgr.convertTo(render_low, CV_32FC3);
  cv::resize(render_low, render_low, cv::Size(cut, cut), 0, 0, cv::INTER_AREA);

  // 3. Where to trust the warp, at `cut` px: its low frequencies agree with the render's, and it
  // wholly covers the low-resolution pixel (at part borders the average is one-sided).
  // Per channel, not of the grey: skin over a pale blue dress has the same grey, not the same colour.
  cv::Mat diff = gray_of(cv::abs(warp_low - render_low));
  cv::GaussianBlur(diff, diff, cv::Size(), 1.0);
  cv::Mat g = cv::max(1.0 - diff / options.agreement_grey, 0.0);
  cv::Mat inside = c_low > 0.99f, inside32;  // a low-resolution pixel wholly covered
  inside.convertTo(inside32, CV_32F, 1.0 / 255);
  cv::GaussianBlur(inside32, inside32, cv::Size(), 1.0);
  g = g.mul(inside32) * strength;
  cv::Mat g_big;
  cv::resize(g, g_big, cv::Size(N, N), 0, 0, cv::INTER_LINEAR);
  if (const cv::Mat fade = seam_fade(maps, roi); !fade.empty()) g_big(roi) = g_big(roi).mul(fade);

  // 4. The bands swapped, in one pass over the warp's footprint, where the render's alpha and the
  // warp's coverage are: out = R + g ((W - R) - (1 - colour) (LP(W) - LP(R))).
  const float keep_coarse = static_cast<float>(1 - options.colour);
  cv::Mat coarse;  // LP(W) - LP(R) at N px, only when part of it is kept from the render
  if (keep_coarse > 0) cv::resize(warp_low - render_low, coarse, cv::Size(N, N), 0, 0, cv::INTER_LINEAR);
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const float* gp = g_big.ptr<float>(y);
    const uchar* a = out.alpha.ptr<uchar>(y);
    const uchar* cov = maps.coverage.ptr<uchar>(y);
    const cv::Vec3b* w = warp.ptr<cv::Vec3b>(y);
    const cv::Vec3f* d = keep_coarse > 0 ? coarse.ptr<cv::Vec3f>(y) : nullptr;
    cv::Vec3b* r = out.bgr.ptr<cv::Vec3b>(y);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const float k = gp[x] * (a[x] / 255.0f);
      if (k <= 0 || !cov[x]) continue;
      for (int c = 0; c < 3; ++c) {
        const float delta = (w[x][c] - r[x][c]) - (d ? keep_coarse * d[x][c] : 0.0f);
        r[x][c] = cv::saturate_cast<uchar>(r[x][c] + k * delta);
      }
    }
  }
  return out;
}

double pose_distance(const BodyKeypoints& a, const BodyKeypoints& b) {
  const std::array<Eigen::Vector2f, 17> p = aligned_pose(a), q = aligned_pose(b);
  double d = 0;
  for (int k = 0; k < 17; ++k) d += (p[k] - q[k]).norm();
  return d / 17;
}

const NativeReference* nearest_reference(const std::vector<NativeReference>& references, const BodyKeypoints& pose) {
  if (references.empty()) return nullptr;
  std::vector<BodyKeypoints> candidates;
  for (const NativeReference& r : references) candidates.push_back(r.joints);
  return &references[nearest_pose(pose, candidates)];
}

void clean_alpha(cv::Mat& alpha, const BodyKeypoints& pose, int min_alpha, int body_px) {
  if (alpha.empty()) return;
  if (alpha.type() != CV_8U) throw Error(ErrorCode::kInternal, "clean_alpha: CV_8U alpha expected");
  cv::Mat body = cv::Mat::zeros(alpha.size(), CV_8U);
  auto point = [&](int j) { return cv::Point(cvRound(pose.px[j].x()), cvRound(pose.px[j].y())); };
  for (const auto& [a, b] : Skeleton::h36m17().bones()) cv::line(body, point(a), point(b), cv::Scalar(255), body_px);
  const std::array<cv::Point, 4> torso = {point(h36m::kLHip), point(h36m::kLShoulder), point(h36m::kRShoulder),
                                          point(h36m::kRHip)};
  cv::fillConvexPoly(body, torso.data(), 4, cv::Scalar(255));
  cv::Mat labels;
  const int n = cv::connectedComponents(alpha >= min_alpha, labels, 8, CV_32S);
  if (n <= 2) {  // background and at most one part: nothing to choose, unless it misses the body
    if (n == 2 && cv::countNonZero(body & (alpha >= min_alpha)) == 0) alpha.setTo(0);
    return;
  }
  std::vector<bool> keep(n, false);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* b = body.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (b[x] && l[x] > 0) keep[l[x]] = true;
  }
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* a = alpha.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] > 0 && !keep[l[x]]) a[x] = 0;
  }
}

}  // namespace reenact::appearance
