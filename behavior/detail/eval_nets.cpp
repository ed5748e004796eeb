#include "behavior/detail/eval_nets.h"

#include <torch/nn/functional/loss.h>
#include <torch/nn/modules/activation.h>
#include <torch/optim/adam.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace reenact::behavior::detail {
namespace {

namespace F = torch::nn::functional;

// Adam (lr 1e-3), batches of 64 in a seeded shuffle; `loss` maps row indices to a scalar loss.
void fit(torch::nn::Module& net, int64_t n, int epochs, uint64_t seed,
         const std::function<torch::Tensor(const torch::Tensor& idx)>& loss) {
  torch::optim::Adam opt(net.parameters(), torch::optim::AdamOptions(1e-3));
  net.train();
  std::mt19937_64 rng(seed);
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  for (int e = 0; e < epochs; ++e) {
    std::shuffle(order.begin(), order.end(), rng);
    for (int64_t b = 0; b < n; b += 64) {
      const int64_t size = std::min<int64_t>(64, n - b);
      const torch::Tensor idx = torch::from_blob(order.data() + b, {size}, torch::kLong);
      const torch::Tensor l = loss(idx);
      opt.zero_grad();
      l.backward();
      opt.step();
    }
  }
  net.eval();
}

}  // namespace

RegressorImpl::RegressorImpl(int latent_dim, int pose_dim) {
  net_ = register_module("net", torch::nn::Sequential(torch::nn::Linear(latent_dim, 512), torch::nn::ReLU(),
                                                      torch::nn::Linear(512, 256), torch::nn::ReLU(),
                                                      torch::nn::Linear(256, pose_dim)));
}
torch::Tensor RegressorImpl::forward(const torch::Tensor& mu) { return net_->forward(mu); }

SequenceClassifierImpl::SequenceClassifierImpl(int pose_dim, int hidden, int classes, bool gru) : gru_(gru) {
  if (gru)
    gru_net_ = register_module("gru", torch::nn::GRU(torch::nn::GRUOptions(pose_dim, hidden).batch_first(true)));
  else
    lstm_ = register_module("lstm", torch::nn::LSTM(torch::nn::LSTMOptions(pose_dim, hidden).batch_first(true)));
  if (gru)
    head_ = register_module("head", torch::nn::Sequential(torch::nn::Linear(hidden, classes)));
  else
    head_ = register_module("head", torch::nn::Sequential(torch::nn::Linear(hidden, 128), torch::nn::ReLU(),
                                                          torch::nn::Linear(128, classes)));
}

torch::Tensor SequenceClassifierImpl::forward(const torch::Tensor& seq) {
  const torch::Tensor h = gru_ ? std::get<1>(gru_net_->forward(seq)).select(0, 0)
                               : std::get<0>(std::get<1>(lstm_->forward(seq))).select(0, 0);
  return head_->forward(h);
}

Regressor train_regressor(const torch::Tensor& mu, const torch::Tensor& target, int epochs, uint64_t seed) {
  torch::manual_seed(seed);
  Regressor r(static_cast<int>(mu.size(1)), static_cast<int>(target.size(1)));
  fit(*r, mu.size(0), epochs, seed, [&](const torch::Tensor& idx) {
    return F::mse_loss(r->forward(mu.index_select(0, idx)), target.index_select(0, idx));
  });
  return r;
}

SequenceClassifier train_action_classifier(const torch::Tensor& seqs, const torch::Tensor& labels, int classes,
                                           int hidden, int epochs, uint64_t seed) {
  torch::manual_seed(seed);
  SequenceClassifier c(static_cast<int>(seqs.size(2)), hidden, classes, false);
  fit(*c, seqs.size(0), epochs, seed, [&](const torch::Tensor& idx) {
    return F::cross_entropy(c->forward(seqs.index_select(0, idx)), labels.index_select(0, idx));
  });
  return c;
}

SequenceClassifier train_realism_classifier(const torch::Tensor& real, const torch::Tensor& fake, int hidden, int epochs,
                                            uint64_t seed) {
  torch::manual_seed(seed);
  SequenceClassifier c(static_cast<int>(real.size(2)), hidden, 1, true);
  const int64_t n = std::min(real.size(0), fake.size(0));
  fit(*c, n, epochs, seed, [&](const torch::Tensor& idx) {
    const torch::Tensor x = torch::cat({real.index_select(0, idx), fake.index_select(0, idx)});
    const torch::Tensor y = torch::cat({torch::ones({idx.size(0)}), torch::zeros({idx.size(0)})});
    return F::binary_cross_entropy_with_logits(c->forward(x).squeeze(1), y);
  });
  return c;
}

torch::Tensor batched(const torch::Tensor& x, const std::function<torch::Tensor(const torch::Tensor&)>& f, int64_t batch) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < x.size(0); i += batch) out.push_back(f(x.narrow(0, i, std::min(batch, x.size(0) - i))));
  return torch::cat(out);
}

}  // namespace reenact::behavior::detail
