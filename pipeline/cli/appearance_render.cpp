// `reenact appearance render --model M --poses P.npz --appearance VIDEO[:FRAME] -o out.mp4|DIR`:
// the person of the appearance video rendered in the poses of P (a pose track from `reenact pose`:
// its 2D joints; or any 3D pose sequence with a camera — its own arrays or --camera TRACK.npz —
// projected). Output: crops over grey (a video, or a folder of crop_NNNNN.png + alpha_NNNNN.png),
// or with --paste the renders placed where the poses are, at the appearance video's frame size.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/person_crop.h"
#include "appearance/renderer.h"
#include "io/core/error.h"
#include "io/npz.h"
#include "io/video/video_reader.h"
#include "io/video/video_writer.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/process_settings.h"
#include "pipeline/process/progress.h"
#include "pose/h36m_from_blazepose.h"
#include "pose/tracker.h"
#include "pose/video_track.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using appearance::BodyKeypoints;

struct RenderCliOptions {
  std::string model, poses, appearance, out, camera, models_dir, precision = "auto";
  bool paste = false;
  int crf = 18;
};

struct PoseInput {
  std::vector<std::optional<BodyKeypoints>> frames;  // image px of the pose's video
  double fps = 25;
  int width = 0, height = 0;
};

// 2D joints from a pose track, or 3D joints projected with a camera.
PoseInput read_poses(const std::string& path, const std::string& camera_path) {
  const io::NpzArchive npz = io::NpzArchive::read(path);
  PoseInput in;
  in.fps = npz.get("fps").to_scalar();
  std::vector<int64_t> valid;
  if (npz.has("valid")) valid = npz.get("valid").to_ints();
  const io::NpzArchive cam_npz = camera_path.empty() ? npz : io::NpzArchive::read(camera_path);
  if (!cam_npz.has("image_size"))
    throw Error(ErrorCode::kInput, "'" + path + "' has no camera (image_size, camera_*): give --camera TRACK.npz, a pose "
                                   "track from 'reenact pose' of the video the poses should appear in");
  const std::vector<int64_t> size = cam_npz.get("image_size").to_ints();
  in.width = static_cast<int>(size.at(0)), in.height = static_cast<int>(size.at(1));
  std::vector<float> xy;
  int64_t T = 0;
  if (npz.has("h36m_image") && camera_path.empty()) {
    xy = npz.get("h36m_image").to_floats();
    T = static_cast<int64_t>(xy.size() / 34);
  } else {
    const std::vector<float> p = npz.get("positions").to_floats();
    T = static_cast<int64_t>(p.size() / 51);
    const double f = cam_npz.get("camera_focal_px").to_scalar();
    const std::vector<double> c = cam_npz.get("camera_principal_px").to_doubles();
    const std::vector<double> r = cam_npz.get("camera_up_from_camera").to_doubles();
    Eigen::Matrix3d R;
    for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = r.at(i);
    xy.resize(T * 34);
    for (int64_t k = 0; k < T * 17; ++k) {
      // pixel = K (R^T X); the output frame has y up and the camera looking along -z
      const Eigen::Vector3d P = R.transpose() * Eigen::Vector3d(p[3 * k], p[3 * k + 1], p[3 * k + 2]);
      const double z = std::max(-P.z(), 1e-6);
      xy[2 * k] = static_cast<float>(c[0] + f * P.x() / z);
      xy[2 * k + 1] = static_cast<float>(c[1] - f * P.y() / z);
    }
  }
  in.frames.resize(T);
  for (int64_t t = 0; t < T; ++t) {
    if (!valid.empty() && !valid.at(t)) continue;
    BodyKeypoints kp;
    for (int j = 0; j < 17; ++j) kp.px[j] = {xy[t * 34 + 2 * j], xy[t * 34 + 2 * j + 1]}, kp.visibility[j] = 1;
    in.frames[t] = kp;
  }
  return in;
}

// "clip.mp4:120" -> ("clip.mp4", 120); "clip.mp4" -> ("clip.mp4", -1).
std::pair<std::string, int64_t> split_frame(const std::string& spec) {
  const size_t colon = spec.rfind(':');
  if (colon != std::string::npos && !fs::exists(spec)) {
    int64_t frame = 0;
    const std::string n = spec.substr(colon + 1);
    auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), frame);
    if (ec == std::errc() && end == n.data() + n.size() && frame >= 0) return {spec.substr(0, colon), frame};
  }
  return {spec, -1};
}

struct Reference {
  cv::Mat crop;
  BodyKeypoints joints;  // crop px
  int64_t frame = 0;
};

// The appearance: the given frame, or the first with a confident whole-body pose, from the
// video's pose track (pose/video_track.h, cached).
Reference find_reference(const std::string& video, int64_t frame, int size, const std::string& models_dir) {
  pose::TrackOptions options;
  options.models_dir = models_dir;
  const pose::VideoTrack v = pose::track_video(video, options);
  auto keypoints = [&](int64_t t) {
    std::array<Eigen::Vector2f, 33> px;
    std::array<float, 33> vis;
    const pose::PoseLandmarks& l = v.track.frames[t].landmarks;
    for (int j = 0; j < 33; ++j) px[j] = l.body[j].image_px.head<2>(), vis[j] = l.body[j].visibility;
    return BodyKeypoints{pose::h36m_from_blazepose(px), pose::h36m_visibility_from_blazepose(vis)};
  };
  if (frame >= v.frames()) throw Error(ErrorCode::kNoPerson, "'" + video + "' has no frame " + std::to_string(frame));
  if (frame >= 0 && !v.track.frames[frame].found)
    throw Error(ErrorCode::kNoPerson, "no person found on frame " + std::to_string(frame) + " of '" + video + "'");
  int64_t chosen = frame;
  for (int64_t t = 0; chosen < 0 && t < v.frames(); ++t) {
    if (!v.track.frames[t].found) continue;
    const BodyKeypoints kp = keypoints(t);
    if (*std::min_element(kp.visibility.begin(), kp.visibility.end()) > 0.5f) chosen = t;
  }
  if (chosen < 0)
    throw Error(ErrorCode::kNoPerson, "no frame of '" + video + "' shows a whole person confidently; "
                                      "pick one with --appearance VIDEO:FRAME");
  io::VideoReader reader(video);
  for (io::Frame f; reader.read(f);) {
    if (f.index < chosen) continue;
    const BodyKeypoints kp = keypoints(chosen);
    const appearance::CropBox box = appearance::crop_box_for(kp, {});
    return {appearance::crop_image(f.bgr, box, size), appearance::to_crop(kp, box, size), chosen};
  }
  throw Error(ErrorCode::kInput, "'" + video + "' ends before frame " + std::to_string(chosen));
}

cv::Mat over_grey(const appearance::RenderedCrop& r) {
  cv::Mat out(r.bgr.size(), CV_8UC3, cv::Scalar::all(128));
  appearance::paste_crop(out, r.bgr, r.alpha, {r.bgr.cols / 2.0 - 0.5, r.bgr.rows / 2.0 - 0.5, double(r.bgr.cols)});
  return out;
}

int run_render(const RenderCliOptions& o, const GlobalOptions& global) {
  check_not_an_input(o.out, {o.model, o.poses, o.appearance.substr(0, o.appearance.rfind(':') == std::string::npos ? o.appearance.size() : o.appearance.rfind(':')), o.appearance, o.camera});
  const bool to_video = fs::path(o.out).has_extension();
  const fs::path parent = fs::absolute(o.out).parent_path();
  if (!fs::is_directory(parent))
    throw Error(ErrorCode::kOutput, "cannot write '" + o.out + "': folder '" + parent.string() + "' does not exist");
  auto model = std::make_shared<appearance::AppearanceModel>(appearance::load_appearance_model(o.model));
  const PoseInput poses = read_poses(o.poses, o.camera);
  const auto [video, frame] = split_frame(o.appearance);
  const int S = model->resolution();
  fit_threads_to_load();
  const Reference ref = find_reference(video, frame, S, o.models_dir);
  spdlog::info("appearance: frame {} of '{}'", ref.frame, video);
  appearance::Renderer renderer(model, appearance::parse_render_precision(o.precision));
  spdlog::debug("render precision: {}", appearance::render_precision_name(renderer.precision()));
  renderer.set_appearance({ref.crop}, {ref.joints});
  std::vector<std::optional<appearance::CropBox>> raw;
  for (const auto& kp : poses.frames) raw.push_back(kp ? std::optional(appearance::crop_box_for(*kp, {})) : std::nullopt);
  if (std::none_of(raw.begin(), raw.end(), [](const auto& b) { return b.has_value(); }))
    throw Error(ErrorCode::kNoPerson, "'" + o.poses + "' has no valid pose");
  const std::vector<appearance::CropBox> boxes = appearance::smooth_boxes(raw, poses.fps, {});
  const io::VideoInfo info = io::probe_video(video);
  // --paste: the poses' picture scaled (uniformly, centred) into the appearance video's frame.
  const int W = to_video && o.paste ? info.width : S, H = to_video && o.paste ? info.height : S;
  const double s = o.paste ? std::min(double(info.width) / poses.width, double(info.height) / poses.height) : 1;
  const double ox = (info.width - s * poses.width) / 2, oy = (info.height - s * poses.height) / 2;
  std::optional<io::VideoWriter> writer;
  if (to_video) {
    io::WriterOptions w;
    w.fps = {static_cast<int>(std::lround(poses.fps * 1000)), 1000};
    w.crf = o.crf;
    writer.emplace(o.out, o.paste ? info.width : S, o.paste ? info.height : S, w);
  } else {
    fs::create_directories(o.out);
  }
  ProgressBar bar("render", static_cast<int64_t>(poses.frames.size()), progress_wanted(global.quiet));
  for (size_t t = 0; t < poses.frames.size(); ++t) {
    cv::Mat frame_out(H, W, CV_8UC3, cv::Scalar::all(128));
    appearance::RenderedCrop r{cv::Mat(S, S, CV_8UC3, cv::Scalar::all(128)), cv::Mat::zeros(S, S, CV_8U)};
    if (poses.frames[t]) r = renderer.render({appearance::to_crop(*poses.frames[t], boxes[t], S)}).at(0);
    if (o.paste) {
      const appearance::CropBox b{boxes[t].cx * s + ox + (s - 1) * 0.5, boxes[t].cy * s + oy + (s - 1) * 0.5,
                                  boxes[t].side_px * s};
      appearance::paste_crop(frame_out, r.bgr, r.alpha, b);
    } else {
      frame_out = over_grey(r);
    }
    if (writer) {
      writer->write(frame_out);
    } else {
      char name[32];
      std::snprintf(name, sizeof name, "crop_%05zu.png", t);
      write_png(o.paste ? frame_out : r.bgr, fs::path(o.out) / name);
      std::snprintf(name, sizeof name, "alpha_%05zu.png", t);
      write_png(r.alpha, fs::path(o.out) / name);
    }
    bar.update(static_cast<int64_t>(t + 1));
  }
  bar.finish();
  if (writer) writer->close();
  spdlog::info("rendered {} frames to '{}'", poses.frames.size(), o.out);
  return 0;
}

}  // namespace

void add_appearance_render(CLI::App& appearance, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<RenderCliOptions>();
  CLI::App* r = appearance.add_subcommand("render", "Render the person of a video in the poses of a pose file");
  r->add_option("--model", o->model, "Appearance model (.pt)")->required()->check(CLI::ExistingFile);
  r->add_option("--poses", o->poses, "Poses: a pose track (.npz from 'reenact pose') or a 3D pose sequence with a camera")
      ->required()
      ->check(CLI::ExistingFile);
  r->add_option("--appearance", o->appearance, "VIDEO[:FRAME]: whose appearance (default frame: the first with a "
                                               "confident whole-body pose)")->required();
  r->add_option("-o,--out", o->out, "Output video (.mp4) or folder (crop_NNNNN.png, alpha_NNNNN.png)")->required();
  r->add_option("--camera", o->camera, "Pose track whose camera projects 3D poses (default: the poses' own)");
  r->add_flag("--paste", o->paste, "Place the renders where the poses are, at the appearance video's frame size");
  r->add_option("--crf", o->crf, "x264 quality (0-51)")->capture_default_str();
  r->add_option("--precision", o->precision, "Decoder arithmetic: auto (bf16 where the CPU has it natively, about "
                                             "twice as fast; else fp32), fp32, bf16")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "fp32", "bf16"}));
  r->add_option("--models", o->models_dir, "Folder of the pose models");
  r->footer("Example:\n  reenact pose ../shared/data/videos/sports2d_demo4_walk_sideview.mp4 -o walk.npz\n"
            "  reenact appearance render --model models/appearance/default.pt --poses walk.npz "
            "--appearance ../shared/data/videos/romp_sample_video2_aerobics.mp4 -o walk_as_aerobics.mp4 --paste");
  r->callback([o, &global, &run] { run = [o, &global] { return run_render(*o, global); }; });
}

}  // namespace reenact::pipeline
