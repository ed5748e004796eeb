#include "behavior/behavior_options.h"

#include <yaml-cpp/yaml.h>

#include <sstream>

#include "io/config_reader.h"
#include "io/core/error.h"

namespace reenact::behavior {
namespace {

[[noreturn]] void bad(const std::string& field, const std::string& value, const std::string& rule) {
  throw Error(ErrorCode::kConfig, field + " = " + value + ": " + rule);
}
template <typename T>
void require(bool ok, const std::string& field, T value, const std::string& rule) {
  if (!ok) {
    std::ostringstream v;
    v << value;
    bad(field, v.str(), rule);
  }
}

Objective parse_objective(const std::string& s, const std::string& where) {
  if (s == "full") return Objective::kFull;
  if (s == "no_posture") return Objective::kNoPosture;
  if (s == "cvae") return Objective::kCvae;
  if (s == "cae") return Objective::kCae;
  throw Error(ErrorCode::kConfig, where + ".objective = '" + s + "': must be full, no_posture, cvae or cae");
}

std::string list(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}
std::string list(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

}  // namespace

const char* to_string(Objective o) {
  switch (o) {
    case Objective::kFull: return "full";
    case Objective::kNoPosture: return "no_posture";
    case Objective::kCvae: return "cvae";
    case Objective::kCae: return "cae";
  }
  return "?";
}

void NetworkOptions::validate() const {
  require(pose_dim > 0 && pose_dim % 3 == 0, "network.pose_dim", pose_dim, "must be a positive multiple of 3");
  require(latent_dim >= 2 && latent_dim % 2 == 0, "network.latent_dim", latent_dim,
          "must be even and >= 2 (the flow splits it in halves)");
  require(seq_len >= 2, "network.seq_len", seq_len, "must be >= 2");
  require(!posture_hidden.empty(), "network.posture_hidden", list(posture_hidden), "must list at least one width");
  for (int w : posture_hidden) require(w > 0, "network.posture_hidden", list(posture_hidden), "widths must be > 0");
  require(posture_frame_embed > 0, "network.posture_frame_embed", posture_frame_embed, "must be > 0");
}

void ObjectiveOptions::validate() const {
  require(rec_weight > 0, "objective.rec_weight", rec_weight, "must be > 0");
  require(info_budget_nats >= 0, "objective.info_budget_nats", info_budget_nats, "must be >= 0");
  require(dual_lr >= 0, "objective.dual_lr", dual_lr, "must be >= 0");
  require(gamma_kl_init >= 0, "objective.gamma_kl_init", gamma_kl_init, "must be >= 0");
  require(kl_weight >= 0, "objective.kl_weight", kl_weight, "must be >= 0");
  require(gamma_c >= 0, "objective.gamma_c", gamma_c, "must be >= 0");
  for (double c : posture_clamps) require(c > 0, "objective.posture_clamps", list(posture_clamps), "must be > 0");
  require(posture_steps >= 0, "objective.posture_steps", posture_steps, "must be >= 0");
  require(posture_lr > 0, "objective.posture_lr", posture_lr, "must be > 0");
  if (disentangle())
    require(posture_steps > 0 && !posture_clamps.empty(), "objective.posture_steps", posture_steps,
            "the full model needs ψ steps and at least one clamp");
}

void TrainingOptions::validate() const {
  require(epochs >= 1, "training.epochs", epochs, "must be >= 1");
  require(batch >= 1, "training.batch", batch, "must be >= 1");
  require(lr > 0, "training.lr", lr, "must be > 0");
  require(lr_decay > 0 && lr_decay <= 1, "training.lr_decay", lr_decay, "must be in (0, 1]");
  for (int e : lr_decay_epochs) require(e >= 0, "training.lr_decay_epochs", list(lr_decay_epochs), "must be >= 0");
  require(freeze_last_epochs >= 0 && freeze_last_epochs < epochs, "training.freeze_last_epochs", freeze_last_epochs,
          "must be >= 0 and < training.epochs");
}

void FlowOptions::validate() const {
  require(blocks >= 1, "flow.blocks", blocks, "must be >= 1");
  require(hidden >= 1, "flow.hidden", hidden, "must be >= 1");
  require(hidden_layers >= 1, "flow.hidden_layers", hidden_layers, "must be >= 1");
  require(epochs >= 1, "flow.epochs", epochs, "must be >= 1");
  require(batch >= 2, "flow.batch", batch, "must be >= 2 (ActNorm initialises from a batch)");
  require(lr > 0, "flow.lr", lr, "must be > 0");
  require(beta1 >= 0 && beta1 < 1, "flow.beta1", beta1, "must be in [0, 1)");
  require(beta2 >= 0 && beta2 < 1, "flow.beta2", beta2, "must be in [0, 1)");
}

void BehaviorOptions::validate() const {
  network.validate();
  objective.validate();
  training.validate();
  flow.validate();
}

BehaviorOptions parse_behavior_options(const std::string& yaml_text, const std::string& where) {
  const YAML::Node root = io::load_yaml_text(yaml_text, where);
  BehaviorOptions o;
  io::ConfigReader in(root, where);
  if (const YAML::Node n = in.child("network")) {
    io::ConfigReader c(n, where + ":network");
    c.read("pose_dim", o.network.pose_dim);
    c.read("latent_dim", o.network.latent_dim);
    c.read("seq_len", o.network.seq_len);
    c.read("posture_hidden", o.network.posture_hidden);
    c.read("posture_frame_embed", o.network.posture_frame_embed);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("objective")) {
    io::ConfigReader c(n, where + ":objective");
    std::string objective = to_string(o.objective.objective);
    c.read("objective", objective);
    o.objective.objective = parse_objective(objective, where + ":objective");
    c.read("rec_weight", o.objective.rec_weight);
    c.read("info_budget_nats", o.objective.info_budget_nats);
    c.read("dual_lr", o.objective.dual_lr);
    c.read("gamma_kl_init", o.objective.gamma_kl_init);
    c.read("kl_weight", o.objective.kl_weight);
    c.read("gamma_c", o.objective.gamma_c);
    c.read("posture_clamps", o.objective.posture_clamps);
    c.read("posture_steps", o.objective.posture_steps);
    c.read("posture_lr", o.objective.posture_lr);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("training")) {
    io::ConfigReader c(n, where + ":training");
    c.read("epochs", o.training.epochs);
    c.read("batch", o.training.batch);
    c.read("lr", o.training.lr);
    c.read("lr_decay_epochs", o.training.lr_decay_epochs);
    c.read("lr_decay", o.training.lr_decay);
    c.read("freeze_last_epochs", o.training.freeze_last_epochs);
    c.read("seed", o.training.seed);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("flow")) {
    io::ConfigReader c(n, where + ":flow");
    c.read("blocks", o.flow.blocks);
    c.read("hidden", o.flow.hidden);
    c.read("hidden_layers", o.flow.hidden_layers);
    c.read("epochs", o.flow.epochs);
    c.read("batch", o.flow.batch);
    c.read("lr", o.flow.lr);
    c.read("beta1", o.flow.beta1);
    c.read("beta2", o.flow.beta2);
    c.read("seed", o.flow.seed);
    c.reject_unknown();
  }
  in.reject_unknown();
  try {
    o.validate();
  } catch (const Error& e) {
    throw Error(ErrorCode::kConfig, where + ": " + e.what());
  }
  return o;
}

BehaviorOptions read_behavior_options(const std::string& yaml_path) {
  const YAML::Node root = io::load_yaml_file(yaml_path);  // names the file on a syntax error
  return parse_behavior_options(YAML::Dump(root), yaml_path);
}

std::string to_yaml(const BehaviorOptions& o) {
  std::ostringstream y;
  y.precision(17);
  const NetworkOptions& n = o.network;
  y << "network:\n  pose_dim: " << n.pose_dim << "\n  latent_dim: " << n.latent_dim << "\n  seq_len: " << n.seq_len
    << "\n  posture_hidden: " << list(n.posture_hidden) << "\n  posture_frame_embed: " << n.posture_frame_embed << "\n";
  const ObjectiveOptions& b = o.objective;
  y << "objective:\n  objective: " << to_string(b.objective) << "\n  rec_weight: " << b.rec_weight
    << "\n  info_budget_nats: " << b.info_budget_nats << "\n  dual_lr: " << b.dual_lr
    << "\n  gamma_kl_init: " << b.gamma_kl_init << "\n  kl_weight: " << b.kl_weight << "\n  gamma_c: " << b.gamma_c
    << "\n  posture_clamps: " << list(b.posture_clamps) << "\n  posture_steps: " << b.posture_steps
    << "\n  posture_lr: " << b.posture_lr << "\n";
  const TrainingOptions& t = o.training;
  y << "training:\n  epochs: " << t.epochs << "\n  batch: " << t.batch << "\n  lr: " << t.lr
    << "\n  lr_decay_epochs: " << list(t.lr_decay_epochs) << "\n  lr_decay: " << t.lr_decay
    << "\n  freeze_last_epochs: " << t.freeze_last_epochs << "\n  seed: " << t.seed << "\n";
  const FlowOptions& f = o.flow;
  y << "flow:\n  blocks: " << f.blocks << "\n  hidden: " << f.hidden << "\n  hidden_layers: " << f.hidden_layers
    << "\n  epochs: " << f.epochs << "\n  batch: " << f.batch << "\n  lr: " << f.lr << "\n  beta1: " << f.beta1
    << "\n  beta2: " << f.beta2 << "\n  seed: " << f.seed << "\n";
  return y.str();
}

}  // namespace reenact::behavior
