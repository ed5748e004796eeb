#include "appearance/appearance_model.h"

#include <torch/serialize.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <opencv2/core.hpp>

#include "io/atomic_file.h"
#include "io/data_dir.h"
#include "training/allocation_limit.h"
#include "io/core/error.h"

namespace reenact::appearance {
namespace {

constexpr const char* kFormat = "reenact-appearance-model";
constexpr int64_t kVersion = 1;

c10::IValue read_value(torch::serialize::InputArchive& a, const std::string& key, const std::string& where) {
  c10::IValue v;
  if (!a.try_read(key, v))
    throw Error(ErrorCode::kModel, where + ": model file has no '" + key + "' entry (not a complete reenact appearance model)");
  return v;
}

}  // namespace

AppearanceModel AppearanceModel::create(const AppearanceOptions& options) {
  options.validate();
  AppearanceModel m;
  m.options = options;
  m.gamma_kl = options.objective.gamma_kl_init;
  torch::manual_seed(options.training.seed);  // the initial weights, too, follow from the seed
  m.net = VUNet(options);
  return m;
}

void AppearanceModel::eval() { net->eval(); }

void write_appearance_model(const AppearanceModel& m, torch::serialize::OutputArchive& a) {
  a.write("format", c10::IValue(std::string(kFormat)));
  a.write("version", c10::IValue(kVersion));
  a.write("options", c10::IValue(to_yaml(m.options)));
  c10::List<std::string> videos;
  for (const std::string& v : m.trained_on) videos.push_back(v);
  a.write("trained_on", c10::IValue(videos));
  a.write("steps_trained", c10::IValue(m.steps_trained));
  a.write("gamma_kl", c10::IValue(m.gamma_kl));
  a.write("fit_held_out_l1", c10::IValue(m.fit_held_out_l1));
  torch::serialize::OutputArchive net;
  m.net->save(net);
  a.write("net", net);
}

namespace {
AppearanceModel read_appearance_entries(torch::serialize::InputArchive& a, const std::string& where) {
  c10::IValue format;
  if (!a.try_read("format", format) || !format.isString() || format.toStringRef() != kFormat)
    throw Error(ErrorCode::kModel, where + ": not a reenact appearance model (train one with 'reenact train appearance')");
  const int64_t version = read_value(a, "version", where).toInt();
  if (version != kVersion)
    throw Error(ErrorCode::kModel, where + ": appearance model format version " + std::to_string(version) +
                                       ", this reenact reads version " + std::to_string(kVersion) + "; retrain it");
  AppearanceModel m;
  m.options = parse_appearance_options(read_value(a, "options", where).toStringRef(), where + ":options");
  for (const c10::IValue& v : read_value(a, "trained_on", where).toListRef()) m.trained_on.push_back(v.toStringRef());
  m.steps_trained = read_value(a, "steps_trained", where).toInt();
  m.gamma_kl = read_value(a, "gamma_kl", where).toDouble();
  if (c10::IValue v; a.try_read("fit_held_out_l1", v)) m.fit_held_out_l1 = v.toDouble();  // files before it lack it
  m.net = VUNet(m.options);
  try {
    torch::serialize::InputArchive net;
    if (!a.try_read("net", net)) throw Error(ErrorCode::kModel, where + ": model file has no network weights ('net')");
    m.net->load(net);
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, where + ": weights do not match the stored options: " + e.what_without_backtrace());
  }
  return m;
}
}  // namespace

// An entry of the wrong type (a version that is a string, options that are a list, ...) is a
// damaged or foreign file, not an internal error: libtorch's IValue accessors throw c10::Error.
AppearanceModel read_appearance_model(torch::serialize::InputArchive& a, const std::string& where) {
  try {
    return read_appearance_entries(a, where);
  } catch (const c10::Error& e) {
    const std::string what = e.what_without_backtrace();
    throw Error(ErrorCode::kModel, where + ": damaged appearance model file (" + what.substr(0, what.find('\n')) +
                                       "); train it again or use the shipped one");
  }
}

void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;  // in memory first: libtorch's file writer aborts on a failed write
  archive.save_to(bytes);
  io::write_file_atomically(path, bytes.str());
}

void save_appearance_model(const AppearanceModel& model, const std::string& path) {
  torch::serialize::OutputArchive archive;
  write_appearance_model(model, archive);
  save_archive_atomically(archive, path);
}

AppearanceModel load_appearance_model(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    throw Error(ErrorCode::kModel, "appearance model '" + path + "' not found (train one with 'reenact train "
                                   "appearance', or use the shipped models/appearance/default.pt)");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, "'" + path + "' is not a reenact appearance model (not a torch archive)");
  }
  // The networks are built from the options the file states: at most what its weights can fill.
  const size_t file_bytes = std::filesystem::file_size(path);
  AppearanceModel m = [&] {
    training::AllocationLimit cap(2 * file_bytes + (size_t{64} << 20));
    return read_appearance_model(archive, path);
  }();
  m.eval();
  return m;
}

void require_resolution(const AppearanceModel& model, int size, const std::string& what, const std::string& where) {
  if (size == model.resolution()) return;
  throw Error(ErrorCode::kModel, where + ": the appearance model renders " + std::to_string(model.resolution()) + "² crops, " +
                                     what + " has " + std::to_string(size) + "² (rebuild the data with --size " +
                                     std::to_string(model.resolution()) + ", or use a model of that resolution)");
}

std::string default_appearance_model_path() {
  if (const char* env = std::getenv("REENACT_APPEARANCE_MODEL"); env && *env) return env;
  return io::data_path("models/appearance/default.pt");
}

namespace {
torch::Tensor stack_u8(const std::vector<cv::Mat>& mats, int channels) {
  TORCH_CHECK(!mats.empty(), "no images");
  const int64_t h = mats[0].rows, w = mats[0].cols;
  torch::Tensor t = torch::empty({static_cast<int64_t>(mats.size()), h, w, channels}, torch::kUInt8);
  for (size_t i = 0; i < mats.size(); ++i) {
    TORCH_CHECK(mats[i].rows == h && mats[i].cols == w && mats[i].channels() == channels && mats[i].depth() == CV_8U,
                "image ", i, " is not ", h, "x", w, "x", channels, " uint8");
    const cv::Mat c = mats[i].isContinuous() ? mats[i] : mats[i].clone();
    std::memcpy(t[i].data_ptr(), c.data, h * w * channels);
  }
  return t.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0).contiguous();
}
}  // namespace

torch::Tensor image_tensor(const std::vector<cv::Mat>& bgr) {
  return stack_u8(bgr, 3).flip(1).mul(2).sub(1).contiguous();  // BGR -> RGB, [0, 1] -> [-1, 1]
}
torch::Tensor mask_tensor(const std::vector<cv::Mat>& masks) { return stack_u8(masks, 1); }
torch::Tensor stickman_tensor(const std::vector<cv::Mat>& stickmen) { return stack_u8(stickmen, stickmen.at(0).channels()); }

cv::Mat to_bgr(const torch::Tensor& rgb) {
  const torch::Tensor t =
      rgb.detach().flip(0).add(1).mul(127.5).round().clamp(0, 255).to(torch::kUInt8).permute({1, 2, 0}).contiguous();
  return cv::Mat(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_8UC3, t.data_ptr()).clone();
}
cv::Mat to_mask(const torch::Tensor& alpha) {
  const torch::Tensor t = alpha.detach().mul(255).round().clamp(0, 255).to(torch::kUInt8).squeeze(0).contiguous();
  return cv::Mat(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_8U, t.data_ptr()).clone();
}

}  // namespace reenact::appearance
