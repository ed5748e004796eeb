#include "pose/pose_smoother.h"

#include "pose/tracker.h"

namespace reenact::pose {

PoseSmoother::PoseSmoother(const TrackerOptions& options)
    : body_(options.landmark_filter, ValueScaling::kObjectSize),
      aux_(options.aux_filter, ValueScaling::kObjectSize),
      world_(options.world_filter, ValueScaling::kNone) {}

void PoseSmoother::reset() {
  body_.reset(), aux_.reset(), world_.reset(), visibility_.reset();
}

void PoseSmoother::apply(const PoseLandmarks& in, double pts_s, PoseLandmarks& out) {
  std::vector<Eigen::Vector3f> body, aux, world(in.world_m.begin(), in.world_m.end());
  std::vector<float> visibility;
  for (const Landmark& l : in.body) body.push_back(l.image_px), visibility.push_back(l.visibility);
  for (const Landmark& l : in.aux) aux.push_back(l.image_px);
  body = body_.apply(body, pts_s);
  aux = aux_.apply(aux, pts_s);
  world = world_.apply(world, pts_s);
  visibility = visibility_.apply(visibility);
  if (&out != &in) out = in;
  for (int j = 0; j < kBodyLandmarkCount; ++j) {
    out.body[j].image_px = body[j];
    out.body[j].visibility = visibility[j];
    out.world_m[j] = world[j];
  }
  for (int j = 0; j < kAuxLandmarkCount; ++j) out.aux[j].image_px = aux[j];
}

}  // namespace reenact::pose
