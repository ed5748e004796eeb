// to_markdown / to_json of an EvaluationReport (behavior/evaluation.h).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>

#include "behavior/evaluation.h"

namespace reenact::behavior {
namespace {

std::string num(double v, int digits = 3) { return std::isnan(v) ? "n/a" : fmt::format("{:.{}f}", v, digits); }
nlohmann::json value(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

}  // namespace

std::string to_markdown(const EvaluationReport& r) {
  std::ostringstream s;
  s << "Model objective: " << r.objective << "; " << r.train_windows << " training / " << r.test_windows
    << " held-out windows; held-out KL " << num(r.kl_test, 1) << " nats\n\n";
  s << "Table 1 (held-out transfers; TDE, RE: L2 of the 51-d pose in z-scored units)\n\n|";
  for (int T : r.horizons) s << " RE@" << T << " | TDE@" << T << " |";
  s << " acc (real: " << num(r.accuracy_real) << ") | d_beta |\n|";
  for (size_t i = 0; i < r.horizons.size() * 2 + 2; ++i) s << "---|";
  s << "\n|";
  for (size_t i = 0; i < r.horizons.size(); ++i) s << " " << num(r.re[i], 2) << " | " << num(r.tde[i], 2) << " |";
  s << " " << num(r.accuracy) << " | " << num(r.d_beta.mean, 2) << " ± " << num(r.d_beta.std, 2) << " |\n\n";
  s << "Table 2 (diversity of " << r.sampler << " samples, metres)\n\n| ASD N=10 | FSD N=10 | ASD N=50 | FSD N=50 |\n"
    << "|---|---|---|---|\n| " << num(r.asd10) << " | " << num(r.fsd10) << " | " << num(r.asd50) << " | " << num(r.fsd50)
    << " |\n\n";
  s << "Table 3 (realism: mean 'real' probability of held-out generated sequences, 0.5 = indistinguishable)\n\n"
    << "| self-reconstruction | transfer | prior samples | flow samples |\n|---|---|---|---|\n| " << num(r.realism_self)
    << " | " << num(r.realism_transfer) << " | " << num(r.realism_prior) << " | " << num(r.realism_flow) << " |\n\n";
  s << "Table 4 (APD of 50 " << r.sampler << " samples, metres): " << num(r.apd50) << "\n\n";
  s << "Held-out posterior samples, log-likelihood per dimension (nats): flow " << num(r.flow_loglik_per_dim)
    << ", standard-normal prior " << num(r.prior_loglik_per_dim) << "\n";
  return s.str();
}

std::string to_json(const EvaluationReport& r) {
  nlohmann::json j;
  j["objective"] = r.objective;
  j["train_windows"] = r.train_windows;
  j["test_windows"] = r.test_windows;
  j["units"] = {{"tde", "z-scored L2 of the 51-d pose"}, {"re", "z-scored L2 of the 51-d pose"},
                {"asd_fsd_apd", "metres"}, {"d_beta", "latent L2"}};
  for (size_t i = 0; i < r.horizons.size(); ++i) {
    j["tde"][std::to_string(r.horizons[i])] = value(r.tde[i]);
    j["re"][std::to_string(r.horizons[i])] = value(r.re[i]);
  }
  j["accuracy"] = value(r.accuracy);
  j["accuracy_real"] = value(r.accuracy_real);
  j["actions"] = r.actions;
  j["d_beta"] = {{"mean", value(r.d_beta.mean)}, {"std", value(r.d_beta.std)}};
  j["kl_test"] = value(r.kl_test);
  j["sampler"] = r.sampler;
  j["asd"] = {{"10", value(r.asd10)}, {"50", value(r.asd50)}};
  j["fsd"] = {{"10", value(r.fsd10)}, {"50", value(r.fsd50)}};
  j["apd"] = value(r.apd50);
  j["realism"] = {{"self", value(r.realism_self)}, {"transfer", value(r.realism_transfer)},
                  {"prior", value(r.realism_prior)}, {"flow", value(r.realism_flow)}};
  j["flow_loglik_per_dim"] = value(r.flow_loglik_per_dim);
  j["prior_loglik_per_dim"] = value(r.prior_loglik_per_dim);
  return j.dump(2);
}

}  // namespace reenact::behavior
