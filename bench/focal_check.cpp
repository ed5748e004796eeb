// The focal length and up direction that `reenact pose` finds (pose/lifting.h), re-run on the
// landmarks of pose tracks, against a camera whose calibration is published: PETS 2009 S2L1
// View_001, which is OpenCV's sample video vtest.avi (768x576, 795 frames; same scene, size and
// length). Its projection matrix (Tsai calibration, millimetres; as quoted in the public repository
// gustavofuhr/selfcalib_poles, nonlinear_optimization/pets_config.m) gives K and the world's up
// (+Z, the ground plane is Z = 0) in camera axes.
//   focal_check TRACK.npz...            every track: where f came from, the floor's estimate
//   focal_check --pets09 vtest.npz      plus the error against the calibration, and the up error
//                                       with the estimated f and with the 60-degree assumption
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "io/npz.h"
#include "bench/pets09.h"
#include "pose/lifting.h"

using namespace reenact;

namespace {

std::vector<pose::LiftInput> inputs_of(const io::NpzArchive& npz, int* width, int* height) {
  const std::vector<int64_t> size = npz.get("image_size").to_ints();
  *width = static_cast<int>(size.at(0)), *height = static_cast<int>(size.at(1));
  const std::vector<float> image = npz.get("landmarks_image").to_floats(), world = npz.get("landmarks_world").to_floats();
  const std::vector<int64_t> valid = npz.get("valid").to_ints();
  std::vector<pose::LiftInput> frames(valid.size());
  for (size_t t = 0; t < valid.size(); ++t) {
    if (!valid[t]) continue;
    for (int j = 0; j < 33; ++j) {
      const float* p = image.data() + (t * 33 + j) * 5;
      const float* w = world.data() + (t * 33 + j) * 3;
      frames[t].image_px.emplace_back(p[0], p[1]);
      frames[t].visibility.push_back(p[3]);
      frames[t].world_m.emplace_back(w[0], w[1], w[2]);
    }
  }
  return frames;
}

double fov_deg(double focal, int width) { return 2 * std::atan(0.5 * width / focal) * 180 / M_PI; }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

// Up in camera axes (x right, y down, z away) of a LiftedCamera.
Eigen::Vector3d up_in_camera(const pose::LiftedCamera& cam) { return cam.up_from_camera.transpose() * Eigen::Vector3d::UnitY(); }

}  // namespace

int main(int argc, char** argv) {
  bool pets = false;
  std::vector<std::string> tracks;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--pets09") pets = true;
    else tracks.push_back(a);
  }
  if (tracks.empty()) {
    std::fprintf(stderr, "usage: focal_check [--pets09] TRACK.npz...\n");
    return 2;
  }
  std::printf("| track | focal source | focal px | fov deg | floor estimate px (68%% interval) | path tilt range deg | note |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const std::string& path : tracks) {
    int width = 0, height = 0;
    const std::vector<pose::LiftInput> frames = inputs_of(io::NpzArchive::read(path), &width, &height);
    const pose::LiftedCamera cam = pose::estimate_camera(frames, width, height, {});
    const pose::FocalEstimate& e = cam.focal_estimate;
    std::printf("| %s | %s | %.0f | %.1f | %.0f (%.0f-%.0f) | %.1f | %s |\n", path.c_str(), cam.focal_source.c_str(),
                cam.focal_px, fov_deg(cam.focal_px, width), e.focal_px, e.low_px, e.high_px, e.path_tilt_range_deg,
                e.note.c_str());
    if (!pets) continue;
    const bench::Calibration truth = bench::pets09_view001();
    pose::LiftOptions assumed;
    assumed.estimate_focal = false;
    const pose::LiftedCamera fixed = pose::estimate_camera(frames, width, height, assumed);
    std::printf("\nPETS 2009 View_001 calibration: fx %.1f, fy %.1f px (fov %.1f deg), principal point (%.1f, %.1f); "
                "camera pitched %.1f deg down\n\n",
                truth.K(0, 0), truth.K(1, 1), fov_deg(truth.K(0, 0), width), truth.K(0, 2), truth.K(1, 2),
                std::asin(std::clamp(truth.up.z(), -1.0, 1.0)) * 180 / M_PI);
    // Pitch: up's lean towards the camera's viewing direction; roll: sideways (deg).
    auto pitch = [](const Eigen::Vector3d& u) { return std::atan2(u.z(), -u.y()) * 180 / M_PI; };
    auto roll = [](const Eigen::Vector3d& u) { return std::atan2(u.x(), -u.y()) * 180 / M_PI; };
    std::printf("| lifting | focal px | focal error | up error deg | pitch / roll deg | up source |\n|---|---|---|---|---|---|\n");
    std::printf("| calibration | %.0f | | | %.1f / %.1f | |\n", truth.K(0, 0), pitch(truth.up), roll(truth.up));
    for (const auto* c : {&fixed, &cam}) {
      const Eigen::Vector3d u = up_in_camera(*c);
      std::printf("| %s | %.0f | %+.1f %% | %.1f | %.1f / %.1f | %s |\n", c == &fixed ? "60 deg assumed" : cam.focal_source.c_str(),
                  c->focal_px, 100 * (c->focal_px / truth.K(0, 0) - 1), angle_deg(u, truth.up), pitch(u), roll(u),
                  c->up_source.c_str());
    }
  }
  return 0;
}
