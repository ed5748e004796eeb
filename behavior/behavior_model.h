// BehaviorModel: everything needed to run a trained behavior model, in one file (house rule 10):
// format tag and version, the BehaviorOptions as YAML, the canonical-frame options and frame rate
// of the training data, the z-score statistics, the networks (encoder/decoder, posture model) and,
// once `reenact train flow` has run, the normalizing flow. Written atomically (.part + rename);
// loading checks every key and names the missing one (Error kModel).
//
//   BehaviorModel m = load_behavior_model("models/behavior/cmu.pt");
//   torch::Tensor x = m.normalize(windows);   // metres -> z-scored
#pragma once

#include <torch/serialize/archive.h>

#include <string>
#include <vector>

#include "behavior/behavior_net.h"
#include "behavior/behavior_options.h"
#include "behavior/flow.h"
#include "io/core/motion.h"

namespace reenact::behavior {

struct BehaviorModel {
  BehaviorOptions options;
  CanonicalOptions canonical;     // how windows were put in the canonical frame for training
  double fps = 25.0;              // frame rate of the training windows
  std::string dataset_config;     // the dataset's YAML (provenance: what the model was trained on)
  std::vector<float> mean, std;   // [pose_dim] z-score statistics of the training windows
  double gamma_kl = 0.0;          // the multiplier reached in training (logged, not needed to run)
  int epochs_trained = 0;
  BehaviorNet net{nullptr};
  PostureModel posture{nullptr};
  Flow flow{nullptr};             // null until a flow is trained

  // Fresh, untrained networks for the options (net and posture; no flow).
  static BehaviorModel create(const BehaviorOptions& options, const CanonicalOptions& canonical, double fps,
                              std::vector<float> mean, std::vector<float> std, std::string dataset_config);
  bool has_flow() const { return !flow.is_empty(); }
  int pose_dim() const { return options.network.pose_dim; }
  int seq_len() const { return options.network.seq_len; }
  int latent_dim() const { return options.network.latent_dim; }

  // metres [..., pose_dim] <-> z-scored units
  torch::Tensor normalize(const torch::Tensor& metres) const;
  torch::Tensor denormalize(const torch::Tensor& z_scored) const;
  void eval();   // networks to eval mode
};

void write_behavior_model(const BehaviorModel& model, torch::serialize::OutputArchive& archive);
BehaviorModel read_behavior_model(torch::serialize::InputArchive& archive, const std::string& where);

void save_behavior_model(const BehaviorModel& model, const std::string& path);  // atomic; Error(kOutput)
// Error(kModel) naming the file: missing, not a reenact behavior model, wrong version, missing key.
BehaviorModel load_behavior_model(const std::string& path);

// The shipped default model: $REENACT_BEHAVIOR_MODEL, else models/behavior/cmu.pt of the data folder (io/data_dir.h).
std::string default_model_path();

// Writes an archive to `path` through `path.part` and a rename; Error(kOutput) naming the file.
void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path);

}  // namespace reenact::behavior
