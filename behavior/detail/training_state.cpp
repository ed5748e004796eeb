#include "behavior/detail/training_state.h"

#include <torch/serialize.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>

#include "io/core/error.h"

namespace reenact::behavior::detail {
namespace {

constexpr int kColumns = 11;

torch::Tensor history_tensor(const std::vector<EpochRecord>& h) {
  torch::Tensor t = torch::zeros({static_cast<int64_t>(h.size()), kColumns}, torch::kFloat64);
  auto a = t.accessor<double, 2>();
  for (size_t i = 0; i < h.size(); ++i) {
    const EpochRecord& r = h[i];
    const double v[kColumns] = {double(r.epoch), r.lr,      r.loss,    r.rec,         r.kl,     r.gamma_kl,
                                r.posture,       r.test_rec, r.test_kl, r.test_loglik, r.seconds};
    for (int c = 0; c < kColumns; ++c) a[i][c] = v[c];
  }
  return t;
}

std::vector<EpochRecord> history_records(const torch::Tensor& t) {
  std::vector<EpochRecord> h(t.size(0));
  auto a = t.accessor<double, 2>();
  for (size_t i = 0; i < h.size(); ++i) {
    EpochRecord& r = h[i];
    r.epoch = static_cast<int>(a[i][0]);
    r.lr = a[i][1], r.loss = a[i][2], r.rec = a[i][3], r.kl = a[i][4], r.gamma_kl = a[i][5];
    r.posture = a[i][6], r.test_rec = a[i][7], r.test_kl = a[i][8], r.test_loglik = a[i][9], r.seconds = a[i][10];
  }
  return h;
}

}  // namespace

void save_training_state(const std::string& path, const TrainingState& state) {
  torch::serialize::OutputArchive archive;
  write_behavior_model(*state.model, archive);
  archive.write("checkpoint_kind", c10::IValue(state.kind));
  archive.write("history", history_tensor(*state.history));
  for (const auto& [name, optimizer] : state.optimizers) {
    torch::serialize::OutputArchive o;
    optimizer->save(o);
    archive.write(name, o);
  }
  save_archive_atomically(archive, path);
}

void load_training_state(const std::string& path, TrainingState& state) {
  if (!std::filesystem::is_regular_file(path))
    throw Error(ErrorCode::kInput, "--resume: checkpoint '" + path + "' not found (run without --resume to start)");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error&) {
    throw Error(ErrorCode::kModel, "checkpoint '" + path + "' is not a torch archive");
  }
  BehaviorModel loaded = read_behavior_model(archive, path);
  c10::IValue kind;
  if (!archive.try_read("checkpoint_kind", kind) || kind.toStringRef() != state.kind)
    throw Error(ErrorCode::kModel, "'" + path + "' is not a checkpoint of 'reenact train " + state.kind + "'");
  // The epoch count may change (extend or shorten a run); everything else must match.
  BehaviorOptions before = loaded.options;
  before.training.epochs = state.model->options.training.epochs;
  before.flow.epochs = state.model->options.flow.epochs;
  if (to_yaml(before) != to_yaml(state.model->options))
    throw Error(ErrorCode::kConfig, "--resume: checkpoint '" + path +
                                        "' was trained with other options; use the same config or start afresh");
  torch::Tensor history;
  archive.read("history", history);
  *state.history = history_records(history);
  // Copy the weights into the caller's modules: the optimisers hold their parameters.
  torch::NoGradGuard no_grad;
  auto copy = [](torch::nn::Module& to, torch::nn::Module& from) {
    auto src = from.named_parameters(true);
    for (auto& p : to.named_parameters(true)) p.value().copy_(src[p.key()]);
    auto bsrc = from.named_buffers(true);
    for (auto& b : to.named_buffers(true)) b.value().copy_(bsrc[b.key()]);
  };
  copy(*state.model->net, *loaded.net);
  copy(*state.model->posture, *loaded.posture);
  if (loaded.has_flow() && state.model->has_flow()) copy(*state.model->flow, *loaded.flow);
  state.model->gamma_kl = loaded.gamma_kl;
  state.model->epochs_trained = loaded.epochs_trained;
  for (auto& [name, optimizer] : state.optimizers) {
    torch::serialize::InputArchive o;
    archive.read(name, o);
    optimizer->load(o);
  }
}

CanonicalOptions dataset_canonical_options(const io::MotionDataset& data) {
  if (data.config_text.empty()) return {};
  const YAML::Node root = YAML::Load(data.config_text);
  return root["canonical"] ? io::read_canonical_options(root["canonical"], "dataset config:canonical") : CanonicalOptions{};
}

}  // namespace reenact::behavior::detail
