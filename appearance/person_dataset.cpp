#include "appearance/person_dataset.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "io/npz.h"
#include "io/video_reader.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/matting.h"
#include "pose/pose_models.h"
#include "pose/sides.h"
#include "pose/tracker.h"

namespace reenact::appearance {
namespace {

using io::NpyArray;
constexpr const char* kFormat = "reenact-person-dataset-1";
constexpr int kMaskMaxSide = 640;  // masks are kept at this size between the passes (BlazePose's
                                   // own mask is 256 px in its ROI, so little is lost)

struct TrackedFrame {
  int64_t index = 0;
  double pts_s = 0;
  bool found = false;
  std::array<Eigen::Vector2f, 33> px{};
  std::array<float, 33> visibility{};
  cv::Mat small_mask;  // CV_8U, frame scaled by mask_scale
};

BodyKeypoints h36m_keypoints(const TrackedFrame& f) {
  BodyKeypoints kp;
  kp.px = pose::h36m_from_blazepose(f.px);
  kp.visibility = pose::h36m_visibility_from_blazepose(f.visibility);
  return kp;
}

std::vector<TrackedFrame> track_video(const std::string& path, const DatasetOptions& options,
                                      std::shared_ptr<const pose::PoseModels> models,
                                      const pose::TrackerOptions& tracker_options, const DatasetProgress& progress,
                                      double& mask_scale) {
  io::VideoReader reader(path);
  pose::TrackerOptions t = tracker_options;
  t.segmentation = true;
  pose::PoseTracker tracker(t, std::move(models));
  mask_scale = std::min(1.0, double(kMaskMaxSide) / std::max(reader.frame_width(), reader.frame_height()));
  std::optional<pose::VideoMatting> matting;
  if (options.mask == MaskSource::kRvm)
    matting.emplace(std::make_shared<const pose::GraphModel>(pose::load_pose_model(
        options.models_dir.empty() ? pose::default_models_dir() : options.models_dir, "rvm")));
  const int64_t total = options.max_frames > 0 ? std::min(options.max_frames, reader.info().frame_count)
                                               : reader.info().frame_count;
  std::vector<TrackedFrame> out;
  std::vector<pose::FramePose> poses;
  for (io::Frame f; (options.max_frames == 0 || reader.frames_read() < options.max_frames) && reader.read(f);) {
    pose::FramePose p = tracker.process(f);
    TrackedFrame tf;
    tf.index = f.index;
    tf.pts_s = f.pts_s;
    tf.found = p.found && !p.mask.empty();
    if (tf.found) cv::resize(p.mask, tf.small_mask, cv::Size(), mask_scale, mask_scale, cv::INTER_AREA);
    if (matting) {  // every frame, found or not: RVM's recurrent state follows the video
      cv::Mat small;
      cv::resize(f.bgr, small, cv::Size(), mask_scale, mask_scale, cv::INTER_AREA);
      cv::Mat alpha = matting->next(small);
      if (tf.found) {  // other people stay out: only near the tracked person's own mask
        cv::Mat near;
        const int r = std::max(1, int(0.05 * std::max(small.cols, small.rows)));
        cv::dilate(tf.small_mask, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
        tf.small_mask = cv::min(alpha, near);
      }
    }
    p.mask.release();
    poses.push_back(std::move(p));
    out.push_back(std::move(tf));
    if (progress.frame) progress.frame(path, static_cast<int64_t>(out.size()), total);
  }
  if (const io::ReadIntegrity integrity = reader.integrity(); options.strict && integrity.damaged())
    throw Error(ErrorCode::kInput, "'" + path + "': " + integrity.describe() +
                                       "; --strict refuses it (without --strict the frames that decode are used)");
  // Left/right over the whole video, then the smoothing (the stickman's colours follow the sides).
  pose::finish_track(poses, t);
  for (size_t i = 0; i < out.size(); ++i)
    if (out[i].found)
      for (int j = 0; j < 33; ++j) {
        out[i].px[j] = poses[i].landmarks.body[j].image_px.head<2>();
        out[i].visibility[j] = poses[i].landmarks.body[j].visibility;
      }
  return out;
}

void add_video(PersonDataset& data, const std::string& path, const DatasetOptions& options,
               std::shared_ptr<const pose::PoseModels> models, const pose::TrackerOptions& tracker,
               const DatasetProgress& progress) {
  double mask_scale = 1;
  const std::vector<TrackedFrame> tracked = track_video(path, options, models, tracker, progress, mask_scale);
  const io::VideoInfo info = io::probe_video(path);
  const double fps = info.fps.value();
  std::vector<std::optional<CropBox>> raw(tracked.size());
  int64_t found = 0;
  for (size_t i = 0; i < tracked.size(); ++i)
    if (tracked[i].found) raw[i] = crop_box_for(h36m_keypoints(tracked[i]), options.crop), ++found;
  if (found == 0)
    throw Error(ErrorCode::kNoPerson, "no person found in '" + path + "' (" + std::to_string(tracked.size()) +
                                          " frames); the appearance model needs a video of one whole person");
  const std::vector<CropBox> boxes = smooth_boxes(raw, fps, options.crop);
  const double t_end = tracked.back().pts_s;
  const double t_held = tracked.front().pts_s + (1 - options.held_out_fraction) * (t_end - tracked.front().pts_s);
  const int person = static_cast<int>(data.videos.size());
  io::VideoReader reader(path);
  data.videos.push_back({path, reader.frame_width(), reader.frame_height(), fps});
  const int S = options.crop_size;
  int train = 0, held = 0;
  size_t i = 0;
  for (io::Frame f; i < tracked.size() && reader.read(f); ++i) {
    const TrackedFrame& t = tracked[i];
    if (!t.found) continue;
    const bool held_out = t.pts_s >= t_held;
    if (!held_out && t.pts_s >= t_held - options.gap_s) continue;  // the gap
    PersonFrame pf;
    pf.person = person;
    pf.frame = t.index;
    pf.pts_s = t.pts_s;
    pf.held_out = held_out;
    pf.box = boxes[i];
    pf.image = crop_image(f.bgr, pf.box, S);
    CropBox small = pf.box;
    small.cx = (small.cx + 0.5) * mask_scale - 0.5, small.cy = (small.cy + 0.5) * mask_scale - 0.5;
    small.side_px *= mask_scale;
    pf.mask = crop_image(t.small_mask, small, S, true);
    pf.joints = to_crop(h36m_keypoints(t), pf.box, S);
    const cv::Mat m = pf.box.crop_from_image(S);
    for (int j = 0; j < 33; ++j) {
      const Eigen::Vector2f& p = t.px[j];
      pf.landmarks[j] = {static_cast<float>(m.at<double>(0, 0) * p.x() + m.at<double>(0, 2)),
                         static_cast<float>(m.at<double>(1, 1) * p.y() + m.at<double>(1, 2)), t.visibility[j]};
    }
    (held_out ? held : train)++;
    data.frames.push_back(std::move(pf));
  }
  if (train < options.min_train_frames)
    throw Error(ErrorCode::kInput, "'" + path + "': only " + std::to_string(train) + " training frames with a pose (" +
                                       std::to_string(found) + " of " + std::to_string(tracked.size()) +
                                       " frames have one); the appearance model needs at least " +
                                       std::to_string(options.min_train_frames) + ": use a longer video");
  spdlog::info("'{}': {} of {} frames with a pose -> {} train, {} held-out crops", path, found, tracked.size(), train,
               held);
}

template <typename T>
const T* typed(const NpyArray& a) {
  return reinterpret_cast<const T*>(a.data.data());
}

}  // namespace

MaskSource parse_mask_source(const std::string& name) {
  if (name == "blazepose") return MaskSource::kBlazePose;
  if (name == "rvm") return MaskSource::kRvm;
  throw Error(ErrorCode::kUsage, "unknown mask source '" + name + "': use blazepose or rvm");
}

const char* to_string(MaskSource source) { return source == MaskSource::kRvm ? "rvm" : "blazepose"; }

std::vector<int> PersonDataset::indices(bool held_out, int person) const {
  std::vector<int> out;
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].held_out == held_out && (person < 0 || frames[i].person == person)) out.push_back(int(i));
  return out;
}

void DatasetOptions::validate() const {
  auto bad = [](const std::string& what) { throw Error(ErrorCode::kConfig, what); };
  if (crop_size < 16 || crop_size > 1024 || (crop_size & (crop_size - 1)))
    bad("crop size " + std::to_string(crop_size) + ": must be a power of two in [16, 1024]");
  if (!(crop.margin >= 1 && crop.margin <= 4)) bad("crop margin " + std::to_string(crop.margin) + ": must be in [1, 4]");
  if (!(crop.smoothing_s >= 0)) bad("crop smoothing must be >= 0 s");
  if (!(held_out_fraction > 0 && held_out_fraction < 0.9))
    bad("held-out fraction " + std::to_string(held_out_fraction) + ": must be in (0, 0.9)");
  if (!(gap_s >= 0)) bad("gap must be >= 0 s");
  if (min_train_frames < 1) bad("min_train_frames must be >= 1");
}

PersonDataset build_person_dataset(const std::vector<std::string>& videos, const DatasetOptions& options,
                                   std::shared_ptr<const pose::PoseModels> models,
                                   const pose::TrackerOptions& tracker, const DatasetProgress& progress) {
  options.validate();
  if (videos.empty()) throw Error(ErrorCode::kUsage, "no video given");
  for (const std::string& v : videos) io::probe_video(v);  // every input is checked before minutes of work
  PersonDataset data;
  data.crop_size = options.crop_size;
  for (const std::string& v : videos) add_video(data, v, options, models, tracker, progress);
  return data;
}

void save_person_dataset(const PersonDataset& d, const std::string& path) {
  const int64_t n = static_cast<int64_t>(d.frames.size()), S = d.crop_size;
  NpyArray images{io::DType::kUInt8, {n, S, S, 3}, 0, {}}, masks{io::DType::kUInt8, {n, S, S}, 0, {}};
  images.data.resize(n * S * S * 3);
  masks.data.resize(n * S * S);
  std::vector<float> joints, landmarks;
  std::vector<double> boxes, pts;
  std::vector<int32_t> person;
  std::vector<int64_t> frame;
  std::vector<uint8_t> held;
  for (int64_t i = 0; i < n; ++i) {
    const PersonFrame& f = d.frames[i];
    const cv::Mat img = f.image.isContinuous() ? f.image : f.image.clone();
    const cv::Mat msk = f.mask.isContinuous() ? f.mask : f.mask.clone();
    std::copy(img.data, img.data + S * S * 3, images.data.begin() + i * S * S * 3);
    std::copy(msk.data, msk.data + S * S, masks.data.begin() + i * S * S);
    for (int j = 0; j < 17; ++j) joints.insert(joints.end(), {f.joints.px[j].x(), f.joints.px[j].y(), f.joints.visibility[j]});
    for (int j = 0; j < 33; ++j) landmarks.insert(landmarks.end(), {f.landmarks[j].x(), f.landmarks[j].y(), f.landmarks[j].z()});
    boxes.insert(boxes.end(), {f.box.cx, f.box.cy, f.box.side_px});
    pts.push_back(f.pts_s);
    person.push_back(f.person);
    frame.push_back(f.frame);
    held.push_back(f.held_out);
  }
  std::vector<std::string> paths;
  std::vector<int32_t> sizes;
  std::vector<double> fps;
  for (const VideoEntry& v : d.videos) paths.push_back(v.path), sizes.insert(sizes.end(), {v.width, v.height}), fps.push_back(v.fps);
  const int64_t V = static_cast<int64_t>(d.videos.size());
  io::NpzArchive npz;
  npz.set("format", NpyArray::string(kFormat));
  npz.set("crop_size", NpyArray::int32s({static_cast<int32_t>(S)}, {}));
  npz.set("images", std::move(images));
  npz.set("masks", std::move(masks));
  npz.set("joints", NpyArray::floats(joints, {n, 17, 3}));
  npz.set("landmarks", NpyArray::floats(landmarks, {n, 33, 3}));
  npz.set("boxes", NpyArray::doubles(boxes, {n, 3}));
  npz.set("pts_s", NpyArray::doubles(pts, {n}));
  npz.set("person", NpyArray::int32s(person, {n}));
  npz.set("frame", NpyArray::int64s(frame, {n}));
  npz.set("held_out", NpyArray::bools(held, {n}));
  npz.set("videos", NpyArray::strings(paths, {V}));
  npz.set("video_size", NpyArray::int32s(sizes, {V, 2}));
  npz.set("fps", NpyArray::doubles(fps, {V}));
  npz.write(path);
}

PersonDataset load_person_dataset(const std::string& path) {
  const io::NpzArchive npz = io::NpzArchive::read(path);
  auto fail = [&](const std::string& why) {
    throw Error(ErrorCode::kInput, "'" + path + "' is not a person dataset (" + why +
                                       "); make one with 'reenact appearance dataset VIDEO -o " + path + "'");
  };
  if (!npz.has("format") || npz.get("format").to_strings().at(0) != kFormat) fail("no format tag '" + std::string(kFormat) + "'");
  PersonDataset d;
  d.crop_size = static_cast<int>(npz.get("crop_size").to_scalar());
  const int64_t S = d.crop_size;
  const NpyArray& images = npz.get("images");
  const NpyArray& masks = npz.get("masks");
  const int64_t n = images.shape.empty() ? 0 : images.shape[0];
  if (images.dtype != io::DType::kUInt8 || images.shape != std::vector<int64_t>{n, S, S, 3}) fail("images " + images.shape_str());
  if (masks.dtype != io::DType::kUInt8 || masks.shape != std::vector<int64_t>{n, S, S}) fail("masks " + masks.shape_str());
  const std::vector<float> joints = npz.get("joints").to_floats(), landmarks = npz.get("landmarks").to_floats();
  const std::vector<double> boxes = npz.get("boxes").to_doubles(), pts = npz.get("pts_s").to_doubles();
  const std::vector<int64_t> person = npz.get("person").to_ints(), frame = npz.get("frame").to_ints(),
                             held = npz.get("held_out").to_ints();
  if (joints.size() != size_t(n * 51) || landmarks.size() != size_t(n * 99) || boxes.size() != size_t(n * 3) ||
      pts.size() != size_t(n) || person.size() != size_t(n) || frame.size() != size_t(n) || held.size() != size_t(n))
    fail("per-frame arrays disagree with " + std::to_string(n) + " images");
  const std::vector<std::string> paths = npz.get("videos").to_strings();
  const std::vector<int64_t> sizes = npz.get("video_size").to_ints();
  const std::vector<double> fps = npz.get("fps").to_doubles();
  if (sizes.size() != paths.size() * 2 || fps.size() != paths.size()) fail("video arrays disagree");
  for (size_t v = 0; v < paths.size(); ++v)
    d.videos.push_back({paths[v], static_cast<int>(sizes[2 * v]), static_cast<int>(sizes[2 * v + 1]), fps[v]});
  d.frames.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    PersonFrame& f = d.frames[i];
    f.person = static_cast<int>(person[i]);
    if (f.person < 0 || f.person >= static_cast<int>(paths.size())) fail("person index out of range");
    f.frame = frame[i];
    f.pts_s = pts[i];
    f.held_out = held[i] != 0;
    f.box = {boxes[3 * i], boxes[3 * i + 1], boxes[3 * i + 2]};
    f.image = cv::Mat(S, S, CV_8UC3, const_cast<uint8_t*>(images.data.data() + i * S * S * 3)).clone();
    f.mask = cv::Mat(S, S, CV_8U, const_cast<uint8_t*>(masks.data.data() + i * S * S)).clone();
    for (int j = 0; j < 17; ++j) {
      f.joints.px[j] = {joints[i * 51 + 3 * j], joints[i * 51 + 3 * j + 1]};
      f.joints.visibility[j] = joints[i * 51 + 3 * j + 2];
    }
    for (int j = 0; j < 33; ++j)
      f.landmarks[j] = {landmarks[i * 99 + 3 * j], landmarks[i * 99 + 3 * j + 1], landmarks[i * 99 + 3 * j + 2]};
  }
  return d;
}

}  // namespace reenact::appearance
