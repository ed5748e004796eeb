#include "appearance/person_dataset.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/matting.h"
#include "pose/pose_models.h"
#include "pose/sides.h"
#include "pose/tracker.h"
#include "pose/video_track.h"

namespace reenact::appearance {
namespace {

using io::NpyArray;
constexpr const char* kFormat = "reenact-person-dataset-1";

BodyKeypoints h36m_keypoints(const pose::FramePose& f) {
  std::array<Eigen::Vector2f, 33> px;
  std::array<float, 33> vis;
  for (int j = 0; j < 33; ++j) px[j] = f.landmarks.body[j].image_px.head<2>(), vis[j] = f.landmarks.body[j].visibility;
  return {pose::h36m_from_blazepose(px), pose::h36m_visibility_from_blazepose(vis)};
}

// One video's crops, from its track: the frames are decoded once, up to the last one cropped
// (RVM: every frame, its recurrent state follows the video).
void add_video(PersonDataset& data, const pose::VideoTrack& v, const DatasetOptions& options,
               pose::VideoMatting* matting, const DatasetProgress& progress) {
  const std::vector<pose::FramePose>& poses = v.track.frames;
  const size_t T = poses.size();
  if (v.masks.size() != T)
    throw Error(ErrorCode::kInput, "the pose track of '" + v.video + "' has no person masks (track it with masks)");
  const double fps = v.track.body.fps;
  std::vector<std::optional<CropBox>> raw(T);
  int64_t found = 0;
  for (size_t i = 0; i < T; ++i)
    if (poses[i].found && !v.masks[i].empty()) raw[i] = crop_box_for(h36m_keypoints(poses[i]), options.crop), ++found;
  if (found == 0)
    throw Error(ErrorCode::kNoPerson, "no person found in '" + v.video + "' (" + std::to_string(T) +
                                          " frames); the appearance model needs a video of one whole person");
  const std::vector<CropBox> boxes = smooth_boxes(raw, fps, options.crop);
  const double t_end = poses.back().pts_s;
  const double t_held = poses.front().pts_s + (1 - options.held_out_fraction) * (t_end - poses.front().pts_s);
  auto kept = [&](size_t i) {  // in the dataset, and whether held out
    if (!raw[i]) return 0;
    if (poses[i].pts_s >= t_held) return 2;
    return poses[i].pts_s >= t_held - options.gap_s ? 0 : 1;  // 0: the gap
  };
  size_t end = 0;
  for (size_t i = 0; i < T; ++i)
    if (kept(i)) end = i + 1;
  if (matting) end = T;
  const int person = static_cast<int>(data.videos.size());
  data.videos.push_back({v.video, v.width, v.height, fps});
  const int S = options.crop_size;
  const double mask_scale = v.mask_scale;
  int train = 0, held = 0;
  io::VideoReader reader(v.video);
  size_t i = 0;
  for (io::Frame f; i < end && reader.read(f); ++i) {
    cv::Mat small_mask = v.masks[i];
    if (matting) {
      cv::Mat small;
      cv::resize(f.bgr, small, cv::Size(), mask_scale, mask_scale, cv::INTER_AREA);
      const cv::Mat alpha = matting->next(small);
      if (!small_mask.empty()) {  // other people stay out: only near the tracked person's own mask
        cv::Mat near;
        const int r = std::max(1, int(0.05 * std::max(small.cols, small.rows)));
        cv::dilate(small_mask, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
        small_mask = cv::min(alpha, near);
      }
    }
    if (progress.frame) progress.frame(v.video, static_cast<int64_t>(i + 1), static_cast<int64_t>(end));
    const int k = kept(i);
    if (k == 0) continue;
    const pose::FramePose& p = poses[i];
    PersonFrame pf;
    pf.person = person;
    pf.frame = static_cast<int64_t>(i);
    pf.pts_s = p.pts_s;
    pf.held_out = k == 2;
    pf.box = boxes[i];
    pf.image = crop_image(f.bgr, pf.box, S);
    CropBox small = pf.box;
    small.cx = (small.cx + 0.5) * mask_scale - 0.5, small.cy = (small.cy + 0.5) * mask_scale - 0.5;
    small.side_px *= mask_scale;
    pf.mask = crop_image(small_mask, small, S, true);
    pf.joints = to_crop(h36m_keypoints(p), pf.box, S);
    const cv::Mat m = pf.box.crop_from_image(S);
    for (int j = 0; j < 33; ++j) {
      const Eigen::Vector3f& q = p.landmarks.body[j].image_px;
      pf.landmarks[j] = {static_cast<float>(m.at<double>(0, 0) * q.x() + m.at<double>(0, 2)),
                         static_cast<float>(m.at<double>(1, 1) * q.y() + m.at<double>(1, 2)), p.landmarks.body[j].visibility};
    }
    (pf.held_out ? held : train)++;
    data.frames.push_back(std::move(pf));
  }
  if (train < options.min_train_frames)
    throw Error(ErrorCode::kInput, "'" + v.video + "': only " + std::to_string(train) + " training frames with a pose (" +
                                       std::to_string(found) + " of " + std::to_string(T) +
                                       " frames have one); the appearance model needs at least " +
                                       std::to_string(options.min_train_frames) + ": use a longer video");
  spdlog::info("'{}': {} of {} frames with a pose -> {} train, {} held-out crops", v.video, found, T, train, held);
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

void add_person_video(PersonDataset& data, const pose::VideoTrack& track, const DatasetOptions& options,
                      const DatasetProgress& progress) {
  options.validate();
  if (!data.frames.empty() && data.crop_size != options.crop_size)
    throw Error(ErrorCode::kUsage, "crop size " + std::to_string(options.crop_size) + " added to a dataset of " +
                                       std::to_string(data.crop_size));
  data.crop_size = options.crop_size;
  std::optional<pose::VideoMatting> matting;  // a fresh recurrent state per video
  if (options.mask == MaskSource::kRvm)
    matting.emplace(std::make_shared<const pose::GraphModel>(pose::load_pose_model(
        options.models_dir.empty() ? pose::default_models_dir() : options.models_dir, "rvm")));
  add_video(data, track, options, matting ? &*matting : nullptr, progress);
}

PersonDataset build_person_dataset(const std::vector<pose::VideoTrack>& tracks, const DatasetOptions& options,
                                   const DatasetProgress& progress) {
  if (tracks.empty()) throw Error(ErrorCode::kUsage, "no video given");
  PersonDataset data;
  data.crop_size = options.crop_size;
  for (const pose::VideoTrack& v : tracks) add_person_video(data, v, options, progress);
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
