#include "behavior/evaluation.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>
#include <random>

#include "behavior/detail/eval_nets.h"
#include "behavior/trainer.h"
#include "io/core/error.h"

namespace reenact::behavior {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// For each window, a partner window of another action (another clip if every window shares one action).
std::vector<int64_t> partners(const std::vector<int32_t>& action, const std::vector<int32_t>& clip, std::mt19937_64& rng) {
  const int64_t n = static_cast<int64_t>(action.size());
  std::uniform_int_distribution<int64_t> pick(0, n - 1);
  std::vector<int64_t> out(n);
  for (int64_t i = 0; i < n; ++i) {
    int64_t j = pick(rng);
    for (int tries = 0; tries < 1000 && (action[j] == action[i] || (tries > 500 && clip[j] == clip[i])); ++tries)
      j = pick(rng);
    if (action[j] == action[i])  // one action only: settle for another clip
      for (int tries = 0; tries < 1000 && clip[j] == clip[i]; ++tries) j = pick(rng);
    out[i] = j;
  }
  return out;
}

torch::Tensor index(const std::vector<int64_t>& v) {
  return torch::from_blob(const_cast<int64_t*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kLong).clone();
}
torch::Tensor labels(const std::vector<int32_t>& v) {
  return torch::from_blob(const_cast<int32_t*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kInt).to(torch::kLong);
}

struct Codes {
  torch::Tensor mu, logstd;
};

Codes encode_all(BehaviorModel& m, const torch::Tensor& x) {
  const torch::Tensor both = detail::batched(x, [&](const torch::Tensor& b) {  // one encoder pass for μ and log σ
    auto [mu, logstd] = m.net->encode(b.narrow(1, 0, m.seq_len()));
    return torch::cat({mu, logstd}, 1);
  });
  const int64_t d = m.latent_dim();
  return {both.narrow(1, 0, d), both.narrow(1, d, d)};
}

// Decodes z [N, D] from start postures [N, P] -> [N, L, P].
torch::Tensor decode_all(BehaviorModel& m, const torch::Tensor& z, const torch::Tensor& start) {
  const torch::Tensor zs = torch::cat({z, start}, 1);
  const int64_t d = z.size(1);
  return detail::batched(zs, [&](const torch::Tensor& b) {
    return m.net->decode(b.narrow(1, 0, d), b.narrow(1, d, b.size(1) - d), m.seq_len());
  });
}

torch::Tensor prior_codes(BehaviorModel& m, int64_t n, bool flow) {
  torch::NoGradGuard no_grad;
  const torch::Tensor u = torch::randn({n, m.latent_dim()});
  return flow ? detail::batched(u, [&](const torch::Tensor& b) { return m.flow->inverse(b); }) : u;
}

double mean_norm(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).norm(2, -1).mean().item<double>(); }

// The four kinds of generated sequences of Table 3 from windows x (starts x[:, 0]).
std::vector<torch::Tensor> generated_kinds(BehaviorModel& m, const torch::Tensor& x, const Codes& c,
                                           const std::vector<int64_t>& partner) {
  const torch::Tensor start = x.select(1, 0);
  std::vector<torch::Tensor> kinds;
  kinds.push_back(decode_all(m, c.mu, start));
  kinds.push_back(decode_all(m, c.mu, start.index_select(0, index(partner))));
  kinds.push_back(decode_all(m, prior_codes(m, x.size(0), false), start));
  kinds.push_back(m.has_flow() ? decode_all(m, prior_codes(m, x.size(0), true), start) : torch::Tensor());
  return kinds;
}

void diversity(BehaviorModel& m, const torch::Tensor& test, const EvaluationOptions& o, EvaluationReport& r) {
  const int64_t starts = std::min<int64_t>(o.sample_starts, test.size(0));
  const int L = m.seq_len(), P = m.pose_dim();
  double asd10 = 0, fsd10 = 0, asd50 = 0, fsd50 = 0, apd = 0;
  for (int64_t s = 0; s < starts; ++s) {
    const int64_t w = s * test.size(0) / starts;
    const torch::Tensor start = test.select(1, 0).narrow(0, w, 1).expand({50, P});
    const torch::Tensor samples = m.denormalize(decode_all(m, prior_codes(m, 50, m.has_flow()), start)).contiguous();
    const std::vector<float> v(samples.data_ptr<float>(), samples.data_ptr<float>() + samples.numel());
    const std::vector<float> first10(v.begin(), v.begin() + 10 * L * P);
    auto [a10, f10] = average_and_final_self_distance(first10, 10, L, P);
    auto [a50, f50] = average_and_final_self_distance(v, 50, L, P);
    asd10 += a10 / starts, fsd10 += f10 / starts, asd50 += a50 / starts, fsd50 += f50 / starts;
    apd += average_pairwise_distance(v, 50, L, P) / starts;
  }
  r.asd10 = asd10, r.fsd10 = fsd10, r.asd50 = asd50, r.fsd50 = fsd50, r.apd50 = apd;
  r.sampler = m.has_flow() ? "flow" : "prior";
}

}  // namespace

void EvaluationOptions::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw Error(ErrorCode::kConfig, "evaluation: " + what);
  };
  need(regressor_epochs >= 1 && classifier_epochs >= 1 && realism_epochs >= 1, "epochs must be >= 1");
  need(classifier_hidden >= 1 && realism_hidden >= 1, "hidden sizes must be >= 1");
  need(sample_starts >= 1, "sample_starts must be >= 1");
}

EvaluationReport evaluate_behavior(BehaviorModel& m, const io::MotionDataset& data, const EvaluationOptions& o,
                                   const EvaluationProgress& progress) {
  o.validate();
  if (data.test_windows() < 2 || data.train_windows() < 2)
    throw Error(ErrorCode::kInput, "evaluation needs a dataset with at least 2 training and 2 held-out windows");
  if (data.window != m.seq_len() + 1)
    throw Error(ErrorCode::kInput, "the dataset's windows have " + std::to_string(data.window) + " frames; the model needs " +
                                       std::to_string(m.seq_len() + 1));
  const int L = m.seq_len();
  const int stages = 6;
  auto step = [&](const std::string& stage, int k) {
    if (progress) progress(stage, k, stages);
    spdlog::debug("evaluation: {}", stage);
  };
  m.eval();
  torch::manual_seed(o.seed);
  std::mt19937_64 rng(o.seed);
  EvaluationReport r;
  r.objective = to_string(m.options.objective.objective);
  r.train_windows = data.train_windows(), r.test_windows = data.test_windows();
  r.horizons = {1, 10, 20, 30, 40, 50};
  const torch::Tensor train = m.normalize(dataset_windows(data, false));
  const torch::Tensor test = m.normalize(dataset_windows(data, true));
  step("encode", 0);
  const Codes ctr = encode_all(m, train), cte = encode_all(m, test);
  r.kl_test = m.options.objective.variational() ? kl_standard_normal(cte.mu, cte.logstd).mean().item<double>() : kNaN;

  // Table 1: transfer to unrelated target postures.
  step("transfer", 1);
  const std::vector<int64_t> partner_te = partners(data.test_action, data.test_clip, rng);
  const torch::Tensor target = test.select(1, 0).index_select(0, index(partner_te));
  const torch::Tensor reenacted = torch::cat({target.unsqueeze(1), decode_all(m, cte.mu, target)}, 1);  // [N, L+1, P]
  for (int T : r.horizons) r.tde.push_back(mean_norm(reenacted.select(1, T), test.select(1, T)));
  const torch::Tensor mu_r = encode_all(m, reenacted).mu;
  const torch::Tensor d = (cte.mu - mu_r).norm(2, 1);
  r.d_beta = {d.mean().item<double>(), d.std().item<double>()};

  step("regressors (RE)", 2);
  for (int T : r.horizons) {
    detail::Regressor reg = detail::train_regressor(ctr.mu, train.select(1, T), o.regressor_epochs, o.seed + T);
    r.re.push_back(mean_norm(detail::batched(cte.mu, [&](const torch::Tensor& b) { return reg->forward(b); }),
                             test.select(1, T)));
  }

  step("action classifier", 3);
  r.actions = static_cast<int>(data.actions.size());
  detail::SequenceClassifier clf = detail::train_action_classifier(
      train.narrow(1, 1, L), labels(data.train_action), r.actions, o.classifier_hidden, o.classifier_epochs, o.seed);
  const torch::Tensor truth = labels(data.test_action);
  auto accuracy = [&](const torch::Tensor& seqs) {
    const torch::Tensor logits = detail::batched(seqs, [&](const torch::Tensor& b) { return clf->forward(b); });
    return logits.argmax(1).eq(truth).to(torch::kFloat64).mean().item<double>();
  };
  r.accuracy_real = accuracy(test.narrow(1, 1, L));
  r.accuracy = accuracy(reenacted.narrow(1, 1, L));

  // Table 3: one realism classifier per kind, trained on training-split sequences, scored on held-out ones.
  step("realism classifiers", 4);
  const std::vector<int64_t> partner_tr = partners(data.train_action, data.train_clip, rng);
  const std::vector<torch::Tensor> gen_tr = generated_kinds(m, train, ctr, partner_tr);
  const std::vector<torch::Tensor> gen_te = generated_kinds(m, test, cte, partner_te);
  double* realism[] = {&r.realism_self, &r.realism_transfer, &r.realism_prior, &r.realism_flow};
  for (int k = 0; k < 4; ++k) {
    if (!gen_tr[k].defined()) {
      *realism[k] = kNaN;
      continue;
    }
    detail::SequenceClassifier c =
        detail::train_realism_classifier(train.narrow(1, 1, L), gen_tr[k], o.realism_hidden, o.realism_epochs, o.seed + k);
    *realism[k] = torch::sigmoid(detail::batched(gen_te[k], [&](const torch::Tensor& b) { return c->forward(b); }))
                      .mean()
                      .item<double>();
  }

  step("samples (ASD, FSD, APD)", 5);
  diversity(m, test, o, r);
  r.flow_loglik_per_dim = r.prior_loglik_per_dim = kNaN;
  if (m.options.objective.variational()) {
    torch::NoGradGuard no_grad;
    const torch::Tensor z = cte.mu + torch::exp(cte.logstd) * torch::randn_like(cte.mu);
    const int D = m.latent_dim();
    r.prior_loglik_per_dim = (-0.5 * (z * z).sum(1) - 0.5 * D * std::log(2 * M_PI)).mean().item<double>() / D;
    if (m.has_flow()) r.flow_loglik_per_dim = m.flow->log_prob(z).mean().item<double>() / D;
  }
  step("done", 6);
  return r;
}

double average_pairwise_distance(const std::vector<float>& samples, int n, int frames, int dims) {
  if (n < 2) return 0.0;
  const torch::Tensor s = torch::from_blob(const_cast<float*>(samples.data()), {n, frames * dims}).to(torch::kFloat64);
  const torch::Tensor dist = torch::cdist(s, s);
  return dist.sum().item<double>() / (static_cast<double>(n) * (n - 1));
}

std::pair<double, double> average_and_final_self_distance(const std::vector<float>& samples, int n, int frames, int dims) {
  if (n < 2) return {0.0, 0.0};
  const torch::Tensor s = torch::from_blob(const_cast<float*>(samples.data()), {n, frames, dims}).to(torch::kFloat64);
  // per[i][j] = mean over frames of the per-frame distance; fin[i][j] = distance at the last frame.
  const torch::Tensor diff = s.unsqueeze(1) - s.unsqueeze(0);  // [n, n, frames, dims]
  const torch::Tensor per_frame = diff.norm(2, -1);            // [n, n, frames]
  const torch::Tensor eye = torch::eye(n, torch::kFloat64) * 1e30;
  const double asd = (per_frame.mean(-1) + eye).amin(1).mean().item<double>();
  const double fsd = (per_frame.select(2, frames - 1) + eye).amin(1).mean().item<double>();
  return {asd, fsd};
}

}  // namespace reenact::behavior
