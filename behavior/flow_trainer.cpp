// train_flow (behavior/trainer.h): Eq. 6 on posterior samples of the frozen encoder.
#include <spdlog/spdlog.h>
#include <torch/optim/adam.h>

#include <chrono>
#include <numeric>
#include <random>

#include "behavior/detail/training_state.h"
#include "behavior/trainer.h"
#include "io/core/error.h"

namespace reenact::behavior {
namespace {

// μ and log σ of every window: [N, D] each.
std::pair<torch::Tensor, torch::Tensor> posteriors(BehaviorModel& m, const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  m.net->eval();
  std::vector<torch::Tensor> mus, logstds;
  for (int64_t i = 0; i < x.size(0); i += 256) {
    const torch::Tensor b = x.narrow(0, i, std::min<int64_t>(256, x.size(0) - i));
    auto [mu, logstd] = m.net->encode(b.narrow(1, 0, m.seq_len()));
    mus.push_back(mu);
    logstds.push_back(logstd);
  }
  return {torch::cat(mus), torch::cat(logstds)};
}

}  // namespace

void train_flow(BehaviorModel& m, const io::MotionDataset& data, const TrainerSettings& settings,
                const TrainerCallbacks& callbacks, std::vector<EpochRecord>* history_out) {
  if (!m.options.objective.variational())
    throw Error(ErrorCode::kConfig, "objective.objective = cae: a deterministic autoencoder has no posterior to fit a flow to");
  if (data.train_windows() < 2) throw Error(ErrorCode::kInput, "the dataset needs at least 2 training windows for the flow");
  const FlowOptions& f = m.options.flow;
  const int D = m.latent_dim();
  auto [mu, logstd] = posteriors(m, m.normalize(dataset_windows(data, false)));
  auto [test_mu, test_logstd] = data.test_windows() > 0 ? posteriors(m, m.normalize(dataset_windows(data, true)))
                                                        : std::make_pair(mu, logstd);
  torch::manual_seed(f.seed);
  m.flow = Flow(D, f);
  torch::optim::Adam opt(m.flow->parameters(), torch::optim::AdamOptions(f.lr).betas({f.beta1, f.beta2}));
  std::vector<EpochRecord> history;
  if (settings.resume) {
    detail::TrainingState state{"flow", &m, {{"optim_flow", &opt}}, &history};
    detail::load_training_state(settings.checkpoint, state);
    spdlog::info("resuming flow '{}' after epoch {} of {}", settings.checkpoint, history.size(), f.epochs);
  }
  torch::manual_seed(f.seed * 31ULL + 17);
  const torch::Tensor test_z = test_mu + torch::exp(test_logstd) * torch::randn_like(test_mu);  // fixed held-out draw
  const int64_t n = mu.size(0);
  // The last batch is dropped when it would be tiny: ActNorm must not initialise from 1 sample.
  const int64_t batches = std::max<int64_t>(1, n / f.batch);
  int run_epochs = 0;
  for (int epoch0 = static_cast<int>(history.size()); epoch0 < f.epochs; ++epoch0) {
    if (settings.stop_after > 0 && run_epochs++ >= settings.stop_after) break;
    const auto t0 = std::chrono::steady_clock::now();
    torch::manual_seed(f.seed * 1000003ULL + epoch0);
    const torch::Tensor z = mu + torch::exp(logstd) * torch::randn_like(mu);
    std::vector<int64_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng(f.seed * 7919ULL + epoch0);
    std::shuffle(order.begin(), order.end(), rng);
    m.flow->train();
    EpochRecord r;
    r.epoch = epoch0 + 1;
    r.lr = f.lr;
    for (int64_t b = 0; b < batches; ++b) {
      const int64_t size = b == batches - 1 ? n - b * f.batch : f.batch;
      const torch::Tensor idx = torch::from_blob(order.data() + b * f.batch, {size}, torch::kLong);
      const torch::Tensor loss = flow_loss(m.flow, z.index_select(0, idx));
      opt.zero_grad();
      loss.backward();
      opt.step();
      r.loss += loss.item<double>() / D / batches;
      if (callbacks.progress) callbacks.progress(epoch0 * batches + b + 1, f.epochs * batches);
    }
    m.flow->eval();
    {
      torch::NoGradGuard no_grad;
      r.test_loglik = m.flow->log_prob(test_z).mean().item<double>() / D;
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    history.push_back(r);
    spdlog::debug("flow epoch {}: loss/dim {:.4f}, held-out log p(z)/dim {:.4f}", r.epoch, r.loss, r.test_loglik);
    if (!settings.checkpoint.empty()) {
      detail::TrainingState state{"flow", &m, {{"optim_flow", &opt}}, &history};
      detail::save_training_state(settings.checkpoint, state);
    }
    if (callbacks.epoch_end) callbacks.epoch_end(history, m);
  }
  m.eval();
  if (history_out) *history_out = history;
}

}  // namespace reenact::behavior
