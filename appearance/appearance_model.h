// AppearanceModel: everything needed to render with a trained appearance model, in one file
// (house rule 10): format tag and version, the AppearanceOptions as YAML, what it was trained on
// (videos, steps) and the VUNet's weights. Written atomically; loading checks every key and names
// the missing one (Error kModel).
//
// Tensor conventions of the renderer: images RGB in [-1, 1], stickmen in [0, 1], alpha in [0, 1],
// all [B, C, R, R] with R = options.network.resolution.
//
//   AppearanceModel m = load_appearance_model("models/appearance/aerobics.pt");
#pragma once

#include <torch/serialize/archive.h>

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/appearance_options.h"
#include "appearance/stickman.h"
#include "appearance/vunet.h"

namespace reenact::appearance {

struct AppearanceModel {
  AppearanceOptions options;
  std::vector<std::string> trained_on;  // the videos of the training data (provenance)
  int64_t steps_trained = 0;
  double gamma_kl = 0;                  // the multiplier reached in training (logged, not needed to run)
  double fit_held_out_l1 = -1;          // a fit's held-out L1 at its end (-1: not a fit / not measured)
  VUNet net{nullptr};

  static AppearanceModel create(const AppearanceOptions& options);
  int resolution() const { return options.network.resolution; }
  void eval();
};

void write_appearance_model(const AppearanceModel& model, torch::serialize::OutputArchive& archive);
AppearanceModel read_appearance_model(torch::serialize::InputArchive& archive, const std::string& where);
void save_appearance_model(const AppearanceModel& model, const std::string& path);  // atomic; Error(kOutput)
// Error(kModel) naming the file: missing, not a reenact appearance model, wrong version, missing key.
AppearanceModel load_appearance_model(const std::string& path);
// Error(kModel) unless the model renders crops of `size` px (a dataset or request of another size).
void require_resolution(const AppearanceModel& model, int size, const std::string& what, const std::string& where);

// The shipped default model: $REENACT_APPEARANCE_MODEL, else models/appearance/default.pt of the data folder (io/data_dir.h).
std::string default_appearance_model_path();

// Writes an archive to `path` through `path.part` and a rename; Error(kOutput) naming the file.
void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path);

// Conversions between OpenCV crops and the renderer's tensors.
torch::Tensor image_tensor(const std::vector<cv::Mat>& bgr);          // CV_8UC3 -> [B, 3, S, S] RGB [-1, 1]
torch::Tensor mask_tensor(const std::vector<cv::Mat>& masks);         // CV_8U -> [B, 1, S, S] [0, 1]
torch::Tensor stickman_tensor(const std::vector<cv::Mat>& stickmen);  // CV_8UC(n) -> [B, n, S, S] [0, 1]
cv::Mat to_bgr(const torch::Tensor& rgb);    // [3, S, S] in [-1, 1] -> CV_8UC3
cv::Mat to_mask(const torch::Tensor& alpha); // [1, S, S] in [0, 1] -> CV_8U

}  // namespace reenact::appearance
