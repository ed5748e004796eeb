#include "pose/pose_track.h"

#include "io/error.h"
#include "pose/h36m_from_blazepose.h"

namespace reenact::pose {

int64_t PoseTrack::found() const {
  int64_t n = 0;
  for (const FramePose& f : frames) n += f.found;
  return n;
}

PoseTrack assemble_track(std::vector<FramePose> frames, int width, int height, double fps, const std::string& source,
                         const PoseConfig& config) {
  PoseTrack track;
  track.sides = finish_track(frames, config.tracker);
  std::vector<LiftInput> inputs(frames.size());
  int64_t found = 0;
  for (size_t t = 0; t < frames.size(); ++t) {
    frames[t].mask.release();
    int visible = 0;
    for (const Landmark& l : frames[t].landmarks.body) visible += l.visibility > 0;
    if (visible < 2) frames[t].found = false;  // cannot be placed in 3D: no pose, not a guess
    if (!frames[t].found) continue;
    LiftInput& in = inputs[t];
    for (int j = 0; j < kBodyLandmarkCount; ++j) {
      in.world_m.push_back(frames[t].landmarks.world_m[j]);
      in.image_px.push_back(frames[t].landmarks.body[j].image_px.head<2>());
      in.visibility.push_back(frames[t].landmarks.body[j].visibility);
    }
    ++found;
  }
  if (found == 0)
    throw Error(ErrorCode::kNoPerson, "no person found in '" + source + "' (" + std::to_string(frames.size()) +
                                          " frames); is a whole person visible? For small people try --tiles 256");
  track.camera = estimate_camera(inputs, width, height, config.lifting);  // every frame, in order
  track.body = PoseSequence(Skeleton::h36m17(), fps, static_cast<int64_t>(frames.size()));
  track.body.valid.assign(frames.size(), 0);
  track.body.source = source;
  track.body.format = "video";
  for (size_t t = 0; t < frames.size(); ++t) {
    if (!frames[t].found) continue;
    const std::vector<Eigen::Vector3f> lifted = lift_frame(inputs[t], track.camera);
    std::array<Eigen::Vector3f, 33> points;
    std::copy(lifted.begin(), lifted.end(), points.begin());
    const auto joints = h36m_from_blazepose(points);
    for (int j = 0; j < h36m::kCount; ++j) track.body.set(static_cast<int64_t>(t), j, joints[j]);
    track.body.valid[t] = 1;
  }
  track.frames = std::move(frames);
  return track;
}

io::NpzArchive track_to_npz(const PoseTrack& track) {
  using io::NpyArray;
  io::NpzArchive npz = to_npz(track.body);
  const int64_t T = static_cast<int64_t>(track.frames.size());
  std::vector<float> image(T * 33 * 5, 0.0f), world(T * 33 * 3, 0.0f), lifted(T * 33 * 3, 0.0f), h2d(T * 17 * 2, 0.0f);
  std::vector<float> roi(T * 4, 0.0f), scores(T * 2, 0.0f);
  std::vector<double> pts(T, 0.0);
  std::vector<int32_t> swapped(T, 0);
  for (int64_t t = 0; t < T; ++t) {
    const FramePose& f = track.frames[t];
    pts[t] = f.pts_s;
    swapped[t] = static_cast<int32_t>(f.sides_swapped | (f.depth_mirrored ? 8u : 0u));
    if (!f.found) continue;
    std::array<Eigen::Vector2f, 33> px;
    for (int j = 0; j < 33; ++j) {
      const Landmark& l = f.landmarks.body[j];
      float* p = image.data() + (t * 33 + j) * 5;
      p[0] = l.image_px.x(), p[1] = l.image_px.y(), p[2] = l.image_px.z(), p[3] = l.visibility, p[4] = l.presence;
      for (int k = 0; k < 3; ++k) world[(t * 33 + j) * 3 + k] = f.landmarks.world_m[j][k];
      px[j] = l.image_px.head<2>();
    }
    LiftInput in;
    for (int j = 0; j < 33; ++j) {
      in.world_m.push_back(f.landmarks.world_m[j]);
      in.image_px.push_back(px[j]);
      in.visibility.push_back(f.landmarks.body[j].visibility);
    }
    const auto l3 = lift_frame(in, track.camera);
    for (int j = 0; j < 33; ++j)
      for (int k = 0; k < 3; ++k) lifted[(t * 33 + j) * 3 + k] = l3[j][k];
    const auto joints = h36m_from_blazepose(px);
    for (int j = 0; j < 17; ++j) h2d[(t * 17 + j) * 2] = joints[j].x(), h2d[(t * 17 + j) * 2 + 1] = joints[j].y();
    roi[t * 4] = f.roi.centre_px.x(), roi[t * 4 + 1] = f.roi.centre_px.y(), roi[t * 4 + 2] = f.roi.side_px,
    roi[t * 4 + 3] = f.roi.rotation_rad;
    scores[t * 2] = f.detection_score, scores[t * 2 + 1] = f.pose_score;
  }
  npz.set("landmarks_image", NpyArray::floats(image, {T, 33, 5}));
  npz.set("landmarks_world", NpyArray::floats(world, {T, 33, 3}));
  npz.set("landmarks_lifted", NpyArray::floats(lifted, {T, 33, 3}));
  npz.set("h36m_image", NpyArray::floats(h2d, {T, 17, 2}));
  npz.set("roi", NpyArray::floats(roi, {T, 4}));
  npz.set("scores", NpyArray::floats(scores, {T, 2}));
  npz.set("pts_s", NpyArray::doubles(pts, {T}));
  npz.set("sides_swapped", NpyArray::int32s(swapped, {T}));
  npz.set("camera_focal_px", NpyArray::scalar(track.camera.focal_px));
  npz.set("camera_principal_px", NpyArray::doubles({track.camera.principal_px.x(), track.camera.principal_px.y()}, {2}));
  std::vector<double> r(9);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i * 3 + j] = track.camera.up_from_camera(i, j);
  npz.set("camera_up_from_camera", NpyArray::doubles(r, {3, 3}));
  npz.set("image_size", NpyArray::int64s({track.camera.width, track.camera.height}, {2}));
  npz.set("camera_focal_source", NpyArray::string(track.camera.focal_source));
  npz.set("camera_up_source", NpyArray::string(track.camera.up_source));
  npz.set("camera_up_residual_deg", NpyArray::scalar(track.camera.up_residual_deg));
  npz.set("camera_lean_deg", NpyArray::scalar(track.camera.lean_deg));
  npz.set("landmark_model", NpyArray::string(track.landmark_model));
  return npz;
}

void save_pose_track(const PoseTrack& track, const std::string& path) { track_to_npz(track).write(path); }

}  // namespace reenact::pose
