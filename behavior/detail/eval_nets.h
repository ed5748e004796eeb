// The auxiliary networks of the evaluation (behavior/evaluation.h), each trained from scratch on
// training-split data only: a posture regressor from the behavior code (RE), an action classifier
// (acc) and a real-vs-generated sequence classifier (realism). Sizes follow the reference code.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/rnn.h>

#include <cstdint>

namespace reenact::behavior::detail {

// μ [B, D] -> posture [B, P]: MLP D -> 512 -> 256 -> P.
class RegressorImpl : public torch::nn::Module {
 public:
  RegressorImpl(int latent_dim, int pose_dim);
  torch::Tensor forward(const torch::Tensor& mu);

 private:
  torch::nn::Sequential net_{nullptr};
};
TORCH_MODULE(Regressor);

// Sequence [B, T, P] -> logits [B, classes]: LSTM P -> hidden, last state, FC hidden -> 128 -> classes.
// With classes = 1 it is the realism classifier's shape too (a GRU there, as in the reference).
class SequenceClassifierImpl : public torch::nn::Module {
 public:
  SequenceClassifierImpl(int pose_dim, int hidden, int classes, bool gru);
  torch::Tensor forward(const torch::Tensor& seq);

 private:
  bool gru_;
  torch::nn::LSTM lstm_{nullptr};
  torch::nn::GRU gru_net_{nullptr};
  torch::nn::Sequential head_{nullptr};
};
TORCH_MODULE(SequenceClassifier);

Regressor train_regressor(const torch::Tensor& mu, const torch::Tensor& target, int epochs, uint64_t seed);
SequenceClassifier train_action_classifier(const torch::Tensor& seqs, const torch::Tensor& labels, int classes,
                                           int hidden, int epochs, uint64_t seed);
// Real sequences labelled 1, generated ones 0, balanced per batch.
SequenceClassifier train_realism_classifier(const torch::Tensor& real, const torch::Tensor& fake, int hidden, int epochs,
                                            uint64_t seed);

// Runs `f` over row batches of x under NoGradGuard and concatenates the results.
torch::Tensor batched(const torch::Tensor& x, const std::function<torch::Tensor(const torch::Tensor&)>& f,
                      int64_t batch = 256);

}  // namespace reenact::behavior::detail
