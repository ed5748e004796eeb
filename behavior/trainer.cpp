#include "behavior/trainer.h"

#include <spdlog/spdlog.h>
#include <torch/nn/functional/loss.h>
#include <torch/optim/adam.h>
#include <torch/serialize.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>

#include "behavior/detail/train_step.h"
#include "behavior/detail/training_state.h"
#include "io/core/error.h"

namespace reenact::behavior {
namespace {

namespace F = torch::nn::functional;

double lr_at(const TrainingOptions& t, int epoch0) {
  double lr = t.lr;
  for (int d : t.lr_decay_epochs)
    if (epoch0 >= d) lr *= t.lr_decay;
  return lr;
}

// Held-out reconstruction MSE and KL with z = μ, batches of 256.
std::pair<double, double> evaluate(BehaviorModel& m, const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  m.net->eval();
  const int T = m.seq_len();
  double rec = 0, kl = 0;
  for (int64_t i = 0; i < x.size(0); i += 256) {
    const torch::Tensor b = x.narrow(0, i, std::min<int64_t>(256, x.size(0) - i));
    auto [mu, logstd] = m.net->encode(b.narrow(1, 0, T));
    const torch::Tensor xhat = m.net->decode(mu, b.select(1, 0), T);
    rec += F::mse_loss(xhat, b.narrow(1, 1, T), F::MSELossFuncOptions(torch::kSum)).item<double>() / (T * b.size(2));
    if (m.options.objective.variational()) kl += kl_standard_normal(mu, logstd).sum().item<double>();
  }
  m.net->train();
  return {rec / x.size(0), kl / x.size(0)};
}

}  // namespace

namespace detail {

std::array<double, 4> train_step(BehaviorModel& m, Optimizers& opt, const torch::Tensor& x_all, bool frozen,
                                 const DataParallel& parallel) {
  const ObjectiveOptions& o = m.options.objective;
  const int T = m.seq_len();
  const int64_t B_all = x_all.size(0);
  const auto [lo, hi] = parallel.slice(B_all);
  const int64_t B = hi - lo;
  // This process's share of every batch mean: its gradients and numbers sum to the batch's.
  const double share = static_cast<double>(B) / static_cast<double>(B_all);
  const bool empty = B == 0;  // more processes than rows in this (last) batch
  const torch::Tensor x = x_all.narrow(0, lo, B);
  const torch::Tensor encoded = x.narrow(1, 0, T);
  // Random draws for the whole batch, in the order one process makes them, then this slice.
  auto frames = [&] { return torch::randint(0, T, {B_all}, torch::kLong).narrow(0, lo, B); };
  auto rows = torch::arange(B);
  torch::Tensor mu, logstd;
  if (!empty) {
    std::optional<torch::NoGradGuard> no_grad;
    if (frozen) no_grad.emplace();
    std::tie(mu, logstd) = m.net->encode(encoded);
  }
  double psi_mse = 0;
  if (o.disentangle()) {
    for (int s = 0; s < o.posture_steps; ++s) {
      const torch::Tensor t = frames();
      opt.psi.zero_grad();
      double l_value = 0;
      if (!empty) {
        const torch::Tensor l = F::mse_loss(m.posture->forward(mu.detach(), t), encoded.index({rows, t}));
        (l * share).backward();
        l_value = l.item<double>() * share;
      }
      parallel.sync_gradients(m.posture->parameters());
      opt.psi.step();
      psi_mse += l_value / o.posture_steps;
    }
  }
  std::array<double, 4> out = {0.0, 0.0, 0.0, psi_mse};
  if (!frozen) {
    const torch::Tensor eps = o.variational() ? torch::randn({B_all, m.latent_dim()}).narrow(0, lo, B) : torch::Tensor();
    const torch::Tensor t_psi = o.disentangle() ? frames() : torch::Tensor();
    opt.vae.zero_grad();
    if (!empty) {
      const torch::Tensor z = o.variational() ? mu + torch::exp(logstd) * eps : mu;
      const torch::Tensor xhat = m.net->decode(z, x.select(1, 0), T);
      const torch::Tensor rec = F::mse_loss(xhat, x.narrow(1, 1, T));
      torch::Tensor loss = o.rec_weight * rec;
      torch::Tensor kl = torch::zeros({});
      if (o.variational()) {
        kl = kl_standard_normal(mu, logstd).mean();
        loss = loss + (o.objective == Objective::kCvae ? o.kl_weight : m.gamma_kl) * kl;
      }
      if (o.disentangle()) {
        // −γ_C Σ min(L_ψ, c): the encoder is pushed to make ψ fail, until ψ's error reaches c. The
        // clamp is decided on the whole batch's L_ψ (summed over processes): Σ_c min(L, c) has the
        // gradient (number of c above L) · dL, and that value.
        const torch::Tensor l_psi = F::mse_loss(m.posture->forward(mu, t_psi), encoded.index({rows, t_psi}));
        double whole = l_psi.item<double>();
        if (parallel.world > 1) {
          std::vector<torch::Tensor> v = {torch::tensor({whole * share}, torch::kFloat64)};
          parallel.allreduce_sum(v);
          whole = v[0].item<double>();
        }
        double active = 0, value = 0;
        for (double c : o.posture_clamps) active += whole < c ? 1.0 : 0.0, value += std::min(whole, c);
        loss = loss - o.gamma_c * (active * l_psi + (value - active * whole));
      }
      (loss * share).backward();
      out = {loss.item<double>() * share, rec.item<double>() * share, kl.item<double>() * share, psi_mse};
    } else if (o.disentangle() && parallel.world > 1) {
      std::vector<torch::Tensor> v = {torch::zeros({1}, torch::kFloat64)};  // the others' L_ψ sum, in step
      parallel.allreduce_sum(v);
    }
    parallel.sync_gradients(m.net->parameters());
    opt.vae.step();
    m.posture->zero_grad();  // ψ's gradients from the VAE loss are never applied
  }
  if (parallel.world > 1) {
    std::vector<torch::Tensor> numbers = {torch::tensor({out[0], out[1], out[2], out[3]}, torch::kFloat64)};
    parallel.allreduce_sum(numbers);
    for (int k = 0; k < 4; ++k) out[k] = numbers[0][k].item<double>();
  }
  if (!frozen && o.budget()) m.gamma_kl = dual_step(m.gamma_kl, out[2], o.info_budget_nats, o.dual_lr);
  return out;
}

}  // namespace detail

namespace {

void set_lr(torch::optim::Adam& opt, double lr) {
  for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

}  // namespace

torch::Tensor dataset_windows(const io::MotionDataset& data, bool test) {
  const std::vector<float>& w = test ? data.test : data.train;
  const int64_t n = test ? data.test_windows() : data.train_windows();
  if (n == 0) return torch::zeros({0, data.window, 51});
  return torch::from_blob(const_cast<float*>(w.data()), {n, data.window, 51}, torch::kFloat32).clone();
}

BehaviorModel train_behavior(const BehaviorOptions& options, const io::MotionDataset& data, const TrainerSettings& settings,
                             const TrainerCallbacks& callbacks, std::vector<EpochRecord>* history_out) {
  options.validate();
  if (data.window != options.network.seq_len + 1)
    throw Error(ErrorCode::kConfig, "network.seq_len = " + std::to_string(options.network.seq_len) +
                                        ": the dataset's windows have " + std::to_string(data.window) +
                                        " frames, seq_len must be one less");
  if (data.train_windows() == 0) throw Error(ErrorCode::kInput, "the dataset has no training windows");
  torch::manual_seed(options.training.seed);  // the initial weights are part of "same seed, same model"
  BehaviorModel m = BehaviorModel::create(options, detail::dataset_canonical_options(data), data.fps, data.mean, data.std,
                                          data.config_text);
  const TrainingOptions& t = options.training;
  detail::Optimizers opt{torch::optim::Adam(m.net->parameters(), torch::optim::AdamOptions(t.lr)),
                 torch::optim::Adam(m.posture->parameters(), torch::optim::AdamOptions(options.objective.posture_lr))};
  std::vector<EpochRecord> history;
  if (settings.resume) {
    detail::TrainingState state{"behavior", &m, {{"optim_vae", &opt.vae}, {"optim_psi", &opt.psi}}, &history};
    detail::load_training_state(settings.checkpoint, state);
    spdlog::info("resuming '{}' after epoch {} of {}", settings.checkpoint, history.size(), t.epochs);
  }
  const torch::Tensor train = m.normalize(dataset_windows(data, false));
  const torch::Tensor test = m.normalize(dataset_windows(data, true));
  const int64_t n = train.size(0);
  const int64_t batches = (n + t.batch - 1) / t.batch;
  m.net->train();
  m.posture->train();
  int run_epochs = 0;
  for (int epoch0 = static_cast<int>(history.size()); epoch0 < t.epochs; ++epoch0) {
    if (settings.stop_after > 0 && run_epochs++ >= settings.stop_after) break;
    const auto t0 = std::chrono::steady_clock::now();
    torch::manual_seed(t.seed * 1000003ULL + epoch0);
    std::vector<int64_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng(t.seed * 7919ULL + epoch0);
    std::shuffle(order.begin(), order.end(), rng);
    const double lr = lr_at(t, epoch0);
    set_lr(opt.vae, lr);
    const bool frozen = epoch0 >= t.epochs - t.freeze_last_epochs;
    EpochRecord r;
    r.epoch = epoch0 + 1;
    r.lr = lr;
    for (int64_t b = 0; b < batches; ++b) {
      const int64_t size = std::min<int64_t>(t.batch, n - b * t.batch);
      const torch::Tensor idx = torch::from_blob(order.data() + b * t.batch, {size}, torch::kLong);
      const auto s = detail::train_step(m, opt, train.index_select(0, idx), frozen, settings.parallel);
      r.loss += s[0] / batches, r.rec += s[1] / batches, r.kl += s[2] / batches, r.posture += s[3] / batches;
      if (callbacks.progress) callbacks.progress(epoch0 * batches + b + 1, t.epochs * batches);
    }
    std::tie(r.test_rec, r.test_kl) = evaluate(m, test.size(0) > 0 ? test : train);
    r.gamma_kl = m.gamma_kl;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    history.push_back(r);
    m.epochs_trained = r.epoch;
    spdlog::debug("epoch {}: loss {:.4f} rec {:.4f} kl {:.1f} γ_KL {:.4f} ψ {:.3f} test rec {:.4f} ({:.1f} s)", r.epoch,
                  r.loss, r.rec, r.kl, r.gamma_kl, r.posture, r.test_rec, r.seconds);
    if (!settings.checkpoint.empty() && settings.parallel.is_main()) {
      detail::TrainingState state{"behavior", &m, {{"optim_vae", &opt.vae}, {"optim_psi", &opt.psi}}, &history};
      detail::save_training_state(settings.checkpoint, state);
    }
    if (callbacks.epoch_end) callbacks.epoch_end(history, m);
  }
  m.eval();
  if (history_out) *history_out = history;
  return m;
}

std::string csv_header(bool flow) {
  return flow ? "epoch,lr,loss,test_loglik_per_dim,seconds" : "epoch,lr,loss,rec,kl,gamma_kl,posture,test_rec,test_kl,seconds";
}

std::string csv_row(const EpochRecord& r, bool flow) {
  std::ostringstream s;
  s.precision(8);
  if (flow)
    s << r.epoch << ',' << r.lr << ',' << r.loss << ',' << r.test_loglik << ',' << r.seconds;
  else
    s << r.epoch << ',' << r.lr << ',' << r.loss << ',' << r.rec << ',' << r.kl << ',' << r.gamma_kl << ','
      << r.posture << ',' << r.test_rec << ',' << r.test_kl << ',' << r.seconds;
  return s.str();
}

}  // namespace reenact::behavior
