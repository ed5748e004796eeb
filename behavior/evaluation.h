// The paper's evaluation of a behavior model (Tables 1–4) on the held-out split of a dataset.
// Every auxiliary network (regressors, action classifier, realism classifiers) is trained here,
// from scratch, on the *training* split only, and scored on the *held-out* split (the reference
// code's bugs listed in ../shared/docs/behavior-reference.md are not repeated).
//
// Units: TDE and RE are L2 norms of the 51-d pose vector in the model's z-scored units (as the
// reference code; the paper's numbers are in these units); ASD, FSD and APD are in metres of the
// canonical frame (stature 1.70 m), as in DLow's protocol. The distance d_β is in latent units.
//
//   Table 1  TDE@T, RE@T (T ∈ {1,10,20,30,40,50}), action-classifier accuracy on transfers (and on
//            real held-out windows: the upper bound), d_β mean ± std
//   Table 2  ASD / FSD over N = 10 and N = 50 samples per start posture
//   Table 3  realism: mean "real" probability a classifier trained on real vs generated gives
//            held-out generated sequences (0.5 = indistinguishable) for self-reconstruction,
//            transfer, prior samples and flow samples
//   Table 4  APD over N = 50 samples
// Transfer pairs: each held-out window is a source x_β; its target posture x_t is frame 0 of a
// random held-out window of another action (another clip when there is one action only).
//
//   EvaluationReport r = evaluate_behavior(model, dataset, EvaluationOptions{});
//   std::cout << to_markdown(r);
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "behavior/behavior_model.h"
#include "io/mocap/motion_dataset.h"

namespace reenact::behavior {

struct EvaluationOptions {
  uint64_t seed = 0;              // pairs, samples, auxiliary-network training
  int regressor_epochs = 60;      // RE: MLP latent -> 512 -> 256 -> 51 per T
  int classifier_epochs = 15;     // action classifier: LSTM 51 -> classifier_hidden, FC -> 128 -> classes
  int classifier_hidden = 512;    // the reference's size
  int realism_epochs = 8;         // realism: GRU 51 -> 256 + linear, per kind of generated sequence
  int realism_hidden = 256;
  int sample_starts = 100;        // start postures for ASD/FSD/APD (held-out windows, evenly spaced)
  void validate() const;
};

struct MeanStd {
  double mean = 0, std = 0;
};

struct EvaluationReport {
  std::string objective;           // the model's objective (full, no_posture, cvae, cae)
  int64_t train_windows = 0, test_windows = 0;
  std::vector<int> horizons;       // T values of Table 1
  std::vector<double> tde, re;     // per T
  double accuracy = 0;             // action classifier on transfers, labelled with the source action
  double accuracy_real = 0;        // on real held-out windows (upper bound)
  int actions = 0;                 // classes the classifier knows
  MeanStd d_beta;
  double kl_test = 0;              // mean KL of the held-out posteriors (nats)
  double asd10 = 0, fsd10 = 0, asd50 = 0, fsd50 = 0, apd50 = 0;
  std::string sampler;             // "flow" or "prior" (no flow in the model)
  // Table 3, mean "real" probability; NaN where not applicable (no flow).
  double realism_self = 0, realism_transfer = 0, realism_prior = 0, realism_flow = 0;
  double flow_loglik_per_dim = 0;  // held-out posterior samples: log p_flow(z) / D; NaN without a flow
  double prior_loglik_per_dim = 0; // the same samples under N(0, I): the gap the flow closes
};

using EvaluationProgress = std::function<void(const std::string& stage, int done, int total)>;

EvaluationReport evaluate_behavior(BehaviorModel& model, const io::MotionDataset& data, const EvaluationOptions& options,
                                   const EvaluationProgress& progress = {});

std::string to_markdown(const EvaluationReport& report);
std::string to_json(const EvaluationReport& report);  // one JSON object

// Pure metrics on sample sets, for tests. samples: [N, T, P] (N sequences of T frames of P numbers).
// APD: mean over pairs i != j of ‖s_i − s_j‖ (flattened sequences).
double average_pairwise_distance(const std::vector<float>& samples, int n, int frames, int dims);
// ASD: mean over i of min_{j≠i} mean_t ‖s_i[t] − s_j[t]‖; FSD: the same at the last frame only.
std::pair<double, double> average_and_final_self_distance(const std::vector<float>& samples, int n, int frames, int dims);

}  // namespace reenact::behavior
