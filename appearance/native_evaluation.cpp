// evaluate_native (native_evaluation.h): held-out renders judged at the video's resolution.
#include "appearance/native_evaluation.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "appearance/appearance_model.h"
#include "appearance/detail/eval_common.h"
#include "appearance/evaluation.h"
#include "io/atomic_file.h"
#include "io/core/error.h"
#include "io/core/skeleton.h"
#include "io/video/video_reader.h"
#include "pose/pose_models.h"

namespace reenact::appearance {

using namespace detail;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

cv::Mat affine3(const cv::Mat& m) {  // 2x3 -> 3x3
  cv::Mat out = cv::Mat::eye(3, 3, CV_64F);
  m.copyTo(out.rowRange(0, 2));
  return out;
}

// A mean over the frames where it could be taken.
struct Mean {
  double sum = 0;
  int n = 0;
  void add(double v) {
    if (std::isfinite(v)) sum += v, ++n;
  }
  void add(const Mean& o) { sum += o.sum, n += o.n; }
  double value() const { return n > 0 ? sum / n : kNaN; }
};

struct Sums {
  int frames = 0;
  double side = 0, psnr = 0, ssim = 0, l1 = 0, sharp = 0, seconds = 0;
  int sharp_frames = 0;
  PoseAgreement pose;
  Mean face_l1, face_sharp, hands_l1, hands_sharp;
  double flicker_pred = 0, flicker_truth = 0;  // sums of flicker_terms over consecutive pairs
  void add(const Sums& o) {
    flicker_pred += o.flicker_pred, flicker_truth += o.flicker_truth;
    frames += o.frames, side += o.side, psnr += o.psnr, ssim += o.ssim, l1 += o.l1, sharp += o.sharp;
    seconds += o.seconds, sharp_frames += o.sharp_frames;
    accumulate(pose, o.pose);
    face_l1.add(o.face_l1), face_sharp.add(o.face_sharp), hands_l1.add(o.hands_l1), hands_sharp.add(o.hands_sharp);
  }
  NativeScores scores(const std::string& person, const std::string& method) const {
    NativeScores s;
    s.person = person, s.method = method, s.frames = frames;
    const double n = frames > 0 ? frames : kNaN;
    s.side_px = side / n, s.psnr = psnr / n, s.ssim = ssim / n, s.l1_masked = l1 / n;
    s.sharpness = sharp_frames > 0 ? sharp / sharp_frames : kNaN;
    s.pose_error = detail::pose_error(pose), s.pose_missed = missed_rate(pose);
    s.seconds_per_frame = seconds / n;
    s.face_l1 = face_l1.value(), s.face_sharpness = face_sharp.value();
    s.hands_l1 = hands_l1.value(), s.hands_sharpness = hands_sharp.value();
    s.flicker = flicker_truth > 0 ? flicker_pred / flicker_truth : kNaN;
    return s;
  }
};

// The frames of `path` at `wanted` indices.
std::map<int64_t, cv::Mat> read_frames(const VideoEntry& video, const std::set<int64_t>& wanted) {
  if (!std::filesystem::exists(video.path))
    throw Error(ErrorCode::kInput, "'" + video.path + "' (a video of the person dataset) does not exist; the native "
                                   "evaluation reads the frames at their own size: keep the videos where the dataset was built");
  io::VideoReader reader(video.path);
  if (reader.frame_width() != video.width || reader.frame_height() != video.height)
    throw Error(ErrorCode::kInput, fmt::format("'{}' is {}x{}, the person dataset was made from a {}x{} video",
                                               video.path, reader.frame_width(), reader.frame_height(), video.width,
                                               video.height));
  std::map<int64_t, cv::Mat> out;
  if (wanted.empty()) return out;
  io::Frame f;
  while (reader.read(f)) {
    if (wanted.count(f.index)) out[f.index] = f.bgr.clone();
    if (f.index >= *wanted.rbegin()) break;
  }
  for (int64_t i : wanted)
    if (!out.count(i)) throw Error(ErrorCode::kInput, fmt::format("'{}' has no frame {}", video.path, i));
  return out;
}

// A frame of the dataset as the detail's reference: the whole frame, its joints, and its mask at
// the frame's size (from the crop's).
NativeReference reference_of(const PersonFrame& f, const std::map<int64_t, cv::Mat>& frames, int S) {
  const cv::Mat& image = frames.at(f.frame);
  cv::Mat person;
  cv::warpAffine(f.mask, person, f.box.image_from_crop(S), image.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar(0));
  return {image, to_image(f.joints, f.box, S), f.box, person, f.box.side_px / S};
}

}  // namespace

void NativeEvalOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw Error(ErrorCode::kConfig, "evaluation." + field + " = " + value + ": " + rule);
  };
  if (max_frames_per_person < 0) fail("max_frames_per_person", std::to_string(max_frames_per_person), "must be >= 0");
  if (!(mask_dilation_px >= 0 && mask_dilation_px <= 64))
    fail("mask_dilation_px", fmt::format("{}", mask_dilation_px), "must be in [0, 64]");
  if (!(min_keypoint_score >= 0 && min_keypoint_score <= 1))
    fail("min_keypoint_score", fmt::format("{}", min_keypoint_score), "must be in [0, 1]");
  if (render_batch < 1) fail("render_batch", std::to_string(render_batch), "must be >= 1");
  if (!(detail_goal >= 0)) fail("detail_goal", fmt::format("{}", detail_goal), "must be >= 0");
  if (!(detail_most >= 1 && detail_most <= 2)) fail("detail_most", fmt::format("{}", detail_most), "must be in [1, 2]");
  if (detail_samples < 1) fail("detail_samples", std::to_string(detail_samples), "must be >= 1");
  detail.validate();
}

double laplacian_variance(const cv::Mat& bgr, const cv::Mat& region) {
  if (cv::countNonZero(region) == 0) return kNaN;
  cv::Mat grey, lap;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F);
  cv::Laplacian(grey, lap, CV_32F, 1);
  cv::Scalar mean, sd;
  cv::meanStdDev(lap, mean, sd, region);
  return sd[0] * sd[0];
}

double sharpness_ratio(const cv::Mat& pred, const cv::Mat& truth, const cv::Mat& region) {
  const double t = laplacian_variance(truth, region);
  return t > 1e-9 ? laplacian_variance(pred, region) / t : kNaN;
}

double sharpness_against(const cv::Mat& rendered_bgr, const cv::Mat& rendered_alpha, const NativeReference& ref,
                         double erode_px) {
  if (ref.mask.empty() || rendered_bgr.empty()) return kNaN;
  // At the smaller of the two sizes: a person rendered far away (small) is judged against the
  // video as it would show her there, not against her near frame's detail.
  const int side = std::min(ref.frame.cols, rendered_bgr.cols);
  auto to_side = [side](const cv::Mat& m) {
    cv::Mat out;
    if (m.cols == side) return m;
    cv::resize(m, out, cv::Size(side, side), 0, 0, cv::INTER_AREA);
    return out;
  };
  const cv::Mat bgr = to_side(rendered_bgr), alpha = to_side(rendered_alpha), frame = to_side(ref.frame),
                mask = to_side(ref.mask);
  const int e = std::max(1, static_cast<int>(std::lround(erode_px * side / ref.frame.cols)));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * e + 1, 2 * e + 1));
  cv::Mat in_render, in_ref;
  cv::erode(alpha >= 128, in_render, kernel);
  cv::erode(mask >= 128, in_ref, kernel);
  const double r = laplacian_variance(frame, in_ref);
  return r > 1e-9 ? laplacian_variance(bgr, in_render) / r : kNaN;
}

PartBoxes part_boxes(const BodyKeypoints& k, const cv::Rect& bounds) {
  auto square = [&](const Eigen::Vector2f& c, float side) {
    const int s = static_cast<int>(std::lround(side));
    const cv::Rect r = cv::Rect(static_cast<int>(std::lround(c.x() - side / 2)), static_cast<int>(std::lround(c.y() - side / 2)), s, s) & bounds;
    return r.width >= 8 && r.height >= 8 ? r : cv::Rect();
  };
  PartBoxes b;
  if (k.visibility[h36m::kNeckNose] > 0.5f && k.visibility[h36m::kHeadTop] > 0.5f) {
    const Eigen::Vector2f nose = k.px[h36m::kNeckNose], top = k.px[h36m::kHeadTop];
    b.face = square(0.5f * (nose + top), 2 * (top - nose).norm());
  }
  const int wrist[2] = {h36m::kLWrist, h36m::kRWrist}, elbow[2] = {h36m::kLElbow, h36m::kRElbow};
  for (int s = 0; s < 2; ++s) {
    if (k.visibility[wrist[s]] <= 0.5f || k.visibility[elbow[s]] <= 0.5f) continue;
    const Eigen::Vector2f forearm = k.px[wrist[s]] - k.px[elbow[s]];
    b.hands[s] = square(k.px[wrist[s]] + forearm / 3, 0.8f * forearm.norm());
  }
  return b;
}

CropBox pixel_box(const CropBox& box) {
  const double side = std::max(1.0, std::round(box.side_px));
  const double x0 = std::round(box.cx - side / 2), y0 = std::round(box.cy - side / 2);
  return {x0 + side / 2, y0 + side / 2, side};
}

cv::Mat rebox(const cv::Mat& crop, const CropBox& from, const CropBox& to, int size) {
  const cv::Mat m = affine3(to.crop_from_image(size)) * affine3(from.image_from_crop(crop.cols));
  cv::Mat out;
  cv::warpAffine(crop, out, m.rowRange(0, 2), cv::Size(size, size), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar::all(0));
  return out;
}

std::vector<NativeScores> evaluate_native(const std::shared_ptr<AppearanceModel>& model, const PersonDataset& data,
                                          const NativeEvalOptions& options, const NativeEvalProgress& progress) {
  options.validate();
  if (!model) throw Error(ErrorCode::kInternal, "evaluate_native: no model");
  require_resolution(*model, data.crop_size, "the person dataset", "evaluation");
  const auto t0 = std::chrono::steady_clock::now();
  const int S = data.crop_size;
  const std::vector<PersonPlan> plans = plan_persons(data, options.max_frames_per_person);
  const MoveNet movenet(options.models_dir.empty() ? pose::default_models_dir() : options.models_dir);
  Renderer renderer(model, options.precision);
  static const std::array<const char*, 3> kMethods = {"nearest neighbour", "model, upscaled", "model, native"};
  int64_t total = 0, done = 0;
  for (const PersonPlan& p : plans) total += static_cast<int64_t>(p.held.size());
  std::vector<NativeScores> rows;
  std::array<Sums, 3> all;
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };

  for (const PersonPlan& plan : plans) {
    const VideoEntry& video = data.videos.at(plan.person);
    std::vector<BodyKeypoints> candidates;
    for (int i : plan.train) candidates.push_back(data.frames[i].joints);
    std::map<int, int> neighbour;  // held index -> training index
    std::set<int64_t> wanted{data.frames[plan.appearance].frame};
    for (int h : plan.held) {
      neighbour[h] = plan.train[nearest_pose(data.frames[h].joints, candidates)];
      wanted.insert(data.frames[h].frame), wanted.insert(data.frames[neighbour[h]].frame);
    }
    const std::map<int64_t, cv::Mat> frames = read_frames(video, wanted);
    const PersonFrame& a = data.frames[plan.appearance];
    renderer.set_appearance({a.image}, {a.joints});
    const NativeReference reference = reference_of(a, frames, S);
    DetailOptions detail = options.detail;
    if (options.detail_auto) {  // as Compositor::calibrate_detail: frames spread, at strength 1, against their references
      std::vector<int> picked;
      const int n = std::min<int>(options.detail_samples, static_cast<int>(plan.held.size()));
      for (int i = 0; i < n; ++i) picked.push_back(plan.held[(2 * i + 1) * plan.held.size() / (2 * n)]);
      std::vector<BodyKeypoints> poses;
      for (int h : picked) poses.push_back(data.frames[h].joints);
      std::vector<RenderedCrop> low = renderer.render(poses, options.render_batch);
      DetailOptions at_one = detail;
      at_one.strength = 1;
      double sum = 0;
      int measured = 0;
      for (size_t k = 0; k < picked.size(); ++k) {
        const PersonFrame& h = data.frames[picked[k]];
        clean_alpha(low[k].alpha, h.joints);
        const NativeReference nearest = reference_of(data.frames[neighbour.at(picked[k])], frames, S);
        const RenderedCrop big = native_crop(low[k], h.box, to_image(h.joints, h.box, S), &nearest, at_one);
        const double sharp = sharpness_against(big.bgr, big.alpha, nearest, 2.0 * nearest.box.side_px / S);
        if (std::isfinite(sharp)) sum += sharp, ++measured;
      }
      const double at_1 = measured > 0 ? sum / measured : std::numeric_limits<double>::quiet_NaN();
      detail.strength = detail_strength_for(at_1, options.detail_goal, options.detail_most);
      spdlog::info("'{}': detail strength {:.3f} (sharpness against the nearest training frames {:.3f} at 1, goal {})",
                   video.path, detail.strength, at_1, options.detail_goal);
    }
    std::array<Sums, 3> sums;
    // The previous held-out frame's composites (per method) and truth, for the flicker at native size.
    struct Previous {
      int64_t frame = -2;
      CropBox judge;
      cv::Mat truth, mask;
      std::array<cv::Mat, 3> pred;
    } previous;

    for (size_t i = 0; i < plan.held.size(); i += options.render_batch) {
      const std::vector<int> chunk(plan.held.begin() + i,
                                   plan.held.begin() + std::min(plan.held.size(), i + options.render_batch));
      std::vector<BodyKeypoints> poses;
      for (int h : chunk) poses.push_back(data.frames[h].joints);
      const auto tr = Clock::now();
      std::vector<RenderedCrop> low = renderer.render(poses, options.render_batch);
      const double render_s = since(tr) / chunk.size();
      for (size_t k = 0; k < chunk.size(); ++k) {
        const PersonFrame& h = data.frames[chunk[k]];
        const CropBox judge = pixel_box(h.box);
        const int N = static_cast<int>(judge.side_px);
        const cv::Mat truth_image = crop_image(frames.at(h.frame), judge, N);
        cv::Mat truth_mask = rebox(h.mask, h.box, judge, N) >= 128;
        const cv::Mat truth = composite_over_grey(truth_image, truth_mask);
        cv::Mat region;
        const int erode = std::max(1, static_cast<int>(std::lround(2.0 * N / S)));
        cv::erode(truth_mask, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode + 1, 2 * erode + 1)));
        BodyKeypoints conditioning = to_crop(to_image(h.joints, h.box, S), judge, N);
        const BodyKeypoints pose_px = to_image(h.joints, h.box, S);
        clean_alpha(low[k].alpha, h.joints);

        // Consecutive with the previous held-out frame: the previous composites brought into this
        // frame's box, for the flicker at native size.
        const bool pair = previous.frame == h.frame - 1;
        cv::Mat prev_truth, prev_mask;
        if (pair) {
          prev_truth = rebox(previous.truth, previous.judge, judge, N);
          prev_mask = rebox(previous.mask, previous.judge, judge, N);
        }
        Previous next;
        next.frame = h.frame, next.judge = judge, next.truth = truth, next.mask = truth_mask;
        std::vector<cv::Mat> example{truth.clone()};
        {  // the example's real panel shows the face and hand boxes scored apart
          const PartBoxes parts = part_boxes(conditioning, cv::Rect(0, 0, N, N));
          const int w = std::max(1, N / 300);
          for (const cv::Rect& r : {parts.face, parts.hands[0], parts.hands[1]})
            if (!r.empty()) cv::rectangle(example[0], r, cv::Scalar(0, 200, 255), w);
        }
        for (int m = 0; m < 3; ++m) {
          const auto tm = Clock::now();
          cv::Mat pred;
          if (m == 0) {
            const PersonFrame& n = data.frames[neighbour.at(chunk[k])];
            const cv::Mat crop = crop_image(frames.at(n.frame), n.box, N);
            pred = composite_over_grey(rebox(crop, h.box, judge, N), rebox(n.mask, h.box, judge, N));
          } else {
            NativeReference nearest;
            const NativeReference* ref = nullptr;
            if (m == 2 && options.detail_from_nearest) {
              nearest = reference_of(data.frames[neighbour.at(chunk[k])], frames, S);
              ref = &nearest;
            } else if (m == 2) {
              ref = &reference;
            }
            const RenderedCrop big = native_crop(low[k], h.box, pose_px, ref, m == 2 ? detail : options.detail);
            pred = composite_over_grey(rebox(big.bgr, h.box, judge, N), rebox(big.alpha, h.box, judge, N));
          }
          Sums& s = sums[m];
          s.seconds += since(tm) + (m > 0 ? render_s : 0);
          s.side += N, ++s.frames;
          s.psnr += psnr(pred, truth);
          s.ssim += ssim(pred, truth);
          s.l1 += masked_l1(pred, truth, truth_mask, static_cast<int>(std::lround(options.mask_dilation_px * N / S)));
          const double sharp = sharpness_ratio(pred, truth, region);
          if (std::isfinite(sharp)) s.sharp += sharp, ++s.sharp_frames;
          // The face and the hands apart (boxes from the conditioning pose in the judged crop).
          const PartBoxes parts = part_boxes(conditioning, cv::Rect(0, 0, N, N));
          auto score = [&](const cv::Rect& r, Mean& l1, Mean& sh) {
            if (r.empty()) return;
            cv::Mat d;
            cv::absdiff(pred(r), truth(r), d);
            const cv::Scalar m = cv::mean(d);
            l1.add((m[0] + m[1] + m[2]) / (3 * 255.0));
            sh.add(sharpness_ratio(pred(r), truth(r), region(r)));
          };
          score(parts.face, s.face_l1, s.face_sharp);
          for (const cv::Rect& r : parts.hands) score(r, s.hands_l1, s.hands_sharp);
          if (pair) {
            const auto [fp, ft] = flicker_terms(rebox(previous.pred[m], previous.judge, judge, N), pred, prev_truth,
                                                truth, prev_mask, truth_mask);
            if (std::isfinite(fp) && std::isfinite(ft)) s.flicker_pred += fp, s.flicker_truth += ft;
          }
          next.pred[m] = pred;
          accumulate(s.pose, judge_pose(movenet, pred, conditioning, options.min_keypoint_score));
          example.push_back(pred);
        }
        previous = std::move(next);
        if (!options.examples_dir.empty() && i + k == 0) {
          cv::Mat row;
          cv::hconcat(example, row);
          const std::string path = (std::filesystem::path(options.examples_dir) /
                                    fmt::format("{}_{}.png", std::filesystem::path(video.path).stem().string(), h.frame))
                                       .string();
          std::vector<uchar> png;
          cv::imencode(".png", row, png);
          io::write_file_atomically(path, std::string(png.begin(), png.end()));
        }
        if (progress) progress(video.path, ++done, total);
      }
    }
    const std::string name = std::filesystem::path(video.path).filename().string();
    for (int m = 0; m < 3; ++m) rows.push_back(sums[m].scores(name, kMethods[m])), all[m].add(sums[m]);
    rows.back().detail_strength = detail.strength;
  }
  if (plans.size() > 1)
    for (int m = 0; m < 3; ++m) rows.push_back(all[m].scores("all", kMethods[m]));
  spdlog::info("eval appearance --native: {} held-out frames of {} person(s) in {:.1f} s", total, plans.size(),
               since(t0));
  return rows;
}

std::string to_markdown(const std::vector<NativeScores>& rows) {
  std::ostringstream s;
  s << "| person | method | frames | box (px) | PSNR (dB) | SSIM | L1 in mask | sharpness | pose error (torso) | "
       "missed | s / frame |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const NativeScores& r : rows)
    s << "| " << r.person << " | " << r.method << " | " << r.frames << " | " << cell(r.side_px, 0) << " | "
      << cell(r.psnr, 2) << " | " << cell(r.ssim, 4) << " | " << cell(r.l1_masked, 4) << " | " << cell(r.sharpness, 3)
      << " | " << cell(r.pose_error, 3) << " | " << percent_cell(r.pose_missed) << " | "
      << cell(r.seconds_per_frame, 3) << " |\n";
  s << "\nFace and hands (boxes from the pose; L1 over the box, sharpness inside the person) and flicker "
       "(consecutive frames' change in the person over the real video's):\n\n"
       "| person | method | face L1 | face sharpness | hands L1 | hands sharpness | flicker |\n|---|---|---:|---:|---:|---:|---:|\n";
  for (const NativeScores& r : rows)
    s << "| " << r.person << " | " << r.method << " | " << cell(r.face_l1, 4) << " | " << cell(r.face_sharpness, 3)
      << " | " << cell(r.hands_l1, 4) << " | " << cell(r.hands_sharpness, 3) << " | " << cell(r.flicker, 2) << " |\n";
  return s.str();
}

std::string to_json(const std::vector<NativeScores>& rows, const NativeEvalOptions& o) {
  std::ostringstream s;
  s << "{\"options\": {\"native\": true, \"max_frames_per_person\": " << o.max_frames_per_person
    << ", \"mask_dilation_px\": " << json_number(o.mask_dilation_px)
    << ", \"min_keypoint_score\": " << json_number(o.min_keypoint_score)
    << ", \"precision\": \"" << render_precision_name(o.precision) << "\", \"detail\": {\"strength\": "
    << json_number(o.detail.strength) << ", \"agreement_grey\": " << json_number(o.detail.agreement_grey)
    << ", \"cut_px\": " << o.detail.cut_px << ", \"auto\": " << (o.detail_auto ? "true" : "false") << "}}, \"rows\": [";
  for (size_t i = 0; i < rows.size(); ++i) {
    const NativeScores& r = rows[i];
    s << (i ? ", " : "") << "{\"person\": " << json_string(r.person) << ", \"method\": " << json_string(r.method)
      << ", \"frames\": " << r.frames << ", \"side_px\": " << json_number(r.side_px)
      << ", \"psnr\": " << json_number(r.psnr) << ", \"ssim\": " << json_number(r.ssim)
      << ", \"l1_masked\": " << json_number(r.l1_masked) << ", \"sharpness\": " << json_number(r.sharpness)
      << ", \"pose_error\": " << json_number(r.pose_error) << ", \"pose_missed\": " << json_number(r.pose_missed)
      << ", \"face_l1\": " << json_number(r.face_l1) << ", \"face_sharpness\": " << json_number(r.face_sharpness)
      << ", \"hands_l1\": " << json_number(r.hands_l1) << ", \"hands_sharpness\": " << json_number(r.hands_sharpness)
      << ", \"flicker\": " << json_number(r.flicker) << ", \"detail_strength\": " << json_number(r.detail_strength)
      << ", \"seconds_per_frame\": " << json_number(r.seconds_per_frame) << "}";
  }
  s << "]}";
  return s.str();
}

}  // namespace reenact::appearance
