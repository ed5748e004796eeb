// Evaluation metrics against hand-computed values; the auxiliary networks really train.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "behavior/detail/eval_nets.h"
#include "behavior/evaluation.h"

namespace reenact::behavior {
namespace {

TEST(DiversityMetrics, MatchHandComputedValues) {
  // Three 2-frame, 1-d sequences: s0 = (0, 0), s1 = (1, 4), s2 = (2, 2).
  const std::vector<float> s{0, 0, 1, 4, 2, 2};
  EXPECT_NEAR(average_pairwise_distance(s, 3, 2, 1), (std::sqrt(17.0) + std::sqrt(8.0) + std::sqrt(5.0)) / 3, 1e-9);
  const auto [asd, fsd] = average_and_final_self_distance(s, 3, 2, 1);
  EXPECT_NEAR(asd, 5.0 / 3, 1e-9);  // nearest others: 2 (s2), 1.5 (s2), 1.5 (s1)
  EXPECT_NEAR(fsd, 2.0, 1e-9);      // final frames 0, 4, 2
  EXPECT_EQ(average_pairwise_distance({1, 2}, 1, 2, 1), 0.0);
}

TEST(EvaluationNets, RealismClassifierLearnsToTellNoisyFromReal) {
  // The reference code's realism classifier never trained (its optimiser held another net's
  // parameters). Ours must separate smooth sequences from the same sequences with jitter.
  torch::manual_seed(0);
  const torch::Tensor t = torch::linspace(0, 1, 20).view({1, 20, 1});
  auto make = [&](int n) { return torch::sin(t * 6 + torch::rand({n, 1, 1}) * 6).expand({n, 20, 4}).contiguous(); };
  const torch::Tensor real = make(1024), fake = make(1024) + torch::randn({1024, 20, 4}) * 0.5;
  detail::SequenceClassifier c = detail::train_realism_classifier(real, fake, 32, 20, 1);
  const torch::Tensor held_real = make(64), held_fake = make(64) + torch::randn({64, 20, 4}) * 0.5;
  torch::NoGradGuard no_grad;
  EXPECT_GT(torch::sigmoid(c->forward(held_real)).mean().item<double>(), 0.8);
  EXPECT_LT(torch::sigmoid(c->forward(held_fake)).mean().item<double>(), 0.2);
}

TEST(EvaluationNets, RegressorFitsHeldOutData) {
  torch::manual_seed(1);
  const torch::Tensor w = torch::randn({8, 3});
  const torch::Tensor x = torch::randn({512, 8}), y = torch::tanh(x.matmul(w));
  detail::Regressor r = detail::train_regressor(x, y, 30, 2);
  const torch::Tensor xt = torch::randn({128, 8});
  torch::NoGradGuard no_grad;
  const double err = (r->forward(xt) - torch::tanh(xt.matmul(w))).pow(2).mean().item<double>();
  EXPECT_LT(err, 0.1 * torch::tanh(xt.matmul(w)).var().item<double>());
}

}  // namespace
}  // namespace reenact::behavior
