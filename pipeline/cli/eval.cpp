// `reenact eval behavior --model M --data D [--json]`: the paper's Tables 1-4 on the held-out split
// (behavior/evaluation.h). Auxiliary networks are trained on the training split on the spot.
// `reenact eval appearance --model M --data person.npz [--baseline-unet U] [--swaps] [--swap-grid G.png]
// [--json]`: the renderer on held-out frames against nearest-neighbour retrieval and the plain U-Net,
// and optionally each person's appearance in the other persons' poses (appearance/evaluation.h);
// with --native, judged at the video's resolution instead (appearance/native_evaluation.h).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>

#include "appearance/appearance_model.h"
#include "appearance/evaluation.h"
#include "appearance/native_evaluation.h"
#include "behavior/evaluation.h"
#include "io/core/error.h"
#include "pipeline/cli/commands.h"
#include "pipeline/cli/dataset_input.h"
#include "pipeline/process/file_output.h"
#include "pipeline/process/progress.h"
#include "pose/pose_models.h"

namespace reenact::pipeline {
namespace {

struct EvalCliOptions {
  std::string model, data;
  bool json = false;
  behavior::EvaluationOptions options;
};

int run_eval_behavior(const EvalCliOptions& o, const GlobalOptions& global) {
  behavior::BehaviorModel model = behavior::load_behavior_model(o.model);
  const io::MotionDataset data = load_or_build_dataset(o.data, global.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("eval", 6, progress_wanted(global.quiet) && !o.json);
  const behavior::EvaluationReport r =
      behavior::evaluate_behavior(model, data, o.options, [&](const std::string& stage, int done, int) {
        bar.update(done);
        if (done < 6) spdlog::debug("eval: {}", stage);
      });
  bar.finish();
  std::cout << (o.json ? behavior::to_json(r) + "\n" : behavior::to_markdown(r));
  spdlog::info("evaluated '{}' in {:.1f} s", o.model,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

struct EvalAppearanceCliOptions {
  std::string model, data, baseline_unet;
  std::string swap_grid;  // PNG path; "" = none
  bool json = false;
  bool swaps = false;
  bool native = false;
  std::string precision = "fp32";
  appearance::AppearanceEvalOptions options;
  appearance::DetailOptions detail;
  std::string examples;  // --native: folder of example PNGs
  bool detail_from_appearance = false;
  bool detail_auto = false;  // --detail-auto
};

// The grid's folder is checked before minutes of work, not after.
void check_grid_folder(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::absolute(path).parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': folder '" + dir.string() + "' does not exist");
}

// --swaps: the model with each person's appearance in every person's held-out poses.
std::vector<appearance::SwapScores> run_swaps(const EvalAppearanceCliOptions& o, const GlobalOptions& global,
                                              const std::shared_ptr<appearance::AppearanceModel>& model,
                                              const appearance::PersonDataset& data,
                                              const appearance::AppearanceEvalOptions& options) {
  ProgressBar bar("swaps", 0, progress_wanted(global.quiet) && !o.json);
  cv::Mat grid;
  std::vector<appearance::SwapScores> swaps = appearance::evaluate_swaps(
      model, data, options, o.swap_grid.empty() ? nullptr : &grid,
      [&](const std::string&, int64_t done, int64_t total) {
        bar.set_total(total);
        bar.update(done);
      });
  bar.finish();
  if (!o.swap_grid.empty()) {
    write_png(grid, o.swap_grid);
    spdlog::info("wrote the swap grid '{}' ({}x{})", o.swap_grid, grid.cols, grid.rows);
  }
  return swaps;
}

// --native: the held-out frames at the video's own resolution (appearance/native_evaluation.h).
int run_eval_native(const EvalAppearanceCliOptions& o, const GlobalOptions& global) {
  if (!o.baseline_unet.empty() || o.swaps || !o.swap_grid.empty())
    throw Error(ErrorCode::kUsage, "--native scores one model against its baselines; it does not take "
                                   "--baseline-unet, --swaps or --swap-grid (run those without --native)");
  appearance::NativeEvalOptions options;
  options.max_frames_per_person = o.options.max_frames_per_person;
  options.mask_dilation_px = o.options.mask_dilation_px;
  options.min_keypoint_score = o.options.min_keypoint_score;
  options.models_dir = o.options.models_dir.empty() ? pose::default_models_dir() : o.options.models_dir;
  options.precision = appearance::parse_render_precision(o.precision);
  options.detail = o.detail;
  options.examples_dir = o.examples;
  options.detail_from_nearest = !o.detail_from_appearance;
  options.detail_auto = o.detail_auto;
  if (!options.examples_dir.empty() && !std::filesystem::is_directory(options.examples_dir))
    throw Error(ErrorCode::kOutput, "--examples '" + o.examples + "': no such folder; create it first");
  options.validate();  // before anything is loaded
  auto model = std::make_shared<appearance::AppearanceModel>(appearance::load_appearance_model(o.model));
  const appearance::PersonDataset data = appearance::load_person_dataset(o.data);
  ProgressBar bar("eval", 0, progress_wanted(global.quiet) && !o.json);
  const std::vector<appearance::NativeScores> rows =
      appearance::evaluate_native(model, data, options, [&](const std::string&, int64_t done, int64_t total) {
        bar.set_total(total);
        bar.update(done);
      });
  bar.finish();
  std::cout << (o.json ? appearance::to_json(rows, options) + "\n" : appearance::to_markdown(rows));
  return 0;
}

int run_eval_appearance(const EvalAppearanceCliOptions& o, const GlobalOptions& global) {
  if (o.native) return run_eval_native(o, global);
  o.options.validate();  // before anything is loaded
  if (!o.swap_grid.empty()) check_grid_folder(o.swap_grid);
  std::vector<appearance::EvaluatedModel> models{
      {"model", std::make_shared<appearance::AppearanceModel>(appearance::load_appearance_model(o.model))}};
  if (!o.baseline_unet.empty()) {
    auto unet = std::make_shared<appearance::AppearanceModel>(appearance::load_appearance_model(o.baseline_unet));
    if (unet->options.network.appearance_branch)
      throw Error(ErrorCode::kUsage, "--baseline-unet '" + o.baseline_unet + "' has an appearance branch; give a model "
                                     "trained with network.appearance_branch: false");
    models.push_back({"U-Net (no appearance)", std::move(unet)});
  }
  const appearance::PersonDataset data = appearance::load_person_dataset(o.data);
  appearance::AppearanceEvalOptions options = o.options;
  options.precision = appearance::parse_render_precision(o.precision);
  if (options.models_dir.empty()) options.models_dir = pose::default_models_dir();
  ProgressBar bar("eval", 0, progress_wanted(global.quiet) && !o.json);
  const std::vector<appearance::AppearanceScores> rows = appearance::evaluate_appearance(
      models, data, options, [&](const std::string&, int64_t done, int64_t total) {
        bar.set_total(total);
        bar.update(done);
      });
  bar.finish();
  const bool swapped = o.swaps || !o.swap_grid.empty();
  const std::vector<appearance::SwapScores> swaps =
      swapped ? run_swaps(o, global, models.front().model, data, options) : std::vector<appearance::SwapScores>{};
  if (o.json) std::cout << appearance::to_json(rows, options, swaps) << "\n";
  else std::cout << appearance::to_markdown(rows) << (swapped ? "\n" + appearance::to_markdown(swaps) : "");
  return 0;
}

void add_eval_appearance(CLI::App& eval, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<EvalAppearanceCliOptions>();
  CLI::App* a = eval.add_subcommand("appearance", "The appearance renderer on a person dataset's held-out frames, "
                                                  "with nearest-neighbour and U-Net baselines");
  a->add_option("--model", o->model, "Appearance model file (.pt)")->required()->check(CLI::ExistingFile);
  a->add_option("--data", o->data, "Person dataset (.npz from 'reenact appearance dataset'); scored on its held-out "
                                   "frames, appearance from a training frame of the same person")
      ->required()
      ->check(CLI::ExistingFile);
  a->add_option("--baseline-unet", o->baseline_unet, "Also score this model without appearance branch "
                                                     "(network.appearance_branch: false)")
      ->check(CLI::ExistingFile);
  a->add_flag("--swaps", o->swaps, "Also render each person's appearance in every person's held-out poses and "
                                   "score the poses and whose colours the renders wear (a second table; JSON key \"swaps\")");
  a->add_option("--swap-grid", o->swap_grid, "Write a PNG of each appearance in another person's poses, under "
                                             "that person's real crops (implies --swaps)");
  a->add_flag("--native", o->native, "Judge at the video's resolution: each held-out frame predicted at the size of the "
                                     "person's box in the video (nearest neighbour, the model scaled up, the model with "
                                     "the reference frame's detail) against the real frame, with sharpness");
  a->add_option("--detail-strength", o->detail.strength, "--native: how much of the reference's detail (0 = none)")
      ->capture_default_str();
  a->add_flag("--detail-auto", o->detail_auto, "--native: each person's strength as 'transfer --detail auto' chooses it "
                                             "(instead of --detail-strength)");
  a->add_option("--detail-agreement", o->detail.agreement_grey, "--native: grey levels of disagreement between "
                                                                "warp and render at which the detail is off")
      ->capture_default_str();
  a->add_option("--detail-cut", o->detail.cut_px, "--native: resolution above which the detail replaces the render "
                                                  "(0 = half the model's size)")
      ->capture_default_str();
  a->add_option("--detail-colour", o->detail.colour, "--native: share of the warp's coarse band (colours) taken too")
      ->capture_default_str();
  a->add_flag("--detail-align", o->detail.align, "--native: move the detail's warp along the optical flow from the render");
  a->add_flag("--detail-from-appearance", o->detail_from_appearance, "--native: the detail from the appearance "
                                                                     "frame, not from the training frame nearest in pose");
  a->add_option("--examples", o->examples, "--native: folder for one PNG per person, real | nearest neighbour | "
                                           "upscaled | native at the person's size");
  a->add_flag("--json", o->json, "Print one JSON object instead of the table");
  a->add_option("--max-frames", o->options.max_frames_per_person, "Held-out frames per person, the first in time (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  a->add_option("--models", o->options.models_dir, "Folder of the pose models (MoveNet-thunder judges the poses)");
  a->add_option("--mask-dilation", o->options.mask_dilation_px, "Person mask dilation for the masked L1, px")
      ->capture_default_str();
  a->add_option("--min-score", o->options.min_keypoint_score, "MoveNet keypoints below this score count as missed")
      ->capture_default_str();
  a->add_option("--precision", o->precision, "Decoder arithmetic: fp32 (the same numbers on every CPU), bf16, or auto "
                                             "(bf16 where the CPU has it natively, as the renderers do)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "fp32", "bf16"}));
  a->footer("Metrics: PSNR (dB), SSIM, L1 in the dilated person mask and on the crop (composites over grey, [0, 1]);\n"
            "pose error = MoveNet-thunder on the render vs the conditioning joints (torso lengths) and its missed\n"
            "keypoints; flicker = frame-to-frame change in the person region / the real video's.\n"
            "--native: the same image metrics at the person's size in the video, and sharpness = variance of the\n"
            "Laplacian of the prediction / the real frame's inside the person (1 = as sharp as the video); also\n"
            "L1 and sharpness in a face box and hand boxes apart (the stickman draws neither), and flicker.\n"
            "Swaps: person A's appearance in person B's held-out poses, same pose metrics vs B's joints; the\n"
            "diagonal (A = B) is the reference, pose numbers worse off it mean the appearance carries pose.\n"
            "Example:\n  reenact eval appearance --model aerobics.pt --data aerobics.npz --baseline-unet aerobics_unet.pt "
            "--max-frames 200\n"
            "  reenact eval appearance --model fashion.pt --data two_persons.npz --swap-grid swaps.png");
  a->callback([o, &global, &run] { run = [o, &global] { return run_eval_appearance(*o, global); }; });
}

}  // namespace

void add_eval(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<EvalCliOptions>();
  CLI::App* eval = app.add_subcommand("eval", "Evaluate models as in the paper");
  eval->require_subcommand(1);
  CLI::App* b = eval->add_subcommand("behavior", "Tables 1-4 of the paper on a dataset's held-out split");
  b->add_option("--model", o->model, "Behavior model file")->required()->check(CLI::ExistingFile);
  b->add_option("--data", o->data, "Dataset (.npz or config .yaml); scored on its held-out split")
      ->required()
      ->check(CLI::ExistingFile);
  b->add_flag("--json", o->json, "Print one JSON object instead of the tables");
  b->add_option("--seed", o->options.seed, "Seed of pairs, samples and auxiliary networks")->capture_default_str();
  b->add_option("--regressor-epochs", o->options.regressor_epochs, "Epochs of each RE regressor")->capture_default_str();
  b->add_option("--classifier-epochs", o->options.classifier_epochs, "Epochs of the action classifier")
      ->capture_default_str();
  b->add_option("--classifier-hidden", o->options.classifier_hidden, "LSTM width of the action classifier")
      ->capture_default_str();
  b->add_option("--realism-epochs", o->options.realism_epochs, "Epochs of each realism classifier")->capture_default_str();
  b->add_option("--sample-starts", o->options.sample_starts, "Start postures for ASD/FSD/APD")->capture_default_str();
  b->footer("Example:\n  reenact eval behavior --model full.pt --data cmu_bandai.npz");
  b->callback([o, &global, &run] { run = [o, &global] { return run_eval_behavior(*o, global); }; });
  add_eval_appearance(*eval, global, run);
}

}  // namespace reenact::pipeline
