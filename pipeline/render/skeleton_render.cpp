#include "pipeline/render/skeleton_render.h"

#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "io/video/video_writer.h"

namespace reenact::pipeline {
namespace {

using Eigen::Vector2f;
using Eigen::Vector3f;

constexpr double kPi = 3.14159265358979323846;
constexpr float kNearM = 0.1f;     // segments are clipped here: nothing behind or at the camera
constexpr int kShift = 4;          // cv::line sub-pixel bits: positions in 1/16 pixel, smooth motion
constexpr int kMaxTrailPoints = 400;  // the trail is subsampled so a long clip costs O(1) per frame
const cv::Scalar kBackground(246, 246, 246);
const cv::Scalar kGridColour(218, 218, 218);
const cv::Scalar kShadowColour(226, 226, 226);
const cv::Scalar kTextColour(70, 70, 70);
// BGR. Blue-ish left, red-ish right as in most pose tools; saturated enough to survive yuv420p.
const cv::Scalar kLeftColour(205, 120, 35), kRightColour(45, 55, 215), kCentreColour(120, 120, 120);

double rad(double deg) { return deg * kPi / 180.0; }

// Facing from the minor horizontal axis of the (per-frame centred) joint cloud; sign: towards +z.
Eigen::Vector2d cloud_facing(const PoseSequence& seq) {
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int64_t t = 0; t < seq.frames; ++t) {
    if (!seq.is_valid(t)) continue;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int j = 0; j < seq.joints(); ++j) mean += Eigen::Vector2d(seq.at(t, j).x(), seq.at(t, j).z());
    mean /= seq.joints();
    for (int j = 0; j < seq.joints(); ++j) {
      const Eigen::Vector2d d = Eigen::Vector2d(seq.at(t, j).x(), seq.at(t, j).z()) - mean;
      cov += d * d.transpose();
    }
  }
  Eigen::Vector2d minor = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvectors().col(0);
  return minor.y() < 0 || (minor.y() == 0 && minor.x() < 0) ? Eigen::Vector2d(-minor) : minor;
}

cv::Scalar mix(const cv::Scalar& a, const cv::Scalar& b, double w) { return a * (1 - w) + b * w; }

cv::Point fixed_point(const Vector2f& p) {
  return {static_cast<int>(std::lround(p.x() * (1 << kShift))), static_cast<int>(std::lround(p.y() * (1 << kShift)))};
}

// Draws the world segment a-b, clipped to the near plane so points behind the camera never project.
void draw_segment(cv::Mat& img, const Camera& cam, Vector3f a, Vector3f b, const cv::Scalar& colour, int thickness) {
  const float da = cam.depth(a) - kNearM, db = cam.depth(b) - kNearM;
  if (da < 0 && db < 0) return;
  if (da < 0) a += (b - a) * (da / (da - db));
  if (db < 0) b += (a - b) * (db / (db - da));
  cv::line(img, fixed_point(cam.project(a)), fixed_point(cam.project(b)), colour, thickness, cv::LINE_AA, kShift);
}

// Distance from `target` at which every point lies inside the margin, for a camera whose orientation
// is that of `unit`. A point at camera coordinates (x, y, z) relative to the target is at depth d + z;
// it is inside when f |x| / (d + z) <= the usable half-width, i.e. d >= f |x| / half_w - z (likewise
// for y), and it must stay in front of the near plane.
double fit_distance(const std::vector<Vector3f>& points, const Camera& unit, const Vector3f& target,
                    const RenderOptions& o) {
  const double half_w = 0.5 * o.width * (1 - 2 * o.margin), half_h = 0.5 * o.height * (1 - 2 * o.margin);
  double d = 0;
  for (const Vector3f& world : points) {
    const Vector3f p = unit.rotation * (world - target);
    d = std::max({d, unit.focal_px * std::abs(p.x()) / half_w - p.z(), unit.focal_px * std::abs(p.y()) / half_h - p.z(),
                  2.0 * kNearM - p.z()});
  }
  return d;
}

// 0.5 m grid on the floor under the motion and one metre beyond it.
void draw_grid(cv::Mat& img, const Camera& cam) {
  const Vector3f lo = cam.motion_min - Vector3f(1, 0, 1), hi = cam.motion_max + Vector3f(1, 0, 1);
  const float floor_y = cam.motion_min.y();
  float step = 0.5f;
  while ((hi - lo).maxCoeff() / step > 400) step *= 2;  // a 500 m walk does not draw 1000 lines
  const float x0 = std::floor(lo.x() / step) * step, z0 = std::floor(lo.z() / step) * step;
  const float x1 = std::ceil(hi.x() / step) * step, z1 = std::ceil(hi.z() / step) * step;
  for (float x = x0; x <= x1 + 1e-4f; x += step)
    draw_segment(img, cam, {x, floor_y, z0}, {x, floor_y, z1}, kGridColour, 1);
  for (float z = z0; z <= z1 + 1e-4f; z += step)
    draw_segment(img, cam, {x0, floor_y, z}, {x1, floor_y, z}, kGridColour, 1);
}

// The root's path on the floor: the whole clip faint, frames up to t darker; broken at invalid frames.
void draw_trail(cv::Mat& img, const PoseSequence& seq, int64_t t, const Camera& cam) {
  const int64_t stride = std::max<int64_t>(1, (seq.frames + kMaxTrailPoints - 1) / kMaxTrailPoints);
  const float floor_y = cam.motion_min.y();
  auto on_floor = [&](int64_t k) { return Vector3f(seq.at(k, 0).x(), floor_y, seq.at(k, 0).z()); };
  for (int pass = 0; pass < 2; ++pass) {
    const int64_t end = pass == 0 ? seq.frames - 1 : t;
    const cv::Scalar colour = pass == 0 ? cv::Scalar(205, 205, 205) : cv::Scalar(150, 150, 150);
    int64_t prev = -1;
    for (int64_t k = 0; k <= end; k = (k + stride > end && k < end) ? end : k + stride) {
      if (!seq.is_valid(k)) {
        prev = -1;
        continue;
      }
      if (prev >= 0) draw_segment(img, cam, on_floor(prev), on_floor(k), colour, 2);
      prev = k;
    }
  }
}

// Bones and joint dots of frame t, far to near (painter's algorithm), with a floor shadow under them.
void draw_skeleton(cv::Mat& img, const PoseSequence& seq, int64_t t, const Camera& cam, const RenderOptions& o) {
  const auto bones = seq.skeleton.bones();
  const std::vector<BodySide> sides = body_sides(seq.skeleton);
  // Width per bone, metres: short bones (fingers, toes) get thinner so a 100-joint rig stays readable.
  std::vector<float> bone_w(bones.size()), joint_w(seq.joints(), 0.0f);
  for (size_t b = 0; b < bones.size(); ++b) {
    const auto [p, c] = bones[b];
    bone_w[b] = std::min<float>(o.bone_width_m, 0.5f * (seq.at(t, c) - seq.at(t, p)).norm());
    joint_w[p] = std::max(joint_w[p], bone_w[b]), joint_w[c] = std::max(joint_w[c], bone_w[b]);
  }
  auto px = [&](float width_m, float depth) {
    return std::clamp(static_cast<int>(std::lround(cam.focal_px * width_m / depth)), 1, 60);
  };
  const float floor_y = cam.motion_min.y();
  auto shadow = [&](Vector3f v) {
    v.y() = floor_y;
    return v;
  };
  for (size_t b = 0; b < bones.size(); ++b) {
    const Vector3f a = shadow(seq.at(t, bones[b].first)), c = shadow(seq.at(t, bones[b].second));
    draw_segment(img, cam, a, c, kShadowColour, px(bone_w[b], std::max(kNearM, cam.depth((a + c) / 2))));
  }
  struct Item {
    float depth;
    int bone;  // -1: the dot of `joint`
    int joint;
  };
  std::vector<Item> items;
  float near = std::numeric_limits<float>::max(), far = 0;
  for (int j = 0; j < seq.joints(); ++j) {
    const float d = cam.depth(seq.at(t, j));
    near = std::min(near, d), far = std::max(far, d);
    items.push_back({d - 1e-3f, -1, j});  // a dot lies on top of the bones that meet there
  }
  for (size_t b = 0; b < bones.size(); ++b)
    items.push_back({cam.depth((seq.at(t, bones[b].first) + seq.at(t, bones[b].second)) / 2), static_cast<int>(b), 0});
  std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) { return x.depth > y.depth; });
  auto colour_of = [&](int joint, float depth) {  // far parts fade towards the background: depth cue
    const BodySide s = sides[joint];
    const cv::Scalar base = s == BodySide::kLeft ? kLeftColour : s == BodySide::kRight ? kRightColour : kCentreColour;
    return mix(base, kBackground, 0.35 * std::clamp((depth - near) / std::max(far - near, 1.0f), 0.0f, 1.0f));
  };
  for (const Item& it : items) {
    if (it.depth < kNearM) continue;
    if (it.bone >= 0) {
      const auto [p, c] = bones[it.bone];
      draw_segment(img, cam, seq.at(t, p), seq.at(t, c), colour_of(c, it.depth), px(bone_w[it.bone], it.depth));
    } else if (joint_w[it.joint] > 0) {
      const cv::Scalar dot = mix(colour_of(it.joint, it.depth), cv::Scalar(0, 0, 0), 0.25);
      const int radius = std::max(1, static_cast<int>(std::lround(0.65 * px(joint_w[it.joint], it.depth))));
      cv::circle(img, fixed_point(cam.project(seq.at(t, it.joint))), radius << kShift, dot, cv::FILLED, cv::LINE_AA,
                 kShift);
    }
  }
}

// Top line "frame t / T   time s   action   file" (t counted from 0, as `reenact frames` names
// dumps) and a left/right colour key at the top right; "no pose" in the middle of invalid frames.
void draw_overlay(cv::Mat& img, const PoseSequence& seq, int64_t t, const RenderOptions& o) {
  const double scale = 0.55 * o.height / 720.0;
  const int thick = scale > 0.9 ? 2 : 1, font = cv::FONT_HERSHEY_SIMPLEX;
  char head[64];
  std::snprintf(head, sizeof head, "frame %lld / %lld   %.2f s", static_cast<long long>(t),
                static_cast<long long>(seq.frames), static_cast<double>(t) / seq.fps);
  std::string text = head;
  if (!seq.action.empty()) text += "   " + seq.action;
  if (!seq.source.empty()) text += "   " + std::filesystem::path(seq.source).filename().string();
  int base = 0;
  const cv::Size size = cv::getTextSize(text, font, scale, thick, &base);
  const int pad = std::max(6, o.height / 60);
  cv::putText(img, text, {pad, pad + size.height}, font, scale, kTextColour, thick, cv::LINE_AA);
  int x = o.width - pad;
  for (const auto& [label, colour] : {std::pair{"right", kRightColour}, std::pair{"left", kLeftColour}}) {
    const cv::Size s = cv::getTextSize(label, font, scale, thick, &base);
    x -= s.width;
    cv::putText(img, label, {x, pad + s.height}, font, scale, kTextColour, thick, cv::LINE_AA);
    x -= s.height + pad / 2;
    cv::line(img, {x, pad + s.height / 2}, {x + s.height, pad + s.height / 2}, colour, std::max(2, s.height / 3),
             cv::LINE_AA);
    x -= 2 * pad;
  }
  if (!seq.is_valid(t)) {
    const cv::Size s = cv::getTextSize("no pose", font, 2 * scale, 2 * thick, &base);
    cv::putText(img, "no pose", {(o.width - s.width) / 2, (o.height + s.height) / 2}, font, 2 * scale,
                cv::Scalar(150, 150, 150), 2 * thick, cv::LINE_AA);
  }
}

}  // namespace

void RenderOptions::validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    char v[32];
    std::snprintf(v, sizeof v, "%g", value);
    throw Error(ErrorCode::kConfig, "render." + field + " = " + v + ": " + rule);
  };
  if (width < 16 || width > 8192) fail("width", width, "must be in 16..8192 pixels");
  if (height < 16 || height > 8192) fail("height", height, "must be in 16..8192 pixels");
  if (!(elevation_deg >= -89 && elevation_deg <= 89)) fail("elevation_deg", elevation_deg, "must be in -89..89");
  if (std::isinf(azimuth_deg)) fail("azimuth_deg", azimuth_deg, "must be finite, or NAN for automatic");
  if (!(fov_deg > 1 && fov_deg < 170)) fail("fov_deg", fov_deg, "must be in (1, 170) degrees");
  if (!(margin >= 0 && margin < 0.45)) fail("margin", margin, "must be in [0, 0.45)");
  if (!(bone_width_m > 0 && bone_width_m <= 1)) fail("bone_width_m", bone_width_m, "must be in (0, 1] metres");
}

Camera Camera::look_at(const Vector3f& eye, const Vector3f& target, double fov_deg, int width, int height) {
  Camera c;
  c.eye = eye;
  const Vector3f forward = (target - eye).normalized();
  Vector3f right = forward.cross(Vector3f::UnitY());
  right = right.norm() < 1e-6f ? Vector3f::UnitX() : right.normalized();  // looking straight down or up
  c.rotation.row(0) = right;
  c.rotation.row(1) = right.cross(forward);
  c.rotation.row(2) = forward;
  c.focal_px = static_cast<float>(0.5 * height / std::tan(rad(fov_deg) / 2));
  c.centre_px = {0.5f * (width - 1), 0.5f * (height - 1)};  // OpenCV draws integer coordinates at pixel centres
  c.width = width, c.height = height;
  return c;
}

Vector2f Camera::project(const Vector3f& world) const {
  const Vector3f p = to_camera(world);
  return {centre_px.x() + focal_px * p.x() / p.z(), centre_px.y() - focal_px * p.y() / p.z()};
}

double facing_azimuth_deg(const PoseSequence& seq) {
  Eigen::Vector3d left = Eigen::Vector3d::Zero();  // sum of left - right over pairs and frames
  double length = 0;
  bool any = false;
  const auto pairs = mirrored_pairs(seq.skeleton);
  for (int64_t t = 0; t < seq.frames; ++t) {
    if (!seq.is_valid(t)) continue;
    any = true;
    for (const auto& [l, r] : pairs) {
      const Eigen::Vector3d d = (seq.at(t, l) - seq.at(t, r)).cast<double>();
      left += d, length += d.norm();
    }
  }
  if (!any) return 0.0;
  // Facing = left x up (right-handed, y up): a person whose left is +x faces +z.
  const Eigen::Vector3d facing = left.cross(Eigen::Vector3d::UnitY());
  Eigen::Vector2d horizontal(facing.x(), facing.z());
  // Pairs that cancel out (a clip that turns round) say nothing; use the body's shape instead.
  if (horizontal.norm() <= 0.05 * length || length == 0) horizontal = cloud_facing(seq);
  return std::atan2(horizontal.x(), horizontal.y()) * 180.0 / kPi;
}

Camera frame_motion(const PoseSequence& seq, const RenderOptions& o) {
  o.validate();
  // The joints themselves are fitted, not the corners of their box: a diagonal walk leaves most of
  // its box empty, and fitting the corners would show it small in the middle of the picture.
  std::vector<Vector3f> points;
  for (int64_t t = 0; t < seq.frames; ++t)
    for (int j = 0; seq.is_valid(t) && j < seq.joints(); ++j) points.push_back(seq.at(t, j));
  if (points.empty())  // nothing to frame: a 1.8 m person standing at the origin
    for (int k = 0; k < 8; ++k) points.emplace_back(k & 1 ? 0.3f : -0.3f, k & 2 ? 1.8f : 0, k & 4 ? 0.3f : -0.3f);
  Vector3f lo = points[0], hi = points[0];
  for (const Vector3f& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double az = std::isnan(o.azimuth_deg) ? facing_azimuth_deg(seq) : o.azimuth_deg;
  const double el = o.elevation_deg;
  const Vector3f dir(static_cast<float>(std::cos(rad(el)) * std::sin(rad(az))), static_cast<float>(std::sin(rad(el))),
                     static_cast<float>(std::cos(rad(el)) * std::cos(rad(az))));  // from the target to the camera
  Vector3f target = (lo + hi) / 2;
  Camera cam;
  for (int pass = 0;; ++pass) {
    const Camera unit = Camera::look_at(target + dir, target, o.fov_deg, o.width, o.height);
    const double d = fit_distance(points, unit, target, o);
    cam = Camera::look_at(target + dir * static_cast<float>(d), target, o.fov_deg, o.width, o.height);
    if (pass == 3) break;
    // Perspective makes the picture lopsided (the near end of a walk looks bigger than the far end):
    // slide the camera so the projected motion is centred, then fit the distance again.
    Vector2f plo = cam.project(points[0]), phi = plo;
    for (const Vector3f& p : points) plo = plo.cwiseMin(cam.project(p)), phi = phi.cwiseMax(cam.project(p));
    const Vector2f off = ((plo + phi) / 2 - cam.centre_px) * static_cast<float>(d / cam.focal_px);
    target += cam.rotation.row(0).transpose() * off.x() - cam.rotation.row(1).transpose() * off.y();
  }
  cam.azimuth_deg = az, cam.elevation_deg = el;
  cam.motion_min = lo, cam.motion_max = hi;
  return cam;
}

cv::Mat render_frame(const PoseSequence& seq, int64_t t, const Camera& camera, const RenderOptions& o) {
  if (t < 0 || t >= seq.frames)
    throw Error(ErrorCode::kInternal, "render_frame: frame " + std::to_string(t) + " outside 0.." +
                                          std::to_string(seq.frames - 1));
  o.validate();
  cv::Mat img(o.height, o.width, CV_8UC3, kBackground);
  if (o.ground_grid) draw_grid(img, camera);
  if (o.trail && seq.joints() > 0) draw_trail(img, seq, t, camera);
  if (seq.is_valid(t)) draw_skeleton(img, seq, t, camera, o);
  if (o.overlay) draw_overlay(img, seq, t, o);
  return img;
}

io::Rational video_frame_rate(double fps) {
  const double n = std::round(fps);
  if (n >= 1 && std::abs(fps - n) < 1e-6 * fps) return {static_cast<int64_t>(n), 1};
  const double ntsc = std::round(fps * 1.001);  // 29.97 is 30000/1001 rounded by whoever wrote it
  if (ntsc >= 1 && std::abs(fps - ntsc / 1.001) < 5e-4) return {static_cast<int64_t>(ntsc) * 1000, 1001};
  const int64_t num = std::max<int64_t>(1, std::llround(fps * 1000)), g = std::gcd(num, int64_t{1000});
  return {num / g, 1000 / g};
}

void render_video(const PoseSequence& seq, const std::string& out_path, const RenderOptions& options,
                  const std::function<void(int64_t done, int64_t total)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  options.validate();
  const std::string where = seq.source.empty() ? "pose sequence" : seq.source;
  seq.validate(where);
  if (seq.frames <= 0) throw Error(ErrorCode::kInput, "'" + where + "': no frames to render");
  const Camera camera = frame_motion(seq, options);
  io::WriterOptions writer;
  writer.fps = video_frame_rate(seq.fps);
  spdlog::debug("render: {}x{} elevation {} azimuth {:.1f} fov {} margin {} bone_width_m {} grid {} trail {} "
                "overlay {} fps {}",
                options.width, options.height, options.elevation_deg, camera.azimuth_deg, options.fov_deg,
                options.margin, options.bone_width_m, options.ground_grid, options.trail, options.overlay,
                writer.fps.str());
  io::VideoWriter out(out_path, options.width, options.height, writer);
  for (int64_t t = 0; t < seq.frames; ++t) {
    out.write(render_frame(seq, t, camera, options));
    if (progress) progress(t + 1, seq.frames);
  }
  out.close();
  spdlog::info("render: {} frames of {} joints -> '{}' at {} fps in {:.1f} s", seq.frames, seq.joints(), out_path,
               writer.fps.str(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

}  // namespace reenact::pipeline
