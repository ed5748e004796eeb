#include "pose/detail/graph_weights.h"

#include <ATen/ATen.h>
#include <c10/util/Half.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "io/core/error.h"

namespace reenact::pose::detail {

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw Error(ErrorCode::kModel, "'" + file + "': " + what);
}

std::vector<uint8_t> read_file(const std::string& path, const std::string& model_json) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open the weight shard named by '" + model_json + "'");
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

size_t dtype_bytes(const std::string& dtype) {
  if (dtype == "float32" || dtype == "int32") return 4;
  if (dtype == "float16" || dtype == "uint16") return 2;
  if (dtype == "uint8" || dtype == "bool") return 1;
  return 0;
}

struct WeightSpec {
  std::string name, dtype, stored;  // stored: quantization dtype, or dtype
  std::vector<int64_t> shape;
  double scale = 1.0, min = 0.0;
  int64_t count = 1;
};

WeightSpec parse_spec(const nlohmann::ordered_json& w, const std::string& file) {
  WeightSpec s;
  try {
    s.name = w.at("name").get<std::string>();
    s.dtype = w.at("dtype").get<std::string>();
    for (const auto& d : w.at("shape")) s.shape.push_back(d.get<int64_t>());
    s.stored = s.dtype;
    if (w.contains("quantization") && !w["quantization"].is_null()) {
      const auto& q = w["quantization"];
      s.stored = q.at("dtype").get<std::string>();
      if (s.stored == "uint8" || s.stored == "uint16") {
        s.scale = q.at("scale").get<double>();
        s.min = q.at("min").get<double>();
      }
    }
  } catch (const std::exception& e) {
    fail(file, std::string("malformed weightsManifest entry: ") + e.what());
  }
  if (s.dtype != "float32" && s.dtype != "int32" && s.dtype != "bool")
    fail(file, "weight '" + s.name + "' has unsupported dtype '" + s.dtype + "'");
  if (!dtype_bytes(s.stored) || (s.stored != s.dtype && s.stored != "float16" && s.stored != "uint8" &&
                                 s.stored != "uint16"))
    fail(file, "weight '" + s.name + "' has unsupported quantization '" + s.stored + "'");
  for (int64_t d : s.shape) {
    if (d < 0) fail(file, "weight '" + s.name + "' has a negative dimension");
    s.count *= d;
  }
  return s;
}

at::Tensor decode(const WeightSpec& s, const uint8_t* p) {
  const at::ScalarType out = s.dtype == "int32" ? at::kInt : s.dtype == "bool" ? at::kBool : at::kFloat;
  at::Tensor t = at::empty(s.shape, at::TensorOptions().dtype(out));
  if (s.stored == s.dtype) {
    std::memcpy(t.data_ptr(), p, s.count * dtype_bytes(s.stored));
  } else if (s.stored == "float16") {
    float* dst = t.data_ptr<float>();
    for (int64_t i = 0; i < s.count; ++i) {
      uint16_t bits;
      std::memcpy(&bits, p + 2 * i, 2);
      dst[i] = static_cast<float>(c10::Half(bits, c10::Half::from_bits()));
    }
  } else {  // affine: v = q * scale + min
    at::Tensor q = s.stored == "uint8" ? at::empty(s.shape, at::kByte) : at::empty(s.shape, at::kInt);
    for (int64_t i = 0; i < s.count; ++i) {
      if (s.stored == "uint8") {
        q.data_ptr<uint8_t>()[i] = p[i];
      } else {
        uint16_t v;
        std::memcpy(&v, p + 2 * i, 2);
        q.data_ptr<int32_t>()[i] = v;
      }
    }
    t = (q.to(at::kDouble) * s.scale + s.min).to(out);
  }
  return t;
}

}  // namespace

std::map<std::string, at::Tensor> read_weights(const nlohmann::ordered_json& manifest,
                                               const std::string& model_json) {
  std::map<std::string, at::Tensor> weights;
  if (!manifest.is_array()) fail(model_json, "'weightsManifest' is missing or not a list");
  const std::filesystem::path dir = std::filesystem::path(model_json).parent_path();
  for (size_t g = 0; g < manifest.size(); ++g) {
    const auto& group = manifest[g];
    if (!group.is_object() || !group.contains("paths") || !group.contains("weights"))
      fail(model_json, "weightsManifest group " + std::to_string(g) + " lacks 'paths' or 'weights'");
    std::vector<uint8_t> bytes;
    std::string shards;
    for (const auto& p : group["paths"]) {
      const std::string path = (dir / p.get<std::string>()).string();
      const std::vector<uint8_t> shard = read_file(path, model_json);
      bytes.insert(bytes.end(), shard.begin(), shard.end());
      shards += (shards.empty() ? "'" : ", '") + path + "'";
    }
    std::vector<WeightSpec> specs;
    size_t expected = 0;
    for (const auto& w : group["weights"]) {
      specs.push_back(parse_spec(w, model_json));
      expected += specs.back().count * dtype_bytes(specs.back().stored);
    }
    if (bytes.size() != expected)
      throw Error(ErrorCode::kModel, "weight shard " + shards + " holds " + std::to_string(bytes.size()) +
                                         " bytes, but '" + model_json + "' (group " + std::to_string(g) +
                                         ") expects " + std::to_string(expected) +
                                         ": truncated or not this model's weights");
    size_t offset = 0;
    for (const WeightSpec& s : specs) {
      weights[s.name] = decode(s, bytes.data() + offset);
      offset += s.count * dtype_bytes(s.stored);
    }
  }
  return weights;
}

}  // namespace reenact::pose::detail
