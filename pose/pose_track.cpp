#include "pose/pose_track.h"

#include "io/core/error.h"
#include "pose/h36m_from_blazepose.h"

namespace reenact::pose {

int64_t PoseTrack::found() const {
  int64_t n = 0;
  for (const FramePose& f : frames) n += f.found;
  return n;
}

PoseTrack assemble_track(std::vector<FramePose> frames, int width, int height, double fps, const std::string& source,
                         const PoseConfig& config, const std::vector<SceneSegment>& scene) {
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
  track.camera = estimate_camera(inputs, width, height, config.lifting, scene);  // every frame, in order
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
  // What a track read back needs to be the track written (the --json reports of `reenact pose`).
  const FocalEstimate& e = track.camera.focal_estimate;
  npz.set("camera_focal_estimate", NpyArray::doubles({double(e.determined), e.focal_px, e.low_px, e.high_px,
                                                      e.path_tilt_range_deg}, {5}));
  npz.set("camera_focal_note", NpyArray::string(e.note));
  npz.set("camera_floor_vectors", NpyArray::scalar(track.camera.floor_vectors));
  const SceneVerticals& v = track.camera.verticals;
  npz.set("camera_verticals", NpyArray::doubles({double(v.found), v.up.x(), v.up.y(), v.up.z(), double(v.segments),
                                                 double(v.inliers), v.spread, v.residual_deg, v.uncertainty_deg,
                                                 track.camera.up_to_verticals_deg}, {10}));
  npz.set("camera_verticals_note", NpyArray::string(v.note));
  const SideReport& sr = track.sides;
  std::vector<double> sides = {double(sr.swapped_frames), double(sr.swapped[0]), double(sr.swapped[1]),
                               double(sr.swapped[2]), double(sr.depth_mirrored_frames)};
  for (const SideContinuity* c : {&sr.model, &sr.output})
    sides.insert(sides.end(), {double(c->pairs), double(c->jumps), double(c->depth_flips), c->mean_motion, c->mean_mirrored});
  npz.set("sides_report", NpyArray::doubles(sides, {15}));
  return npz;
}

PoseTrack track_from_npz(const io::NpzArchive& npz) {
  PoseTrack track;
  const std::string& file = npz.path();
  track.body = from_npz(npz);
  const int64_t T = track.body.frames;
  const std::vector<float> image = npz.get("landmarks_image").to_floats(), world = npz.get("landmarks_world").to_floats();
  const std::vector<float> roi = npz.get("roi").to_floats(), scores = npz.get("scores").to_floats();
  const std::vector<double> pts = npz.get("pts_s").to_doubles();
  const std::vector<int64_t> swapped = npz.get("sides_swapped").to_ints();
  if (static_cast<int64_t>(image.size()) != T * 165 || static_cast<int64_t>(world.size()) != T * 99 ||
      static_cast<int64_t>(roi.size()) != T * 4 || static_cast<int64_t>(scores.size()) != T * 2 ||
      static_cast<int64_t>(pts.size()) != T || static_cast<int64_t>(swapped.size()) != T)
    throw Error(ErrorCode::kInput, "pose track '" + file + "': its per-frame arrays do not match its " +
                                       std::to_string(T) + " frames");
  track.frames.resize(static_cast<size_t>(T));
  for (int64_t t = 0; t < T; ++t) {
    FramePose& f = track.frames[t];
    f.index = t;
    f.pts_s = pts[t];
    f.sides_swapped = static_cast<unsigned>(swapped[t]) & 7u;
    f.depth_mirrored = (swapped[t] & 8) != 0;
    f.found = track.body.is_valid(t);
    if (!f.found) continue;
    for (int j = 0; j < 33; ++j) {
      const float* p = image.data() + (t * 33 + j) * 5;
      Landmark& l = f.landmarks.body[j];
      l.image_px = {p[0], p[1], p[2]}, l.visibility = p[3], l.presence = p[4];
      f.landmarks.world_m[j] = {world[(t * 33 + j) * 3], world[(t * 33 + j) * 3 + 1], world[(t * 33 + j) * 3 + 2]};
    }
    f.raw = f.landmarks;
    f.roi.centre_px = {roi[t * 4], roi[t * 4 + 1]}, f.roi.side_px = roi[t * 4 + 2], f.roi.rotation_rad = roi[t * 4 + 3];
    f.detection_score = scores[t * 2], f.pose_score = scores[t * 2 + 1];
  }
  LiftedCamera& c = track.camera;
  const std::vector<int64_t> size = npz.get("image_size").to_ints();
  const std::vector<double> principal = npz.get("camera_principal_px").to_doubles(),
                            up = npz.get("camera_up_from_camera").to_doubles();
  if (size.size() != 2 || principal.size() != 2 || up.size() != 9)
    throw Error(ErrorCode::kInput, "pose track '" + file + "': malformed camera arrays");
  c.width = static_cast<int>(size[0]), c.height = static_cast<int>(size[1]);
  c.focal_px = npz.get("camera_focal_px").to_scalar();
  c.principal_px = {principal[0], principal[1]};
  for (int i = 0; i < 9; ++i) c.up_from_camera(i / 3, i % 3) = up[i];
  c.focal_source = npz.get("camera_focal_source").to_strings().at(0);
  c.up_source = npz.get("camera_up_source").to_strings().at(0);
  c.up_residual_deg = npz.get("camera_up_residual_deg").to_scalar();
  c.lean_deg = npz.get("camera_lean_deg").to_scalar();
  track.landmark_model = npz.get("landmark_model").to_strings().at(0);
  if (npz.has("camera_focal_estimate")) {  // tracks written before these were kept lack them
    const std::vector<double> e = npz.get("camera_focal_estimate").to_doubles();
    if (e.size() == 5)
      c.focal_estimate = {e[0] != 0, e[1], e[2], e[3], e[4], npz.get("camera_focal_note").to_strings().at(0)};
    c.floor_vectors = static_cast<int>(npz.get("camera_floor_vectors").to_scalar());
  }
  if (npz.has("camera_verticals")) {  // likewise
    const std::vector<double> v = npz.get("camera_verticals").to_doubles();
    if (v.size() == 10) {
      SceneVerticals& s = c.verticals;
      s.found = v[0] != 0, s.up = {v[1], v[2], v[3]}, s.segments = static_cast<int>(v[4]), s.inliers = static_cast<int>(v[5]);
      s.spread = v[6], s.residual_deg = v[7], s.uncertainty_deg = v[8], c.up_to_verticals_deg = v[9];
      s.note = npz.get("camera_verticals_note").to_strings().at(0);
    }
  }
  if (npz.has("sides_report")) {
    const std::vector<double> s = npz.get("sides_report").to_doubles();
    if (s.size() == 15) {
      SideReport& r = track.sides;
      r.swapped_frames = int64_t(s[0]), r.swapped[0] = int64_t(s[1]), r.swapped[1] = int64_t(s[2]);
      r.swapped[2] = int64_t(s[3]), r.depth_mirrored_frames = int64_t(s[4]);
      int k = 5;
      for (SideContinuity* x : {&r.model, &r.output}) {
        x->pairs = int64_t(s[k]), x->jumps = int64_t(s[k + 1]), x->depth_flips = int64_t(s[k + 2]);
        x->mean_motion = s[k + 3], x->mean_mirrored = s[k + 4];
        k += 5;
      }
    }
  }
  return track;
}

void save_pose_track(const PoseTrack& track, const std::string& path) { track_to_npz(track).write(path); }

}  // namespace reenact::pose
