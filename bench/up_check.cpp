// Where "up" comes from, checked: the scene's vertical vanishing direction (pose/scene_verticals.h)
// against the up of pose tracks of the same video — as the track found it, and re-estimated from
// its landmarks without the scene (the trunk, or the feet) — and, for OpenCV's vtest.avi (PETS 2009
// S2L1 View_001), against the published calibration.
//   up_check VIDEO [--pets09] [--focal PX] [--draw OUT.png] [TRACK.npz...]
// The frames looked at are the tracker's (5 spread over the video); with a track, its person is
// left out of the edges as the tracker does (the landmarks' box, grown). Focal length: --focal,
// else the first track's, else the 60-degree assumption (the calibration's with --pets09).
// Pitch: up's lean towards the viewing direction; roll: sideways (deg).
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/pets09.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pose/lifting.h"
#include "pose/pose_track.h"
#include "pose/scene_verticals.h"

using namespace reenact;

namespace {

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}
double pitch(const Eigen::Vector3d& u) { return std::atan2(u.z(), -u.y()) * 180 / M_PI; }
double roll(const Eigen::Vector3d& u) { return std::atan2(u.x(), -u.y()) * 180 / M_PI; }
Eigen::Vector3d up_in_camera(const pose::LiftedCamera& c) { return c.up_from_camera.transpose() * Eigen::Vector3d::UnitY(); }

std::vector<pose::LiftInput> inputs_of(const pose::PoseTrack& track) {
  std::vector<pose::LiftInput> frames(track.frames.size());
  for (size_t t = 0; t < track.frames.size(); ++t) {
    const pose::FramePose& f = track.frames[t];
    if (!f.found) continue;
    for (int j = 0; j < 33; ++j) {
      frames[t].world_m.push_back(f.landmarks.world_m[j]);
      frames[t].image_px.push_back(f.landmarks.body[j].image_px.head<2>());
      frames[t].visibility.push_back(f.landmarks.body[j].visibility);
    }
  }
  return frames;
}

}  // namespace

int main(int argc, char** argv) {
  std::string video;
  bool pets = false;
  double focal = 0;
  std::string draw;  // the middle frame looked at, its candidate edges drawn (green: agreeing)
  cv::Mat shown;
  std::vector<std::string> track_paths;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--pets09") pets = true;
    else if (a == "--focal" && i + 1 < argc) focal = std::stod(argv[++i]);
    else if (a == "--draw" && i + 1 < argc) draw = argv[++i];
    else if (video.empty()) video = a;
    else track_paths.push_back(a);
  }
  if (video.empty()) {
    std::fprintf(stderr, "usage: up_check VIDEO [--pets09] [--focal PX] [TRACK.npz...]\n");
    return 2;
  }
  std::vector<pose::PoseTrack> tracks;
  for (const std::string& p : track_paths) tracks.push_back(pose::track_from_npz(io::NpzArchive::read(p)));
  const bench::Calibration truth = bench::pets09_view001();
  io::VideoReader reader(video);
  const int W = reader.frame_width(), H = reader.frame_height();
  if (focal <= 0) focal = pets ? truth.K(0, 0) : !tracks.empty() ? tracks[0].camera.focal_px : 0.5 * W / std::tan(M_PI / 6);
  const Eigen::Vector2d c = pets ? Eigen::Vector2d(truth.K(0, 2), truth.K(1, 2)) : Eigen::Vector2d(0.5 * W, 0.5 * H);
  // The tracker's frames (pose/video_track.cpp): 5 spread over the video.
  const int64_t total = reader.info().frame_count, step = std::max<int64_t>(1, total / 5);
  std::vector<pose::SceneSegment> segments;
  io::Frame f;
  for (int64_t n = 0; reader.read(f); ++n) {
    if (n % step != step / 2 || n / step >= 5) continue;
    const bool posed = !tracks.empty() && n < static_cast<int64_t>(tracks[0].frames.size());
    const cv::Mat exclude = posed ? pose::person_exclusion(tracks[0].frames[n], f.bgr.size())
                                  : cv::Mat(f.bgr.size(), CV_8U, cv::Scalar(0));
    const auto s = pose::scene_segments(f.bgr, exclude);
    if (n / step == 2) shown = f.bgr.clone(), shown.setTo(cv::Scalar(255, 0, 255), exclude);
    segments.insert(segments.end(), s.begin(), s.end());
  }
  const pose::SceneVerticals v = pose::vertical_direction(segments, focal, c, W);
  if (!draw.empty() && !shown.empty()) {
    for (const pose::SceneSegment& s : segments) {
      const Eigen::Vector3d a((s.a.x() - c.x()) / focal, (s.a.y() - c.y()) / focal, 1), b((s.b.x() - c.x()) / focal, (s.b.y() - c.y()) / focal, 1);
      const double tol = std::max(std::sin(pose::kVerticalInlier_deg * M_PI / 180), 1.0 / (s.b - s.a).norm());
      const bool in = std::abs(a.cross(b).normalized().dot(v.up)) <= tol;
      cv::line(shown, cv::Point2d(s.a.x(), s.a.y()), cv::Point2d(s.b.x(), s.b.y()), in ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255), 2);
    }
    cv::imwrite(draw, shown);
    if (pets && std::getenv("UP_CHECK_VERBOSE"))
      for (const pose::SceneSegment& s : segments) {
        const Eigen::Vector3d a((s.a.x() - c.x()) / focal, (s.a.y() - c.y()) / focal, 1), b((s.b.x() - c.x()) / focal, (s.b.y() - c.y()) / focal, 1);
        std::printf("segment (%.0f,%.0f)-(%.0f,%.0f): %.2f deg from the calibrated up's plane\n", s.a.x(), s.a.y(), s.b.x(), s.b.y(),
                    std::asin(std::abs(a.cross(b).normalized().dot(truth.up))) * 180 / M_PI);
      }
  }
  std::printf("%s: %dx%d, focal %.0f px; scene verticals: %s — %s\n\n", video.c_str(), W, H, focal,
              v.found ? "found" : "not used", v.note.c_str());
  std::printf("| up from | pitch / roll (deg) | angle to verticals (deg) |%s\n|---|---|---|%s\n",
              pets ? " error vs calibration (deg) |" : "", pets ? "---|" : "");
  auto row = [&](const std::string& name, const Eigen::Vector3d& u) {
    std::printf("| %s | %.1f / %.1f | %.1f |", name.c_str(), pitch(u), roll(u), angle_deg(u, v.up));
    if (pets) std::printf(" %.1f |", angle_deg(u, truth.up));
    std::printf("\n");
  };
  if (pets) row("calibration", truth.up);
  row(std::string("scene verticals") + (v.found ? "" : " (not used)"), v.up);
  for (size_t i = 0; i < tracks.size(); ++i) {
    const pose::LiftedCamera& cam = tracks[i].camera;
    row(track_paths[i] + " as tracked (" + cam.up_source + ")", up_in_camera(cam));
    pose::LiftOptions o;
    o.focal_px = cam.focal_px;
    const std::vector<pose::LiftInput> in = inputs_of(tracks[i]);
    const pose::LiftedCamera without = pose::estimate_camera(in, W, H, o);
    row(track_paths[i] + " without the scene (" + without.up_source + ")", up_in_camera(without));
    const pose::LiftedCamera with = pose::estimate_camera(in, W, H, o, segments);
    row(track_paths[i] + " with these verticals (" + with.up_source + ")", up_in_camera(with));
    // The body's own axes, averaged over the frames: hips -> shoulders, ankles -> shoulders.
    Eigen::Vector3d trunk = Eigen::Vector3d::Zero(), standing = Eigen::Vector3d::Zero();
    for (const pose::LiftInput& f : in) {
      if (f.world_m.size() < 33) continue;
      const Eigen::Vector3d sh = (0.5f * (f.world_m[11] + f.world_m[12])).cast<double>();
      trunk += (sh - (0.5f * (f.world_m[23] + f.world_m[24])).cast<double>()).normalized();
      standing += (sh - (0.5f * (f.world_m[27] + f.world_m[28])).cast<double>()).normalized();
    }
    row(track_paths[i] + ": mean trunk, hips to shoulders", trunk);
    row(track_paths[i] + ": mean standing axis, ankles to shoulders", standing);
  }
  return 0;
}
