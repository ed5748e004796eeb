// evaluate_swaps and its report (appearance/evaluation.h): the appearance of one person rendered in
// the held-out poses of another, judged by MoveNet-thunder exactly as evaluate_appearance judges
// its pose numbers (detail/eval_common.h) and by whose colours the renders wear, and the grid that
// shows it.
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "appearance/appearance_model.h"
#include "appearance/detail/eval_common.h"
#include "appearance/evaluation.h"
#include "appearance/renderer.h"
#include "io/core/error.h"
#include "pose/pose_models.h"

namespace reenact::appearance {
namespace {

using namespace detail;

std::string file_name(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// `count` positions spread evenly over [0, n): round(k (n − 1) / (count − 1)), strictly increasing
// for count <= n.
std::vector<size_t> evenly_spaced(size_t n, int count) {
  std::vector<size_t> out;
  for (int k = 0; k < count; ++k)
    out.push_back(count == 1 ? 0 : static_cast<size_t>(std::lround(k * (n - 1.0) / (count - 1))));
  return out;
}

// One appearance person's two rows of the grid, collected while its pairs are scored.
struct GridBlock {
  size_t look = 0, posed = 0;    // indices into the plans
  std::vector<size_t> shown;     // positions in plans[posed].held shown, in time order
  std::vector<int> frames;       // data.frames indices of the poses shown
  std::vector<cv::Mat> renders;  // their composites with look's appearance
};

struct SwapScorer {
  const PersonDataset& data;
  const MoveNet& movenet;
  const AppearanceEvalOptions& options;
  const AppearanceEvalProgress& progress;
  const Predict& render;
  // Per plan: the mean colour histogram of its person's training frames, and the person.
  std::vector<cv::Mat> looks;
  std::vector<int> look_person;
  int64_t done = 0, total = 0;

  // Index into looks of the person whose colours `render` (over the conditioning `mask`) is nearest to.
  int nearest_look(const cv::Mat& render, const cv::Mat& mask) const {
    const cv::Mat h = colour_histogram(render, mask);
    int best = -1;
    double best_d = 2;
    for (size_t i = 0; i < looks.size(); ++i) {
      const double d = histogram_distance(h, looks[i]);
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    return best;
  }

  // block: if not null, the renders at its `shown` positions are kept.
  SwapScores score(const PersonPlan& look, const PersonPlan& posed, GridBlock* block) {
    PoseAgreement sum;
    int matched = 0;
    const size_t batch = static_cast<size_t>(options.render_batch);
    for (size_t i = 0; i < posed.held.size(); i += batch) {
      const std::vector<int> chunk(posed.held.begin() + i, posed.held.begin() + std::min(posed.held.size(), i + batch));
      const std::vector<cv::Mat> preds = render(look, chunk);
      for (size_t k = 0; k < chunk.size(); ++k) {
        accumulate(sum, judge_pose(movenet, preds.at(k), data.frames[chunk[k]].joints, options.min_keypoint_score));
        const int nearest = nearest_look(preds[k], data.frames[chunk[k]].mask);
        if (nearest >= 0 && look_person[static_cast<size_t>(nearest)] == look.person) ++matched;
        if (block && std::binary_search(block->shown.begin(), block->shown.end(), i + k))
          block->frames.push_back(chunk[k]), block->renders.push_back(preds[k]);
      }
      done += static_cast<int64_t>(chunk.size());
      if (progress) progress("swaps", done, total);
    }
    SwapScores s;
    s.appearance_person = look.person, s.appearance = file_name(data.videos[look.person].path);
    s.pose_person = posed.person, s.pose = file_name(data.videos[posed.person].path);
    s.frames = static_cast<int>(posed.held.size());
    s.pose_error = detail::pose_error(sum);
    s.pose_missed = missed_rate(sum);
    s.look_match = s.frames ? static_cast<double>(matched) / s.frames : 0;
    return s;
  }
};

// White text with a dark outline, legible on crops and on the label cell alike.
void put_label(cv::Mat& image, const std::string& text, cv::Point origin) {
  constexpr double kScale = 0.35;
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, kScale, cv::Scalar::all(0), 3, cv::LINE_AA);
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, kScale, cv::Scalar::all(255), 1, cv::LINE_AA);
}

// The video's stem, cut to fit `width_px` at the label size.
std::string fitted_name(const std::string& path, int width_px) {
  std::string name = std::filesystem::path(path).stem().string();
  int baseline = 0;
  while (name.size() > 1 && cv::getTextSize(name, cv::FONT_HERSHEY_SIMPLEX, 0.35, 1, &baseline).width > width_px)
    name.pop_back();
  return name;
}

void place(cv::Mat& grid, const cv::Mat& crop, int x, int y, int cell) {
  cv::Mat target = grid(cv::Rect(x, y, cell, cell));
  if (crop.cols == cell) crop.copyTo(target);
  else cv::resize(crop, target, target.size(), 0, 0, cv::INTER_NEAREST);
}

cv::Mat draw_grid(const PersonDataset& data, const std::vector<PersonPlan>& plans,
                  const std::vector<GridBlock>& blocks, int poses) {
  const int c = std::max(data.crop_size, kSwapGridMinCell);
  cv::Mat grid(2 * c * static_cast<int>(blocks.size()), c * (1 + poses), CV_8UC3, cv::Scalar::all(128));
  for (size_t i = 0; i < blocks.size(); ++i) {
    const GridBlock& b = blocks[i];
    const int top = 2 * c * static_cast<int>(i);
    cv::Mat label = grid(cv::Rect(0, top, c, c));
    label.setTo(cv::Scalar::all(48));
    put_label(label, "look:", {4, 14});
    put_label(label, fitted_name(data.videos[plans[b.look].person].path, c - 8), {4, 28});
    put_label(label, "pose:", {4, 48});
    put_label(label, fitted_name(data.videos[plans[b.posed].person].path, c - 8), {4, 62});
    place(grid, data.frames[plans[b.look].appearance].image, 0, top + c, c);
    for (size_t k = 0; k < b.frames.size(); ++k) {
      const int x = c * static_cast<int>(1 + k);
      place(grid, data.frames[b.frames[k]].image, x, top, c);
      cv::Mat real = grid(cv::Rect(x, top, c, c));
      put_label(real, "#" + std::to_string(data.frames[b.frames[k]].frame), {3, 12});
      place(grid, b.renders[k], x, top + c, c);
    }
  }
  return grid;
}

}  // namespace

std::vector<SwapScores> evaluate_swaps(const std::shared_ptr<AppearanceModel>& model, const PersonDataset& data,
                                       const AppearanceEvalOptions& options, cv::Mat* grid,
                                       const AppearanceEvalProgress& progress) {
  options.validate();
  if (!model) throw Error(ErrorCode::kInternal, "evaluate_swaps: no model");
  require_resolution(*model, data.crop_size, "the person dataset", "evaluation");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<PersonPlan> plans = plan_persons(data, options.max_frames_per_person);
  const MoveNet movenet(options.models_dir.empty() ? pose::default_models_dir() : options.models_dir);
  int64_t frames = 0;
  int poses = kSwapGridPoses;
  for (const PersonPlan& p : plans) {
    frames += static_cast<int64_t>(p.held.size());
    poses = std::min(poses, static_cast<int>(p.held.size()));
  }
  Renderer renderer(model, options.precision);
  const Predict render = render_with(data, renderer, options.render_batch);
  SwapScorer scorer{data, movenet, options, progress, render, {}, {}, 0, frames * static_cast<int64_t>(plans.size())};
  for (const PersonPlan& p : plans) {
    cv::Mat sum = cv::Mat::zeros(1, 512, CV_64F);
    for (size_t k : evenly_spaced(p.train.size(), static_cast<int>(std::min<size_t>(p.train.size(), 64))))
      sum += colour_histogram(data.frames[p.train[k]].image, data.frames[p.train[k]].mask);
    const double total = cv::sum(sum)[0];
    scorer.looks.push_back(total > 0 ? cv::Mat(sum / total) : sum);
    scorer.look_person.push_back(p.person);
  }
  std::vector<SwapScores> rows;
  std::vector<GridBlock> blocks;
  for (size_t a = 0; a < plans.size(); ++a) {
    GridBlock block{a, (a + 1) % plans.size(), {}, {}, {}};
    block.shown = evenly_spaced(plans[block.posed].held.size(), poses);
    for (size_t b = 0; b < plans.size(); ++b)
      rows.push_back(scorer.score(plans[a], plans[b], grid && b == block.posed ? &block : nullptr));
    if (grid) blocks.push_back(std::move(block));
  }
  if (grid) *grid = draw_grid(data, plans, blocks, poses);
  spdlog::info("eval appearance: {} swap pair(s) of {} person(s), {} renders in {:.1f} s", rows.size(), plans.size(),
               scorer.total, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return rows;
}

std::string to_markdown(const std::vector<SwapScores>& swaps) {
  std::ostringstream s;
  s << "| appearance of | poses of | frames | pose error (torso) | missed | look match |\n|---|---|---:|---:|---:|---:|\n";
  for (const SwapScores& r : swaps)
    s << "| " << r.appearance << " | " << (r.pose_person == r.appearance_person ? "(self) " : "") << r.pose << " | "
      << r.frames << " | " << cell(r.pose_error, 3) << " | " << percent_cell(r.pose_missed) << " | "
      << percent_cell(r.look_match) << " |\n";
  return s.str();
}

namespace detail {

std::string swaps_json(const std::vector<SwapScores>& swaps) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < swaps.size(); ++i) {
    const SwapScores& r = swaps[i];
    s << (i ? ", " : "") << "{\"appearance\": " << json_string(r.appearance)
      << ", \"appearance_person\": " << r.appearance_person << ", \"pose\": " << json_string(r.pose)
      << ", \"pose_person\": " << r.pose_person << ", \"frames\": " << r.frames
      << ", \"pose_error\": " << json_number(r.pose_error) << ", \"pose_missed\": " << json_number(r.pose_missed)
      << ", \"look_match\": " << json_number(r.look_match) << "}";
  }
  s << "]";
  return s.str();
}

}  // namespace detail
}  // namespace reenact::appearance
