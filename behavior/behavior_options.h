// Options of the behavior model (paper §3–4): network sizes, the training objective (full model
// and the baselines of Table 1), the optimisation schedule, and the normalizing flow. Read from
// configs/behavior/*.yaml (every field documented there); validate() names field and value.
// The resolved YAML text travels inside every model file and checkpoint.
//
//   BehaviorOptions o = read_behavior_options("configs/behavior/cpu.yaml");
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace reenact::behavior {

// Which objective trains the encoder/decoder (paper Table 1 rows).
enum class Objective {
  kFull,     // Eq. 5: information budget (dual gradient descent on γ_KL) + posture disentanglement γ_C
  kNoPosture,// Eq. 4: the budget only (the paper's "ours, γ_C = 0")
  kCvae,     // Eq. 1: KL weight fixed (kl_weight), no disentanglement
  kCae,      // no variational bottleneck (z = μ), no KL, no disentanglement
};
const char* to_string(Objective o);

struct NetworkOptions {
  int pose_dim = 51;         // 17 joints x 3, z-scored
  int latent_dim = 1024;     // = encoder and decoder LSTM hidden size: the decoder's h and c start at z
  int seq_len = 50;          // frames encoded; the decoder predicts as many
  std::vector<int> posture_hidden{1024, 512, 256};  // auxiliary posture model p̂ψ MLP on μ
  int posture_frame_embed = 128;                    // one-hot frame index -> embedding width
  void validate() const;
};

struct ObjectiveOptions {
  Objective objective = Objective::kFull;
  double rec_weight = 2.5;         // weight of the reconstruction MSE (z-scored units)
  double info_budget_nats = 100;   // I_KL: the KL the dual step steers to (nats per sample)
  double dual_lr = 1e-5;           // η of γ_KL <- max(0, γ_KL - η (I_KL - KL))
  double gamma_kl_init = 0.0;      // γ_KL at the start
  double kl_weight = 1.0;          // cVAE only: the fixed KL weight of Eq. 1
  double gamma_c = 0.01;           // weight of the posture-model term (reference code; paper text 0.1)
  std::vector<double> posture_clamps{0.45, 0.70};  // -γ_C Σ min(L_ψ, c): push stops once ψ fails this much
  int posture_steps = 5;           // inner Adam steps of ψ per iteration
  double posture_lr = 1e-4;
  bool variational() const { return objective != Objective::kCae; }
  bool budget() const { return objective == Objective::kFull || objective == Objective::kNoPosture; }
  bool disentangle() const { return objective == Objective::kFull && gamma_c > 0; }
  void validate() const;
};

struct TrainingOptions {
  int epochs = 50;
  int batch = 64;
  double lr = 1e-4;                         // Adam, encoder + decoder
  std::vector<int> lr_decay_epochs{10, 22, 35};  // lr *= lr_decay at the start of these epochs
  double lr_decay = 0.3;
  int freeze_last_epochs = 10;              // the VAE is frozen (ψ still trains) for the last epochs
  uint64_t seed = 0;
  void validate() const;
};

struct FlowOptions {
  int blocks = 15;          // [ActNorm, coupling on half A, coupling on half B, permutation] x blocks
  int hidden = 2048;        // width of the s/t MLPs
  int hidden_layers = 3;    // hidden layers of each s/t MLP
  int epochs = 5;
  int batch = 64;
  double lr = 2.88e-5;      // Adam
  double beta1 = 0.5, beta2 = 0.9;
  uint64_t seed = 0;
  void validate() const;
};

struct BehaviorOptions {
  NetworkOptions network;
  ObjectiveOptions objective;
  TrainingOptions training;
  FlowOptions flow;
  void validate() const;  // Error(kConfig) "<field> = <value>: <rule>"
};

// Error(kConfig) naming the file and key for a bad value, a bad type or an unknown key.
BehaviorOptions read_behavior_options(const std::string& yaml_path);
BehaviorOptions parse_behavior_options(const std::string& yaml_text, const std::string& where);
// YAML text that parse_behavior_options reads back to the same options.
std::string to_yaml(const BehaviorOptions& options);

}  // namespace reenact::behavior
