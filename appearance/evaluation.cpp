// evaluate_appearance and its report (appearance/evaluation.h): every method is a way to predict
// the composites of a person's held-out frames; one tally scores them all alike.
#include "appearance/evaluation.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "appearance/appearance_model.h"
#include "appearance/detail/eval_common.h"
#include "appearance/renderer.h"
#include "io/core/error.h"
#include "pose/pose_models.h"

namespace reenact::appearance {
namespace detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMoveNetSize = 256;

MoveNet::MoveNet(const std::string& models_dir) : model_(pose::load_pose_model(models_dir, "movenet-thunder")) {
  const std::vector<pose::TensorSpec>& in = model_.inputs();
  const std::vector<int64_t> want{1, kMoveNetSize, kMoveNetSize, 3};
  if (in.size() != 1 || in[0].type != pose::TensorType::kInt32 || in[0].shape != want)
    throw Error(ErrorCode::kModel, "'" + model_.path() + "': expected MoveNet-thunder's one int32 [1, 256, 256, 3] "
                                   "input; re-run scripts/setup.sh to restore the pinned models");
}

std::array<Eigen::Vector3f, 17> MoveNet::keypoints(const cv::Mat& bgr) const {
  cv::Mat square, rgb;
  cv::resize(bgr, square, cv::Size(kMoveNetSize, kMoveNetSize), 0, 0, cv::INTER_LINEAR);
  cv::cvtColor(square, rgb, cv::COLOR_BGR2RGB);
  std::vector<int32_t> input(rgb.data, rgb.data + kMoveNetSize * kMoveNetSize * 3);
  const std::vector<pose::HostTensor> out =
      model_.run({pose::HostTensor::from_ints({1, kMoveNetSize, kMoveNetSize, 3}, std::move(input))});
  if (out.empty() || out[0].floats.size() != 17 * 3)
    throw Error(ErrorCode::kModel, "'" + model_.path() + "': expected a [1, 1, 17, 3] output (y, x, score)");
  const std::vector<float>& yxs = out[0].floats;  // normalised to the input's side
  std::array<Eigen::Vector3f, 17> k;
  for (int i = 0; i < 17; ++i) k[i] = {yxs[i * 3 + 1] * bgr.cols, yxs[i * 3] * bgr.rows, yxs[i * 3 + 2]};
  return k;
}

std::vector<PersonPlan> plan_persons(const PersonDataset& data, int max_frames) {
  std::vector<PersonPlan> plans;
  for (int p = 0; p < static_cast<int>(data.videos.size()); ++p) {
    PersonPlan plan{p, data.indices(true, p), data.indices(false, p), 0};
    if (plan.held.empty() || plan.train.empty()) {
      spdlog::debug("eval appearance: person {} has {} held-out and {} training frames; skipped", p, plan.held.size(),
                    plan.train.size());
      continue;
    }
    std::stable_sort(plan.held.begin(), plan.held.end(),
                     [&](int a, int b) { return data.frames[a].frame < data.frames[b].frame; });
    if (max_frames > 0 && static_cast<int>(plan.held.size()) > max_frames) plan.held.resize(max_frames);
    plan.appearance = plan.train[plan.train.size() / 2];
    plans.push_back(std::move(plan));
  }
  if (plans.empty())
    throw Error(ErrorCode::kInput, "the person dataset has no person with both training and held-out frames; "
                                   "rebuild it with held_out_fraction > 0");
  return plans;
}

Predict render_with(const PersonDataset& data, Renderer& renderer, int batch) {
  return [&data, &renderer, batch, last = -1](const PersonPlan& plan, const std::vector<int>& chunk) mutable {
    if (plan.person != last) {  // the appearance code, once per person
      const PersonFrame& a = data.frames[plan.appearance];
      renderer.set_appearance({a.image}, {a.joints});
      last = plan.person;
    }
    std::vector<BodyKeypoints> poses;
    for (int h : chunk) poses.push_back(data.frames[h].joints);
    std::vector<cv::Mat> out;
    for (const RenderedCrop& r : renderer.render(poses, batch)) out.push_back(composite_over_grey(r.bgr, r.alpha));
    return out;
  };
}

PoseAgreement judge_pose(const MoveNet& movenet, const cv::Mat& composite, const BodyKeypoints& conditioning,
                         double min_keypoint_score) {
  return pose_agreement(movenet.keypoints(composite), conditioning, min_keypoint_score);
}

void accumulate(PoseAgreement& sum, const PoseAgreement& a) {
  sum.distance_sum += a.distance_sum, sum.detected += a.detected, sum.missed += a.missed;
  for (int p = 0; p < kBodyParts; ++p) {
    sum.part_distance_sum[p] += a.part_distance_sum[p];
    sum.part_detected[p] += a.part_detected[p], sum.part_missed[p] += a.part_missed[p];
  }
}

// One part of the sums as a PoseAgreement of its own, for pose_error and missed_rate.
PoseAgreement part_of(const PoseAgreement& sum, int part) {
  PoseAgreement a;
  a.distance_sum = sum.part_distance_sum[part], a.detected = sum.part_detected[part], a.missed = sum.part_missed[part];
  return a;
}

double pose_error(const PoseAgreement& sum) { return sum.detected > 0 ? sum.distance_sum / sum.detected : kNaN; }

double missed_rate(const PoseAgreement& sum) {
  const int shared = sum.detected + sum.missed;
  return shared > 0 ? static_cast<double>(sum.missed) / shared : kNaN;
}

std::string cell(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "—"; }
std::string percent_cell(double fraction) { return std::isfinite(fraction) ? cell(100 * fraction, 1) + " %" : "—"; }
std::string json_number(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : "null"; }
std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace detail

namespace {

using namespace detail;

// Sums behind one row of scores.
struct Tally {
  bool image_metrics = true;
  int frames = 0, pairs = 0;
  double psnr = 0, ssim = 0, l1_masked = 0, l1 = 0;
  PoseAgreement pose, pose_vs_real;
  double flicker_pred = 0, flicker_truth = 0;

  AppearanceScores scores(const std::string& method) const {
    AppearanceScores s;
    s.method = method;
    s.frames = frames;
    s.pairs = pairs;
    const double n = frames > 0 && image_metrics ? frames : kNaN;
    s.psnr = psnr / n, s.ssim = ssim / n, s.l1_masked = l1_masked / n, s.l1 = l1 / n;
    s.pose_error = detail::pose_error(pose);
    s.pose_missed = missed_rate(pose);
    s.pose_error_vs_real = detail::pose_error(pose_vs_real);
    for (int p = 0; p < kBodyParts; ++p) {
      s.pose_error_by_part[p] = detail::pose_error(part_of(pose, p));
      s.pose_missed_by_part[p] = missed_rate(part_of(pose, p));
    }
    s.flicker = pairs > 0 ? flicker_pred / flicker_truth : kNaN;
    return s;
  }
};

// The previous scored frame of the person, for flicker.
struct Previous {
  int64_t frame = std::numeric_limits<int64_t>::min();
  cv::Mat pred, truth, mask;
};

// real: MoveNet's keypoints on the real frame's composite.
void score_frame(Tally& t, Previous& prev, const cv::Mat& pred, const PersonFrame& f, const MoveNet& movenet,
                 const std::array<Eigen::Vector3f, 17>& real, const AppearanceEvalOptions& o) {
  const cv::Mat truth = composite_over_grey(f.image, f.mask);
  if (t.image_metrics) {
    t.psnr += psnr(pred, truth);
    t.ssim += ssim(pred, truth);
    t.l1_masked += masked_l1(pred, truth, f.mask, o.mask_dilation_px);
    t.l1 += mean_abs_difference(pred, truth);
  }
  const std::array<Eigen::Vector3f, 17> judged = movenet.keypoints(pred);
  accumulate(t.pose, pose_agreement(judged, f.joints, o.min_keypoint_score));
  accumulate(t.pose_vs_real, judge_agreement(judged, real, f.joints, o.min_keypoint_score));
  if (f.frame == prev.frame + 1) {
    const auto [p, q] = flicker_terms(prev.pred, pred, prev.truth, truth, prev.mask, f.mask);
    if (!std::isnan(p)) t.flicker_pred += p, t.flicker_truth += q, ++t.pairs;
  }
  prev = {f.frame, pred, truth, f.mask};
  ++t.frames;
}

struct Scorer {
  const PersonDataset& data;
  const std::vector<PersonPlan>& plans;
  const MoveNet& movenet;
  const AppearanceEvalOptions& options;
  const AppearanceEvalProgress& progress;
  int64_t done = 0, total = 0;
  std::map<int, std::array<Eigen::Vector3f, 17>> real_keypoints;  // per data.frames index, judged once

  const std::array<Eigen::Vector3f, 17>& real(int index) {
    auto it = real_keypoints.find(index);
    if (it == real_keypoints.end()) {
      const PersonFrame& f = data.frames[index];
      it = real_keypoints.emplace(index, movenet.keypoints(composite_over_grey(f.image, f.mask))).first;
    }
    return it->second;
  }

  AppearanceScores score(const std::string& method, bool image_metrics, const Predict& predict) {
    Tally t;
    t.image_metrics = image_metrics;
    for (const PersonPlan& plan : plans) {
      Previous prev;
      for (size_t i = 0; i < plan.held.size(); i += options.render_batch) {
        const std::vector<int> chunk(plan.held.begin() + i,
                                     plan.held.begin() + std::min(plan.held.size(), i + options.render_batch));
        const std::vector<cv::Mat> preds = predict(plan, chunk);
        for (size_t k = 0; k < chunk.size(); ++k)
          score_frame(t, prev, preds.at(k), data.frames[chunk[k]], movenet, real(chunk[k]), options);
        done += static_cast<int64_t>(chunk.size());
        if (progress) progress(method, done, total);
      }
    }
    return t.scores(method);
  }
};

Predict nearest_neighbour(const PersonDataset& data) {
  return [&data](const PersonPlan& plan, const std::vector<int>& chunk) {
    std::vector<BodyKeypoints> candidates;
    for (int i : plan.train) candidates.push_back(data.frames[i].joints);
    std::vector<cv::Mat> out;
    for (int h : chunk) {
      const PersonFrame& n = data.frames[plan.train[nearest_pose(data.frames[h].joints, candidates)]];
      out.push_back(composite_over_grey(n.image, n.mask));
    }
    return out;
  };
}

Predict real_frames(const PersonDataset& data) {
  return [&data](const PersonPlan&, const std::vector<int>& chunk) {
    std::vector<cv::Mat> out;
    for (int h : chunk) out.push_back(composite_over_grey(data.frames[h].image, data.frames[h].mask));
    return out;
  };
}

}  // namespace

void AppearanceEvalOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw Error(ErrorCode::kConfig, "evaluation." + field + " = " + value + ": " + rule);
  };
  if (max_frames_per_person < 0) fail("max_frames_per_person", std::to_string(max_frames_per_person), "must be >= 0");
  if (mask_dilation_px < 0 || mask_dilation_px > 64)
    fail("mask_dilation_px", std::to_string(mask_dilation_px), "must be in [0, 64]");
  if (!(min_keypoint_score >= 0 && min_keypoint_score <= 1))
    fail("min_keypoint_score", fmt::format("{}", min_keypoint_score), "must be in [0, 1]");
  if (render_batch < 1) fail("render_batch", std::to_string(render_batch), "must be >= 1");
}

std::vector<AppearanceScores> evaluate_appearance(const std::vector<EvaluatedModel>& models, const PersonDataset& data,
                                                  const AppearanceEvalOptions& options,
                                                  const AppearanceEvalProgress& progress) {
  options.validate();
  for (const EvaluatedModel& m : models) {
    if (!m.model) throw Error(ErrorCode::kInternal, "evaluate_appearance: no model for '" + m.method + "'");
    require_resolution(*m.model, data.crop_size, "the person dataset", "evaluation");
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<PersonPlan> plans = plan_persons(data, options.max_frames_per_person);
  const MoveNet movenet(options.models_dir.empty() ? pose::default_models_dir() : options.models_dir);
  int64_t frames = 0;
  for (const PersonPlan& p : plans) frames += static_cast<int64_t>(p.held.size());
  spdlog::debug("eval appearance: {} person(s), {} held-out frames; max_frames_per_person {}, mask_dilation_px {}, "
                "min_keypoint_score {}, render_batch {}", plans.size(), frames, options.max_frames_per_person,
                options.mask_dilation_px, options.min_keypoint_score, options.render_batch);
  Scorer scorer{data, plans, movenet, options, progress, 0, frames * static_cast<int64_t>(models.size() + 2), {}};
  std::vector<AppearanceScores> rows;
  for (const EvaluatedModel& m : models) {
    Renderer renderer(m.model, options.precision);
    rows.push_back(scorer.score(m.method, true, render_with(data, renderer, options.render_batch)));
  }
  rows.push_back(scorer.score("nearest neighbour", true, nearest_neighbour(data)));
  rows.push_back(scorer.score("real frames", false, real_frames(data)));
  spdlog::info("eval appearance: {} held-out frames of {} person(s), {} method(s) in {:.1f} s", frames, plans.size(),
               rows.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return rows;
}

std::string to_markdown(const std::vector<AppearanceScores>& rows) {
  std::ostringstream s;
  s << "| method | frames | PSNR (dB) | SSIM | L1 in mask | L1 crop | pose error (torso) | missed | "
       "vs MoveNet on real | flicker |\n"
    << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const AppearanceScores& r : rows)
    s << "| " << r.method << " | " << r.frames << " | " << cell(r.psnr, 2) << " | " << cell(r.ssim, 4) << " | "
      << cell(r.l1_masked, 4) << " | " << cell(r.l1, 4) << " | " << cell(r.pose_error, 3) << " | "
      << percent_cell(r.pose_missed) << " | " << cell(r.pose_error_vs_real, 3) << " | " << cell(r.flicker, 2)
      << " |\n";
  return s.str();
}

std::string to_json(const std::vector<AppearanceScores>& rows, const AppearanceEvalOptions& o,
                    const std::vector<SwapScores>& swaps) {
  std::ostringstream s;
  s << "{\"options\": {\"max_frames_per_person\": " << o.max_frames_per_person
    << ", \"mask_dilation_px\": " << o.mask_dilation_px << ", \"min_keypoint_score\": " << json_number(o.min_keypoint_score)
    << ", \"pose_detector\": \"movenet-thunder\", \"ssim\": \"gaussian 11x11 sigma 1.5, mean over BGR channels\""
    << ", \"composite_grey\": 128, \"precision\": \"" << render_precision_name(o.precision) << "\"}, \"rows\": [";
  for (size_t i = 0; i < rows.size(); ++i) {
    const AppearanceScores& r = rows[i];
    s << (i ? ", " : "") << "{\"method\": " << json_string(r.method) << ", \"frames\": " << r.frames
      << ", \"pairs\": " << r.pairs << ", \"psnr\": " << json_number(r.psnr) << ", \"ssim\": " << json_number(r.ssim)
      << ", \"l1_masked\": " << json_number(r.l1_masked) << ", \"l1\": " << json_number(r.l1)
      << ", \"pose_error\": " << json_number(r.pose_error) << ", \"pose_missed\": " << json_number(r.pose_missed)
      << ", \"pose_error_vs_real\": " << json_number(r.pose_error_vs_real)
      << ", \"flicker\": " << json_number(r.flicker) << ", \"pose_by_part\": {";
    for (int p = 0; p < kBodyParts; ++p)
      s << (p ? ", " : "") << "\"" << kBodyPartNames[p] << "\": {\"error\": " << json_number(r.pose_error_by_part[p])
        << ", \"missed\": " << json_number(r.pose_missed_by_part[p]) << "}";
    s << "}}";
  }
  s << "]";
  if (!swaps.empty()) s << ", \"swaps\": " << swaps_json(swaps);
  s << "}";
  return s.str();
}

}  // namespace reenact::appearance
