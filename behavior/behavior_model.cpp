#include "behavior/behavior_model.h"

#include <torch/serialize.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "io/atomic_file.h"
#include "io/data_dir.h"
#include "training/allocation_limit.h"
#include "io/core/error.h"
#include "io/mocap/motion_dataset.h"

namespace reenact::behavior {
namespace {

constexpr const char* kFormat = "reenact-behavior-model";
constexpr int64_t kVersion = 1;

std::string canonical_yaml(const CanonicalOptions& c) {
  std::ostringstream y;
  y.precision(17);
  y << "mode: " << (c.mode == CanonicalOptions::Mode::kAbsolute ? "absolute" : "canonical")
    << "\nnormalize_scale: " << (c.normalize_scale ? "true" : "false")
    << "\nreference_stature_m: " << c.reference_stature_m << "\n";
  return y.str();
}

torch::Tensor to_tensor(const std::vector<float>& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kFloat32).clone();
}
std::vector<float> to_vector(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

c10::IValue read_value(torch::serialize::InputArchive& a, const std::string& key, const std::string& where) {
  c10::IValue v;
  if (!a.try_read(key, v))
    throw Error(ErrorCode::kModel, where + ": model file has no '" + key + "' entry (not a complete reenact behavior model)");
  return v;
}

}  // namespace

BehaviorModel BehaviorModel::create(const BehaviorOptions& options, const CanonicalOptions& canonical, double fps,
                                    std::vector<float> mean, std::vector<float> std, std::string dataset_config) {
  options.validate();
  if (static_cast<int>(mean.size()) != options.network.pose_dim || mean.size() != std.size())
    throw Error(ErrorCode::kConfig, "network.pose_dim = " + std::to_string(options.network.pose_dim) +
                                        ": the data has " + std::to_string(mean.size()) + "-dimensional poses");
  BehaviorModel m;
  m.options = options;
  m.canonical = canonical;
  m.fps = fps;
  m.dataset_config = std::move(dataset_config);
  m.mean = std::move(mean);
  m.std = std::move(std);
  m.gamma_kl = options.objective.gamma_kl_init;
  m.net = BehaviorNet(options.network);
  m.posture = PostureModel(options.network);
  return m;
}

torch::Tensor BehaviorModel::normalize(const torch::Tensor& metres) const {
  return (metres - to_tensor(mean)) / to_tensor(std);
}
torch::Tensor BehaviorModel::denormalize(const torch::Tensor& z_scored) const {
  return z_scored * to_tensor(std) + to_tensor(mean);
}
void BehaviorModel::eval() {
  net->eval();
  posture->eval();
  if (has_flow()) flow->eval();
}

void write_behavior_model(const BehaviorModel& m, torch::serialize::OutputArchive& a) {
  a.write("format", c10::IValue(std::string(kFormat)));
  a.write("version", c10::IValue(kVersion));
  a.write("options", c10::IValue(to_yaml(m.options)));
  a.write("canonical", c10::IValue(canonical_yaml(m.canonical)));
  a.write("dataset_config", c10::IValue(m.dataset_config));
  a.write("fps", c10::IValue(m.fps));
  a.write("gamma_kl", c10::IValue(m.gamma_kl));
  a.write("epochs_trained", c10::IValue(static_cast<int64_t>(m.epochs_trained)));
  a.write("mean", to_tensor(m.mean));
  a.write("std", to_tensor(m.std));
  torch::serialize::OutputArchive net, posture;
  m.net->save(net);
  m.posture->save(posture);
  a.write("net", net);
  a.write("posture", posture);
  a.write("has_flow", c10::IValue(m.has_flow()));
  if (m.has_flow()) {
    torch::serialize::OutputArchive flow;
    m.flow->save(flow);
    a.write("flow", flow);
  }
}

namespace {
BehaviorModel read_behavior_entries(torch::serialize::InputArchive& a, const std::string& where) {
  c10::IValue format;
  if (!a.try_read("format", format) || !format.isString() || format.toStringRef() != kFormat)
    throw Error(ErrorCode::kModel, where + ": not a reenact behavior model (train one with 'reenact train behavior')");
  const int64_t version = read_value(a, "version", where).toInt();
  if (version != kVersion)
    throw Error(ErrorCode::kModel, where + ": behavior model format version " + std::to_string(version) +
                                       ", this reenact reads version " + std::to_string(kVersion) + "; retrain it");
  BehaviorModel m;
  m.options = parse_behavior_options(read_value(a, "options", where).toStringRef(), where + ":options");
  m.canonical = io::read_canonical_options(YAML::Load(read_value(a, "canonical", where).toStringRef()), where + ":canonical");
  m.dataset_config = read_value(a, "dataset_config", where).toStringRef();
  m.fps = read_value(a, "fps", where).toDouble();
  m.gamma_kl = read_value(a, "gamma_kl", where).toDouble();
  m.epochs_trained = static_cast<int>(read_value(a, "epochs_trained", where).toInt());
  torch::Tensor mean, std;
  if (!a.try_read("mean", mean) || !a.try_read("std", std))
    throw Error(ErrorCode::kModel, where + ": model file has no normalisation statistics ('mean'/'std')");
  m.mean = to_vector(mean);
  m.std = to_vector(std);
  if (static_cast<int>(m.mean.size()) != m.options.network.pose_dim || m.std.size() != m.mean.size())
    throw Error(ErrorCode::kModel, where + ": statistics do not match network.pose_dim");
  m.net = BehaviorNet(m.options.network);
  m.posture = PostureModel(m.options.network);
  try {
    torch::serialize::InputArchive net, posture;
    if (!a.try_read("net", net) || !a.try_read("posture", posture))
      throw Error(ErrorCode::kModel, where + ": model file has no network weights ('net'/'posture')");
    m.net->load(net);
    m.posture->load(posture);
    if (read_value(a, "has_flow", where).toBool()) {
      torch::serialize::InputArchive flow;
      if (!a.try_read("flow", flow)) throw Error(ErrorCode::kModel, where + ": model file says it has a flow but has none");
      m.flow = Flow(m.options.network.latent_dim, m.options.flow);
      m.flow->load(flow);
    }
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, where + ": weights do not match the stored options: " + e.what_without_backtrace());
  }
  return m;
}
}  // namespace

// An entry of the wrong type (a version that is a string, options that are a list, ...) is a
// damaged or foreign file, not an internal error: libtorch's IValue accessors throw c10::Error.
BehaviorModel read_behavior_model(torch::serialize::InputArchive& a, const std::string& where) {
  try {
    return read_behavior_entries(a, where);
  } catch (const c10::Error& e) {
    const std::string what = e.what_without_backtrace();
    throw Error(ErrorCode::kModel, where + ": damaged behavior model file (" + what.substr(0, what.find('\n')) +
                                       "); train it again or use the shipped one");
  } catch (const YAML::Exception& e) {  // the stored canonical-frame settings
    throw Error(ErrorCode::kModel, where + ": damaged behavior model file (canonical: " + e.what() +
                                       "); train it again or use the shipped one");
  }
}

std::string default_model_path() {
  if (const char* env = std::getenv("REENACT_BEHAVIOR_MODEL"); env && *env) return env;
  return io::data_path("models/behavior/cmu.pt");
}

void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;  // in memory first: libtorch's file writer aborts on a failed write
  archive.save_to(bytes);
  io::write_file_atomically(path, bytes.str());
}

void save_behavior_model(const BehaviorModel& model, const std::string& path) {
  torch::serialize::OutputArchive archive;
  write_behavior_model(model, archive);
  save_archive_atomically(archive, path);
}

BehaviorModel load_behavior_model(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    throw Error(ErrorCode::kModel, "behavior model '" + path + "' not found (train one with 'reenact train behavior', "
                                   "or use the shipped models/behavior/cmu.pt)");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, "'" + path + "' is not a reenact behavior model (not a torch archive)");
  }
  // The networks are built from the options the file states: at most what its weights can fill.
  const size_t file_bytes = std::filesystem::file_size(path);
  BehaviorModel m = [&] {
    training::AllocationLimit cap(2 * file_bytes + (size_t{64} << 20));
    return read_behavior_model(archive, path);
  }();
  m.eval();
  return m;
}

}  // namespace reenact::behavior
