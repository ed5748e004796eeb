#include "appearance/appearance_options.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>

#include "io/config_reader.h"
#include "io/core/error.h"

namespace reenact::appearance {
namespace {

template <typename T>
void require(bool ok, const std::string& field, const T& value, const std::string& rule) {
  if (ok) return;
  std::ostringstream v;
  v << value;
  throw Error(ErrorCode::kConfig, field + " = " + v.str() + ": " + rule);
}

bool power_of_two(int v) { return v > 0 && (v & (v - 1)) == 0; }

PerceptualNet parse_perceptual(const std::string& s, const std::string& where) {
  if (s == "none") return PerceptualNet::kNone;
  if (s == "blazepose") return PerceptualNet::kBlazePose;
  if (s == "random_conv") return PerceptualNet::kRandomConv;
  throw Error(ErrorCode::kConfig, where + ".perceptual = '" + s + "': must be none, blazepose or random_conv");
}

}  // namespace

const char* to_string(PerceptualNet n) {
  switch (n) {
    case PerceptualNet::kNone: return "none";
    case PerceptualNet::kBlazePose: return "blazepose";
    case PerceptualNet::kRandomConv: return "random_conv";
  }
  return "?";
}

void StickmanOptions::validate() const {
  require(channels == 3 || channels == 4, "stickman.channels", channels, "must be 3 (official) or 4 (head apart)");
  require(line_width_px > 0 && line_width_px <= 32, "stickman.line_width_px", line_width_px, "must be in (0, 32]");
}

int NetworkOptions::shape_channels(const StickmanOptions& stickman) const {
  return stickman.channels + (warp_appearance ? 4 : 0);  // + appearance/part_warp.h kPartWarpChannels
}

int NetworkOptions::scales() const {
  int n = 1;
  for (int r = resolution; r > min_resolution; r /= 2) ++n;
  return n;
}

void NetworkOptions::validate() const {
  require(power_of_two(resolution) && resolution >= 16 && resolution <= 1024, "network.resolution", resolution,
          "must be a power of two in [16, 1024]");
  require(power_of_two(min_resolution) && min_resolution >= 1 && min_resolution < resolution,
          "network.min_resolution", min_resolution, "must be a power of two below network.resolution");
  require(base_channels >= 4 && base_channels <= 512, "network.base_channels", base_channels, "must be in [4, 512]");
  require(max_channels >= base_channels && max_channels <= 1024, "network.max_channels", max_channels,
          "must be >= network.base_channels and <= 1024");
  require(blocks_per_scale >= 1 && blocks_per_scale <= 8, "network.blocks_per_scale", blocks_per_scale,
          "must be in [1, 8]");
  require(latent_scales >= 1 && latent_scales <= scales(), "network.latent_scales", latent_scales,
          "must be in [1, number of scales = " + std::to_string(scales()) + "]");
  require(dropout >= 0 && dropout < 1, "network.dropout", dropout, "must be in [0, 1)");
}

void ObjectiveOptions::validate() const {
  require(l1_weight >= 0, "objective.l1_weight", l1_weight, "must be >= 0");
  if (perceptual == PerceptualNet::kBlazePose) {
    require(!perceptual_model.empty(), "objective.perceptual_model", "''", "must name a graph (blazepose-heavy)");
    require(!perceptual_layers.empty(), "objective.perceptual_layers", "[]", "must list at least one node");
  }
  if (perceptual != PerceptualNet::kNone)
    require(perceptual_weights.size() == perceptual_layers.size() || perceptual == PerceptualNet::kRandomConv,
            "objective.perceptual_weights", perceptual_weights.size(), "must have one weight per perceptual layer");
  for (double w : perceptual_weights) require(w >= 0, "objective.perceptual_weights", w, "must be >= 0");
  require(alpha_weight >= 0, "objective.alpha_weight", alpha_weight, "must be >= 0");
  require(info_budget_nats >= 0, "objective.info_budget_nats", info_budget_nats, "must be >= 0");
  require(dual_lr >= 0, "objective.dual_lr", dual_lr, "must be >= 0");
  require(gamma_kl_init >= 0, "objective.gamma_kl_init", gamma_kl_init, "must be >= 0");
  require(kl_start_step >= 0, "objective.kl_start_step", kl_start_step, "must be >= 0");
  require(regressor_weight >= 0, "objective.regressor_weight", regressor_weight, "must be >= 0");
  require(regressor_clamp > 0, "objective.regressor_clamp", regressor_clamp, "must be > 0");
  require(regressor_steps >= 0, "objective.regressor_steps", regressor_steps, "must be >= 0");
  require(regressor_lr > 0, "objective.regressor_lr", regressor_lr, "must be > 0");
  require(look_weight >= 0, "objective.look_weight", look_weight, "must be >= 0");
  require(look_pairs >= 1 && look_pairs <= 256, "objective.look_pairs", look_pairs, "must be in [1, 256]");
}

void TrainingOptions::validate() const {
  require(steps >= 1, "training.steps", steps, "must be >= 1");
  require(batch >= 1 && batch <= 256, "training.batch", batch, "must be in [1, 256]");
  require(lr > 0, "training.lr", lr, "must be > 0");
  require(beta1 >= 0 && beta1 < 1, "training.beta1", beta1, "must be in [0, 1)");
  require(beta2 >= 0 && beta2 < 1, "training.beta2", beta2, "must be in [0, 1)");
  require(lr_end_fraction >= 0 && lr_end_fraction <= 1, "training.lr_end_fraction", lr_end_fraction,
          "must be in [0, 1]");
  require(augment_color >= 0 && augment_color < 0.5, "training.augment_color", augment_color, "must be in [0, 0.5)");
  require(augment_hue >= 0 && augment_hue <= 1, "training.augment_hue", augment_hue, "must be in [0, 1]");
  require(augment_stretch >= 0 && augment_stretch <= 0.3, "training.augment_stretch", augment_stretch,
          "must be in [0, 0.3]");
  require(memory_format == "auto" || memory_format == "nchw" || memory_format == "channels_last",
          "training.memory_format", memory_format, "must be auto, nchw or channels_last");
  for (const std::string& f : frozen) {
    int k = -1;
    if (f.rfind("decoder:", 0) == 0 && f.size() > 8 && f.find_first_not_of("0123456789", 8) == std::string::npos)
      k = std::stoi(f.substr(8));
    require(f == "shape" || f == "appearance" || k >= 1, "training.frozen", f,
            "must list shape, appearance and/or decoder:K (K >= 1: the decoder's scales K and coarser)");
  }
  require(checkpoint_every >= 1, "training.checkpoint_every", checkpoint_every, "must be >= 1");
  require(grid_every >= 0, "training.grid_every", grid_every, "must be >= 0");
  require(eval_every >= 0, "training.eval_every", eval_every, "must be >= 0");
}

void AppearanceOptions::validate() const {
  stickman.validate();
  network.validate();
  objective.validate();
  training.validate();
}

AppearanceOptions parse_appearance_options(const std::string& yaml_text, const std::string& where) {
  const YAML::Node root = io::load_yaml_text(yaml_text, where);
  AppearanceOptions o;
  io::ConfigReader in(root, where);
  if (const YAML::Node n = in.child("stickman")) {
    io::ConfigReader c(n, where + ":stickman");
    c.read("channels", o.stickman.channels);
    c.read("line_width_px", o.stickman.line_width_px);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("network")) {
    io::ConfigReader c(n, where + ":network");
    NetworkOptions& w = o.network;
    c.read("resolution", w.resolution);
    c.read("min_resolution", w.min_resolution);
    c.read("base_channels", w.base_channels);
    c.read("max_channels", w.max_channels);
    c.read("blocks_per_scale", w.blocks_per_scale);
    c.read("latent_scales", w.latent_scales);
    c.read("dropout", w.dropout);
    c.read("appearance_branch", w.appearance_branch);
    c.read("alpha", w.alpha);
    c.read("warp_appearance", w.warp_appearance);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("objective")) {
    io::ConfigReader c(n, where + ":objective");
    ObjectiveOptions& b = o.objective;
    c.read("l1_weight", b.l1_weight);
    std::string perceptual = to_string(b.perceptual);
    c.read("perceptual", perceptual);
    b.perceptual = parse_perceptual(perceptual, where + ":objective");
    c.read("perceptual_model", b.perceptual_model);
    c.read("perceptual_layers", b.perceptual_layers);
    c.read("perceptual_weights", b.perceptual_weights);
    c.read("alpha_weight", b.alpha_weight);
    c.read("info_budget_nats", b.info_budget_nats);
    c.read("dual_lr", b.dual_lr);
    c.read("gamma_kl_init", b.gamma_kl_init);
    c.read("kl_start_step", b.kl_start_step);
    c.read("regressor_weight", b.regressor_weight);
    c.read("regressor_clamp", b.regressor_clamp);
    c.read("regressor_steps", b.regressor_steps);
    c.read("regressor_lr", b.regressor_lr);
    c.read("look_weight", b.look_weight);
    c.read("look_pairs", b.look_pairs);
    c.reject_unknown();
  }
  if (const YAML::Node n = in.child("training")) {
    io::ConfigReader c(n, where + ":training");
    TrainingOptions& t = o.training;
    c.read("steps", t.steps);
    c.read("batch", t.batch);
    c.read("lr", t.lr);
    c.read("beta1", t.beta1);
    c.read("beta2", t.beta2);
    c.read("lr_end_fraction", t.lr_end_fraction);
    c.read("augment_flip", t.augment_flip);
    c.read("augment_color", t.augment_color);
    c.read("augment_hue", t.augment_hue);
    c.read("augment_stretch", t.augment_stretch);
    c.read("memory_format", t.memory_format);
    c.read("frozen", t.frozen);
    c.read("checkpoint_every", t.checkpoint_every);
    c.read("grid_every", t.grid_every);
    c.read("eval_every", t.eval_every);
    c.read("seed", t.seed);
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

AppearanceOptions read_appearance_options(const std::string& yaml_path) {
  const YAML::Node root = io::load_yaml_file(yaml_path);  // names the file on a syntax error
  return parse_appearance_options(YAML::Dump(root), yaml_path);
}

std::string to_yaml(const AppearanceOptions& o) {
  YAML::Emitter y;
  y.SetDoublePrecision(17);
  y << YAML::BeginMap;
  y << YAML::Key << "stickman" << YAML::Value << YAML::BeginMap << YAML::Key << "channels" << YAML::Value
    << o.stickman.channels << YAML::Key << "line_width_px" << YAML::Value << o.stickman.line_width_px << YAML::EndMap;
  const NetworkOptions& n = o.network;
  y << YAML::Key << "network" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "resolution" << YAML::Value << n.resolution << YAML::Key << "min_resolution" << YAML::Value
    << n.min_resolution << YAML::Key << "base_channels" << YAML::Value << n.base_channels << YAML::Key
    << "max_channels" << YAML::Value << n.max_channels << YAML::Key << "blocks_per_scale" << YAML::Value
    << n.blocks_per_scale << YAML::Key << "latent_scales" << YAML::Value << n.latent_scales << YAML::Key << "dropout"
    << YAML::Value << n.dropout << YAML::Key << "appearance_branch" << YAML::Value << n.appearance_branch << YAML::Key
    << "alpha" << YAML::Value << n.alpha << YAML::Key << "warp_appearance" << YAML::Value << n.warp_appearance
    << YAML::EndMap;
  const ObjectiveOptions& b = o.objective;
  y << YAML::Key << "objective" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "l1_weight" << YAML::Value << b.l1_weight << YAML::Key << "perceptual" << YAML::Value
    << to_string(b.perceptual) << YAML::Key << "perceptual_model" << YAML::Value << b.perceptual_model;
  y << YAML::Key << "perceptual_layers" << YAML::Value << YAML::Flow << b.perceptual_layers;
  y << YAML::Key << "perceptual_weights" << YAML::Value << YAML::Flow << b.perceptual_weights;
  y << YAML::Key << "alpha_weight" << YAML::Value << b.alpha_weight << YAML::Key << "info_budget_nats" << YAML::Value
    << b.info_budget_nats << YAML::Key << "dual_lr" << YAML::Value << b.dual_lr << YAML::Key << "gamma_kl_init"
    << YAML::Value << b.gamma_kl_init << YAML::Key << "kl_start_step" << YAML::Value << b.kl_start_step << YAML::Key
    << "regressor_weight" << YAML::Value << b.regressor_weight << YAML::Key << "regressor_clamp" << YAML::Value
    << b.regressor_clamp << YAML::Key << "regressor_steps" << YAML::Value << b.regressor_steps << YAML::Key
    << "regressor_lr" << YAML::Value << b.regressor_lr << YAML::Key << "look_weight" << YAML::Value << b.look_weight
    << YAML::Key << "look_pairs" << YAML::Value << b.look_pairs << YAML::EndMap;
  const TrainingOptions& t = o.training;
  y << YAML::Key << "training" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "steps" << YAML::Value << t.steps << YAML::Key << "batch" << YAML::Value << t.batch << YAML::Key
    << "lr" << YAML::Value << t.lr << YAML::Key << "beta1" << YAML::Value << t.beta1 << YAML::Key << "beta2"
    << YAML::Value << t.beta2 << YAML::Key << "lr_end_fraction" << YAML::Value << t.lr_end_fraction << YAML::Key
    << "augment_flip" << YAML::Value << t.augment_flip << YAML::Key << "augment_color" << YAML::Value
    << t.augment_color << YAML::Key << "augment_hue" << YAML::Value << t.augment_hue << YAML::Key << "augment_stretch"
    << YAML::Value << t.augment_stretch << YAML::Key << "memory_format" << YAML::Value << t.memory_format
    << YAML::Key << "frozen" << YAML::Value << YAML::Flow << t.frozen
    << YAML::Key << "checkpoint_every" << YAML::Value << t.checkpoint_every << YAML::Key
    << "grid_every" << YAML::Value << t.grid_every << YAML::Key << "eval_every" << YAML::Value << t.eval_every
    << YAML::Key << "seed" << YAML::Value << t.seed << YAML::EndMap;
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

}  // namespace reenact::appearance
