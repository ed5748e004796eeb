// Behavior and appearance model files. Blind mutation of the bytes would only ever meet the zip
// container's checksums (libtorch's reader, not instrumented), so this target is structure-aware: it
// starts from a small valid model of each kind and the input is a list of edits to its entries —
// drop one, give it another type (string, integer, float incl. NaN/Inf, bool, list, tensor of any
// shape and dtype), rewrite one scalar of the options / canonical YAML (the options then disagree
// with the weights), or change one weight tensor (drop, reshape, retype, NaN) — before the archive
// is written to a file and loaded as `reenact` loads it. Everything but reenact::Error is a finding.
//   input: [kind byte] then edits of [op byte][entry byte][length byte][payload: length bytes]
#include <yaml-cpp/yaml.h>

#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <variant>

#include "appearance/appearance_model.h"
#include "behavior/behavior_model.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {
namespace {

// A module's saved state: its tensors and its submodules' (nested archives, as torch::nn::Module::save writes them).
struct Weights {
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  std::vector<std::pair<std::string, Weights>> children;
};
using Entry = std::variant<c10::IValue, torch::Tensor, Weights>;

Weights weights_of(torch::serialize::InputArchive& in) {
  Weights w;
  for (const std::string& name : in.keys()) {
    torch::serialize::InputArchive sub;
    torch::Tensor t;
    if (in.try_read(name, sub)) w.children.emplace_back(name, weights_of(sub));
    else if (in.try_read(name, t) || in.try_read(name, t, /*is_buffer=*/true)) w.tensors.emplace_back(name, t.clone());
  }
  return w;
}

void all_tensors(Weights& w, std::vector<torch::Tensor*>& out) {
  for (auto& [name, t] : w.tensors) out.push_back(&t);
  for (auto& [name, c] : w.children) all_tensors(c, out);
}

void write_weights(const Weights& w, torch::serialize::OutputArchive& out) {
  for (const auto& [name, t] : w.tensors) out.write(name, t);
  for (const auto& [name, c] : w.children) {
    torch::serialize::OutputArchive sub;
    write_weights(c, sub);
    out.write(name, sub);
  }
}
using Entries = std::vector<std::pair<std::string, Entry>>;

// The entries of a model as its writer saved them, read back key by key (sub-archives: the
// networks' weights), so the template follows write_*_model wherever it goes.
Entries entries_of(const std::function<void(torch::serialize::OutputArchive&)>& write) {
  torch::serialize::OutputArchive out;
  write(out);
  std::ostringstream bytes;
  out.save_to(bytes);
  std::istringstream is(bytes.str());
  torch::serialize::InputArchive in;
  in.load_from(is);
  Entries entries;
  for (const std::string& key : in.keys()) {
    torch::serialize::InputArchive sub;
    torch::Tensor t;
    c10::IValue v;
    if (in.try_read(key, sub)) {
      entries.emplace_back(key, weights_of(sub));
    } else if (in.try_read(key, v)) {
      if (v.isTensor()) entries.emplace_back(key, v.toTensor());
      else entries.emplace_back(key, v);
    }
  }
  return entries;
}

Entries appearance_entries() {
  const appearance::AppearanceOptions o = appearance::parse_appearance_options(
      "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1}\n"
      "objective: {perceptual: none}\n",
      "fuzz");
  appearance::AppearanceModel m = appearance::AppearanceModel::create(o);
  m.trained_on = {"a.mp4"};
  return entries_of([&](torch::serialize::OutputArchive& a) { appearance::write_appearance_model(m, a); });
}

Entries behavior_entries() {
  const behavior::BehaviorOptions o = behavior::parse_behavior_options(
      "network: {latent_dim: 8, seq_len: 10, posture_hidden: [8], posture_frame_embed: 4}\n"
      "flow: {blocks: 2, hidden: 8, hidden_layers: 1}\n", "fuzz");
  behavior::BehaviorModel m = behavior::BehaviorModel::create(o, CanonicalOptions{}, 25.0,
                                                              std::vector<float>(51, 0.1f), std::vector<float>(51, 2.0f),
                                                              "sources: []\n");
  m.flow = behavior::Flow(m.latent_dim(), m.options.flow);
  return entries_of([&](torch::serialize::OutputArchive& a) { behavior::write_behavior_model(m, a); });
}

struct Payload {
  const uint8_t* data;
  size_t size;
  uint8_t at(size_t i) const { return size ? data[i % size] : 0; }
  std::string text() const { return std::string(reinterpret_cast<const char*>(data), size); }
  int64_t integer() const {
    int64_t v = 0;
    std::memcpy(&v, data, std::min(size, sizeof v));
    return v;
  }
  double real() const {
    double v = 0;
    std::memcpy(&v, data, std::min(size, sizeof v));
    return v;
  }
};

// A tensor whose dtype and shape the payload picks (up to 4 dims of up to 63, at most 2^16 elements).
torch::Tensor tensor_from(const Payload& p) {
  static const torch::Dtype kTypes[] = {torch::kFloat, torch::kDouble, torch::kInt, torch::kLong, torch::kBool,
                                        torch::kHalf, torch::kUInt8};
  const int dims = p.at(1) % 5;
  std::vector<int64_t> shape;
  int64_t n = 1;
  for (int d = 0; d < dims; ++d) {
    shape.push_back(p.at(2 + d) % 64);
    n *= shape.back();
  }
  if (n > 65536) shape = {16};
  torch::Tensor t = torch::zeros(shape, torch::TensorOptions().dtype(kTypes[p.at(0) % 7]));
  if (t.is_floating_point() && (p.at(6) & 1)) t.fill_(std::numeric_limits<double>::quiet_NaN());
  if (t.is_floating_point() && (p.at(6) & 2)) t.fill_(std::numeric_limits<double>::infinity());
  return t;
}

// Every scalar leaf of a YAML tree (maps and sequences walked), for rewriting one of them.
void leaves(YAML::Node n, std::vector<YAML::Node>& out) {
  if (n.IsScalar()) out.push_back(n);
  if (n.IsMap())
    for (auto kv : n) leaves(kv.second, out);
  if (n.IsSequence())
    for (auto v : n) leaves(v, out);
}

std::string rewrite_yaml_scalar(const std::string& yaml, const Payload& p) {
  YAML::Node root = YAML::Load(yaml);
  std::vector<YAML::Node> scalars;
  leaves(root, scalars);
  if (scalars.empty()) return yaml;
  YAML::Node target = scalars[p.at(0) % scalars.size()];
  switch (p.at(1) % 6) {
    case 0: target = static_cast<int64_t>(p.integer() >> (p.at(2) % 64)); break;  // any size
    case 1: target = static_cast<int>(p.at(3)) - 64; break;                          // small, signed
    case 2: target = p.real(); break;
    case 3: target = std::string(p.size > 4 ? p.text().substr(4) : "x"); break;
    case 4: target = YAML::Node(YAML::NodeType::Sequence); break;
    default: target = YAML::Node(YAML::NodeType::Null); break;
  }
  YAML::Emitter out;
  out << root;
  return out.c_str();
}

void edit(Entries& entries, uint8_t op, uint8_t which, const Payload& p) {
  if (entries.empty()) return;
  auto& [key, entry] = entries[which % entries.size()];
  switch (op % 9) {
    case 0: entries.erase(entries.begin() + which % entries.size()); return;
    case 1: entry = c10::IValue(p.text()); return;
    case 2: entry = c10::IValue(p.integer()); return;
    case 3: entry = c10::IValue(p.real()); return;
    case 4: entry = c10::IValue(static_cast<bool>(p.at(0) & 1)); return;
    case 5: {
      c10::List<std::string> list;
      for (size_t i = 0; i < p.at(0) % 4; ++i) list.push_back(p.text());
      entry = c10::IValue(list);
      return;
    }
    case 6: entry = tensor_from(p); return;
    case 7:  // one scalar of a YAML entry (options, canonical, dataset_config)
      if (auto* v = std::get_if<c10::IValue>(&entry); v && v->isString()) {
        try {
          *v = c10::IValue(rewrite_yaml_scalar(v->toStringRef(), p));
        } catch (const YAML::Exception&) {
        }
      }
      return;
    default:  // one weight of a network
      if (auto* w = std::get_if<Weights>(&entry)) {
        std::vector<torch::Tensor*> tensors;
        all_tensors(*w, tensors);
        if (tensors.empty()) return;
        torch::Tensor& t = *tensors[(p.at(0) + 256 * p.at(1)) % tensors.size()];
        const Payload rest{p.data + std::min<size_t>(3, p.size), p.size - std::min<size_t>(3, p.size)};
        switch (p.at(2) % 4) {
          case 0: t = torch::Tensor(); break;  // written as an undefined tensor
          case 1: t = tensor_from(rest); break;
          case 2:
            if (t.defined()) t = t.flatten();
            break;
          default:
            if (t.defined() && t.is_floating_point()) t = t.clone().fill_(std::numeric_limits<float>::quiet_NaN());
            break;
        }
      }
      return;
  }
}

std::string archive_bytes(const Entries& entries) {
  torch::serialize::OutputArchive a;
  for (const auto& [key, entry] : entries) {
    if (const auto* v = std::get_if<c10::IValue>(&entry)) {
      a.write(key, *v);
    } else if (const auto* t = std::get_if<torch::Tensor>(&entry)) {
      a.write(key, *t);
    } else {
      torch::serialize::OutputArchive sub;
      write_weights(std::get<Weights>(entry), sub);
      a.write(key, sub);
    }
  }
  std::ostringstream bytes;
  a.save_to(bytes);
  return bytes.str();
}

}  // namespace

const Entries& appearance_template() {
  static const Entries e = appearance_entries();
  return e;
}
const Entries& behavior_template() {
  static const Entries e = behavior_entries();
  return e;
}

bool model_file_templates_load() {
  const std::string a = archive_bytes(appearance_template()), b = archive_bytes(behavior_template());
  const std::string pa = as_file(reinterpret_cast<const uint8_t*>(a.data()), a.size(), "template_a.pt");
  const std::string pb = as_file(reinterpret_cast<const uint8_t*>(b.data()), b.size(), "template_b.pt");
  try {
    (void)appearance::load_appearance_model(pa);
    (void)behavior::load_behavior_model(pb);
    return true;
  } catch (const Error& e) {
    std::fprintf(stderr, "model-file template does not load: %s\n", e.what());
    return false;
  }
}

void run_model_file(const uint8_t* data, size_t size) {
  const Entries& kAppearance = appearance_template();
  const Entries& kBehavior = behavior_template();
  if (size == 0) return;
  const bool behavior = data[0] & 1;
  Entries entries = behavior ? kBehavior : kAppearance;
  // Weight edits replace tensors (never write into them), so the template's stay as they are.
  size_t at = 1;
  for (int n = 0; n < 8 && at + 3 <= size; ++n) {
    const uint8_t op = data[at], which = data[at + 1], length = data[at + 2];
    at += 3;
    const size_t len = std::min<size_t>(length, size - at);
    edit(entries, op, which, Payload{data + at, len});
    at += len;
  }
  std::string bytes;
  try {
    bytes = archive_bytes(entries);
  } catch (const c10::Error&) {
    return;  // an edit libtorch cannot even write (e.g. an undefined tensor): no file to read
  }
  const std::string path = as_file(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "model.pt");
  expect_only_errors([&] {
    if (behavior) {
      (void)behavior::load_behavior_model(path);
    } else {
      (void)appearance::load_appearance_model(path);
    }
  });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_model_file)
