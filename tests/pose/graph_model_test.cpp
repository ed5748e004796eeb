// GraphModel against TF.js's own execution of the six pose graphs (references from
// scripts/tfjs/reference.js, TF.js 4.22 CPU backend), its error paths, and hand-computed checks of
// the two ops whose TF semantics differ from torch's defaults (SAME padding, DepthToSpace).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>

#include "io/core/error.h"
#include "io/npz.h"
#include "pose/detail/graph_attr.h"
#include "pose/graph_model.h"
#include "tests/support/test_support.h"

namespace reenact::pose {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

const fs::path kRoot = REENACT_SOURCE_DIR;
const fs::path kModels = kRoot / "models" / "human-models" / "models";
const fs::path kData = kRoot / "tests" / "pose" / "data";

std::string model_json(const std::string& name) { return (kModels / (name + ".json")).string(); }

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) ADD_FAILURE() << "missing file " << p;
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

io::NpyArray read_npy(const fs::path& p) { return io::parse_npy(read_bytes(p), p.string()); }

// Loading costs ~0.1-0.5 s per model; share one per model across tests.
const GraphModel& cached_model(const std::string& name) {
  static std::map<std::string, std::unique_ptr<GraphModel>> models;
  auto& m = models[name];
  if (!m) m = std::make_unique<GraphModel>(GraphModel::load(model_json(name)));
  return *m;
}

struct ModelCase {
  const char* name;
  int64_t size;
  enum { kMinusOneToOne, kUnit, kInt } input;
};

// The model input from the stored RGB bytes, computed as reference.js computes it (float32).
HostTensor make_input(const ModelCase& mc, const std::string& image) {
  const io::NpyArray bytes =
      read_npy(kData / ("input_" + image + "_" + std::to_string(mc.size) + ".npy"));
  const std::vector<int64_t> shape{1, mc.size, mc.size, 3};
  EXPECT_EQ(bytes.shape, shape);
  if (mc.input == ModelCase::kInt) return HostTensor::from_ints(shape, {bytes.data.begin(), bytes.data.end()});
  std::vector<float> f(bytes.data.size());
  for (size_t i = 0; i < f.size(); ++i)
    f[i] = mc.input == ModelCase::kUnit ? bytes.data[i] / 255.0f : bytes.data[i] / 127.5f - 1.0f;
  return HostTensor::from_floats(shape, std::move(f));
}

// reference.js keeps every 4th heatmap and every 8th segmentation row/column.
int64_t stored_stride(const std::string& output) {
  if (output == "activation_heatmap") return 4;
  if (output == "activation_segmentation") return 8;
  return 1;
}

// out[:, ::s, ::s, :] of an NHWC tensor (s = 1: all of it, any rank).
std::vector<float> subsample(const HostTensor& t, int64_t s) {
  if (s == 1) return t.floats;
  std::vector<float> out;
  const int64_t h = t.shape[1], w = t.shape[2], c = t.shape[3];
  for (int64_t y = 0; y < h; y += s)
    for (int64_t x = 0; x < w; x += s)
      for (int64_t k = 0; k < c; ++k) out.push_back(t.floats[(y * w + x) * c + k]);
  return out;
}

// One tolerance for every output. Measured here: <= 3e-5 everywhere, segmentation included
// (blazepose.md saw 3.6e-4 for segmentation on another crop; if a machine's kernels ever get there,
// the cause is the sigmoid's steep middle amplifying float-order differences of large logits).
constexpr double kTolerance = 1e-4;

class GraphModelFaithfulness : public ::testing::TestWithParam<std::tuple<ModelCase, std::string>> {};

TEST_P(GraphModelFaithfulness, EveryOutputMatchesTfjs) {
  const auto& [mc, image] = GetParam();
  const GraphModel& model = cached_model(mc.name);
  const std::vector<HostTensor> outs = model.run({make_input(mc, image)});
  ASSERT_EQ(outs.size(), model.outputs().size());
  for (size_t k = 0; k < outs.size(); ++k) {
    std::string key = model.outputs()[k].name;
    std::replace(key.begin(), key.end(), ':', '_');
    const io::NpyArray ref_npy = read_npy(kData / mc.name / (image + "_" + key + ".npy"));
    const std::vector<float> ref = ref_npy.to_floats();
    const std::vector<float> got = subsample(outs[k], stored_stride(key));
    ASSERT_EQ(got.size(), ref.size()) << key;
    double max_diff = 0, max_ref = 0;
    for (size_t i = 0; i < ref.size(); ++i) {
      max_diff = std::max(max_diff, std::abs(double(got[i]) - ref[i]));
      max_ref = std::max(max_ref, std::abs(double(ref[i])));
    }
    // Probabilities (the sigmoid outputs) are compared on their [0, 1] range: in the no-person crops
    // (basketball centre, vtest) poseflag is 0.02-0.16 and the segmentation max can be 5e-5, where a
    // 4e-5 absolute difference would read as 3e-4 "relative".
    const bool probability = key.rfind("activation_", 0) == 0 || key == "output_poseflag";
    const double rel = max_diff / std::max(max_ref, 1e-30);
    const double checked = probability ? max_diff / std::max(max_ref, 1.0) : rel;
    std::cout << "[faithfulness] " << mc.name << " " << image << " " << key << " max|diff|/max|ref| " << rel
              << " max|diff| " << max_diff << " max|ref| " << max_ref << "\n";
    EXPECT_LE(checked, kTolerance) << mc.name << " " << image << " " << key;
  }
}

const ModelCase kCases[] = {
    {"blazepose-detector", 224, ModelCase::kMinusOneToOne}, {"blazepose-lite", 256, ModelCase::kUnit},
    {"blazepose-full", 256, ModelCase::kUnit},              {"blazepose-heavy", 256, ModelCase::kUnit},
    {"movenet-lightning", 192, ModelCase::kInt},            {"movenet-thunder", 256, ModelCase::kInt},
};

INSTANTIATE_TEST_SUITE_P(
    AllModels, GraphModelFaithfulness,
    ::testing::Combine(::testing::ValuesIn(kCases), ::testing::Values("messi", "basketball", "vtest100")),
    [](const auto& info) {
      std::string n = std::string(std::get<0>(info.param).name) + "_" + std::get<1>(info.param);
      std::replace(n.begin(), n.end(), '-', '_');
      return n;
    });

TEST(GraphModel, SignatureNamesAndOrder) {
  const GraphModel& full = cached_model("blazepose-full");
  EXPECT_EQ(full.input_names(), std::vector<std::string>{"input_1"});
  EXPECT_EQ(full.output_names(), (std::vector<std::string>{"output_poseflag", "activation_heatmap", "ld_3d",
                                                           "world_3d", "activation_segmentation"}));
  EXPECT_EQ(cached_model("movenet-thunder").inputs()[0].type, TensorType::kInt32);
}

// ---- error paths: a copy of blazepose-detector, broken one way each ----

struct ModelCopy {
  test::TempDir dir;
  fs::path json = dir.path() / "blazepose-detector.json";
  fs::path bin = dir.path() / "blazepose-detector.bin";
  ModelCopy() {
    fs::copy_file(kModels / "blazepose-detector.json", json);
    fs::copy_file(kModels / "blazepose-detector.bin", bin);
  }
  Json doc() const { return Json::parse(std::ifstream(json)); }
  void write(const Json& j) const { std::ofstream(json) << j.dump(); }
};

void expect_model_error(const std::string& path, const std::vector<std::string>& substrings) {
  try {
    GraphModel::load(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel) << e.what();
    for (const std::string& s : substrings) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

TEST(GraphModelErrors, TruncatedShardIsModelErrorNamingShard) {
  ModelCopy m;
  fs::resize_file(m.bin, fs::file_size(m.bin) - 100);
  expect_model_error(m.json.string(), {m.bin.string(), "expects"});
}

// RVM (Robust Video Matting): recurrent, with tf.cond branches on downsample_ratio (Switch/Merge)
// and dilated depthwise convolutions as SpaceToBatchND/BatchToSpaceND. Two frames of messi5.jpg in a
// row (the second panned by 12 px) from the first's recurrent state, at ratio 1 (no refiner) and 0.5 (the input
// resized and the output refined by the fast guided filter); references from
// scripts/tfjs/rvm_reference.js.
TEST(GraphModelRvm, MattesTwoFramesInARowAsTfjsDoes) {
  const GraphModel& model = cached_model("rvm");
  const fs::path dir = kData / "rvm";
  for (const char* ratio : {"1", "0.5"}) {
    std::map<std::string, HostTensor> state;
    for (const char* name : {"r1i", "r2i", "r3i", "r4i"}) state[name] = HostTensor::from_floats({1, 1, 1, 1}, {0.f});
    for (int frame = 0; frame < 2; ++frame) {
      const io::NpyArray bytes = read_npy(dir / ("input_" + std::to_string(frame) + ".npy"));
      std::vector<float> f(bytes.data.size());
      for (size_t i = 0; i < f.size(); ++i) f[i] = bytes.data[i] / 255.0f;
      std::vector<HostTensor> in;
      for (const TensorSpec& spec : model.inputs()) {
        if (spec.name == "src") in.push_back(HostTensor::from_floats(bytes.shape, f));
        else if (spec.name == "downsample_ratio") in.push_back(HostTensor::from_floats({}, {std::stof(ratio)}));
        else in.push_back(state.at(spec.name));
      }
      const std::vector<HostTensor> outs = model.run(in);
      for (size_t k = 0; k < outs.size(); ++k) {
        const std::string key = model.outputs()[k].name;
        if (key[0] == 'r') state[key.substr(0, 2) + "i"] = outs[k];  // r1o → r1i of the next frame
        const fs::path ref_file = dir / (std::string(ratio) + "_" + std::to_string(frame) + "_" + key + ".npy");
        if (!fs::exists(ref_file)) continue;  // the folder keeps pha of both frames and fgr of the second
        const std::vector<float> ref = read_npy(ref_file).to_floats();
        ASSERT_EQ(outs[k].floats.size(), ref.size()) << key;
        double max_diff = 0;
        for (size_t i = 0; i < ref.size(); ++i) max_diff = std::max(max_diff, std::abs(double(outs[k].floats[i]) - ref[i]));
        std::cout << "[faithfulness] rvm ratio " << ratio << " frame " << frame << " " << key << " max|diff| "
                  << max_diff << "\n";
        EXPECT_LE(max_diff, kTolerance) << "ratio " << ratio << " frame " << frame << " " << key;  // both in [0, 1]
      }
    }
  }
}

TEST(GraphModelErrors, UnknownOpIsModelErrorNamingOpNodeAndFile) {
  ModelCopy m;
  Json j = m.doc();
  std::string victim;
  for (auto& n : j["modelTopology"]["node"])
    if (n["op"] == "DepthToSpace") {
      n["op"] = "FancyOp";
      victim = n["name"].get<std::string>();
      break;
    }
  m.write(j);
  expect_model_error(m.json.string(), {"FancyOp", victim, m.json.string()});
}

TEST(GraphModelErrors, MissingWeightIsModelErrorNamingNode) {
  ModelCopy m;
  Json j = m.doc();
  auto& w = j["weightsManifest"][0]["weights"][5];
  const std::string name = w["name"].get<std::string>();
  w["name"] = name + "_renamed";  // same bytes, but the Const node finds no weight
  m.write(j);
  expect_model_error(m.json.string(), {name, "no weight", m.json.string()});
}

TEST(GraphModelErrors, MalformedJsonIsModelErrorNamingFile) {
  ModelCopy m;
  std::ofstream(m.json) << "{\"modelTopology\": {\"node\": [";
  expect_model_error(m.json.string(), {m.json.string(), "malformed JSON"});
}

TEST(GraphModelErrors, MissingFileIsModelErrorNamingFile) {
  expect_model_error("/nonexistent/model.json", {"/nonexistent/model.json"});
}

TEST(GraphModelErrors, WrongInputShapeIsInputError) {
  const GraphModel& det = cached_model("blazepose-detector");
  try {
    det.run({HostTensor::from_floats({1, 100, 100, 3}, std::vector<float>(30000))});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("[1,100,100,3]"), std::string::npos) << e.what();
  }
}

// ---- hand-computed op semantics on tiny graphs written by the test ----

// A one-op graph x → op(x, filter) with `filter` stored as the manifest says (float16 / uint8).
struct TinyGraph {
  test::TempDir dir;
  Json nodes = Json::array();
  Json weights = Json::array();
  std::vector<uint8_t> bin;

  void placeholder(const std::vector<int64_t>& shape) {
    Json dims = Json::array();
    for (int64_t d : shape) dims.push_back({{"size", std::to_string(d)}});
    nodes.push_back({{"name", "x"}, {"op", "Placeholder"}, {"attr", {{"dtype", {{"type", "DT_FLOAT"}}},
                                                                      {"shape", {{"shape", {{"dim", dims}}}}}}}});
  }
  void const_float16(const std::string& name, const std::vector<int64_t>& shape, const std::vector<float>& v) {
    for (float f : v) {  // exact for the small integers used here
      const uint16_t h = f == 0 ? 0 : static_cast<uint16_t>(((std::ilogb(f) + 15) << 10) |
                                                            static_cast<uint16_t>((f / std::ldexp(1.0f, std::ilogb(f)) - 1) * 1024));
      bin.push_back(h & 0xFF);
      bin.push_back(h >> 8);
    }
    add_const(name, shape, {{"dtype", "float16"}, {"original_dtype", "float32"}});
  }
  void const_uint8(const std::string& name, const std::vector<int64_t>& shape, const std::vector<uint8_t>& q,
                   double scale, double min) {
    bin.insert(bin.end(), q.begin(), q.end());
    add_const(name, shape, {{"dtype", "uint8"}, {"scale", scale}, {"min", min}, {"original_dtype", "float32"}});
  }
  void add_const(const std::string& name, const std::vector<int64_t>& shape, Json quantization) {
    nodes.push_back({{"name", name}, {"op", "Const"}, {"attr", {{"dtype", {{"type", "DT_FLOAT"}}}}}});
    weights.push_back({{"name", name}, {"shape", shape}, {"dtype", "float32"}, {"quantization", quantization}});
  }
  void op(const std::string& op, std::vector<std::string> inputs, Json attr) {
    nodes.push_back({{"name", "y"}, {"op", op}, {"input", inputs}, {"attr", attr}});
  }
  GraphModel load() {
    Json j = {{"format", "graph-model"},
              {"modelTopology", {{"node", nodes}}},
              {"weightsManifest", Json::array({{{"paths", {"w.bin"}}, {"weights", weights}}})}};
    std::ofstream(dir.file("model.json")) << j.dump();
    std::ofstream(dir.file("w.bin"), std::ios::binary).write(reinterpret_cast<const char*>(bin.data()), bin.size());
    return GraphModel::load(dir.file("model.json"));
  }
};

Json ints_attr(std::vector<int64_t> v) {
  Json l = Json::array();
  for (int64_t i : v) l.push_back(std::to_string(i));
  return {{"list", {{"i", l}}}};
}
Json str_attr(const std::string& base64) { return {{"s", base64}}; }
const char* kSame = "U0FNRQ==";  // "SAME"
const char* kNhwc = "TkhXQw==";  // "NHWC"

std::vector<float> iota_floats(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<float>(i);
  return v;
}

// x[r][c] = 4r + c on 4x4, a 3x3 box filter, stride 2, SAME: TF pads 0 rows/cols before and 1
// after. out[0][0] = sum of rows 0..2 x cols 0..2 = 45; [0][1] = rows 0..2 x cols 2..3 = 39;
// [1][0] = rows 2..3 x cols 0..2 = 66; [1][1] = rows 2..3 x cols 2..3 = 50. (Torch's symmetric
// padding=1 would give 10 at [0][0].)
TEST(GraphModelOps, Conv2DSameStride2PadsAfterOnly) {
  TinyGraph g;
  g.placeholder({1, 4, 4, 1});
  g.const_float16("w", {3, 3, 1, 1}, std::vector<float>(9, 1.0f));
  g.op("Conv2D", {"x", "w"}, {{"padding", str_attr(kSame)}, {"strides", ints_attr({1, 2, 2, 1})},
                              {"data_format", str_attr(kNhwc)}});
  const std::vector<HostTensor> out = g.load().run({HostTensor::from_floats({1, 4, 4, 1}, iota_floats(16))});
  EXPECT_EQ(out[0].shape, (std::vector<int64_t>{1, 2, 2, 1}));
  EXPECT_EQ(out[0].floats, (std::vector<float>{45, 39, 66, 50}));
}

// Depthwise 5x5 box (uint8-quantized: q=2, scale 0.5 → 1.0), stride 2 on 4x4: total padding 3 =
// 1 before + 2 after. Window rows: out 0 → -1..3 = 0..3, out 1 → 1..5 = 1..3. Channel 1 = 100 + ch 0.
// [0][0] = all 16 = 120; [0][1] = cols 1..3 = 120 - (0+4+8+12) = 96; [1][0] = rows 1..3 = 120 - 6 = 114;
// [1][1] = rows 1..3 x cols 1..3 = 5+6+7+9+10+11+13+14+15 = 90; channel 1 adds 100 per tap
// (16, 12, 12, 9 taps).
TEST(GraphModelOps, DepthwiseSameStride2Kernel5PadsOneBeforeTwoAfter) {
  TinyGraph g;
  g.placeholder({1, 4, 4, 2});
  g.const_uint8("w", {5, 5, 2, 1}, std::vector<uint8_t>(50, 2), 0.5, 0.0);
  g.op("DepthwiseConv2dNative", {"x", "w"}, {{"padding", str_attr(kSame)}, {"strides", ints_attr({1, 2, 2, 1})}});
  std::vector<float> x(32);
  for (int i = 0; i < 16; ++i) x[2 * i] = static_cast<float>(i), x[2 * i + 1] = 100.0f + i;
  const std::vector<HostTensor> out = g.load().run({HostTensor::from_floats({1, 4, 4, 2}, x)});
  EXPECT_EQ(out[0].shape, (std::vector<int64_t>{1, 2, 2, 2}));
  EXPECT_EQ(out[0].floats, (std::vector<float>{120, 1720, 96, 1296, 114, 1314, 90, 990}));
}

// DCR: input channel (i*2 + j)*C + c → output pixel (2y + i, 2x + j), channel c. H=1, W=2, C_in=4:
// pixel x=0 holds [0,1,2,3], x=1 holds [10,11,12,13] → rows [0,1,10,11] and [2,3,12,13].
// (pixel_shuffle's CRD order would give the same here only for C=1; see the C=2 case below.)
TEST(GraphModelOps, DepthToSpaceIsDcr) {
  {
    TinyGraph g;
    g.placeholder({1, 1, 2, 4});
    g.op("DepthToSpace", {"x"}, {{"block_size", {{"i", "2"}}}, {"data_format", str_attr(kNhwc)}});
    const auto out = g.load().run({HostTensor::from_floats({1, 1, 2, 4}, {0, 1, 2, 3, 10, 11, 12, 13})});
    EXPECT_EQ(out[0].shape, (std::vector<int64_t>{1, 2, 4, 1}));
    EXPECT_EQ(out[0].floats, (std::vector<float>{0, 1, 10, 11, 2, 3, 12, 13}));
  }
  {  // C_out = 2: channel (i*2 + j)*2 + c; CRD would read c*4 + i*2 + j → [0,4,1,5,2,6,3,7].
    TinyGraph g;
    g.placeholder({1, 1, 1, 8});
    g.op("DepthToSpace", {"x"}, {{"block_size", {{"i", "2"}}}, {"data_format", str_attr(kNhwc)}});
    const auto out = g.load().run({HostTensor::from_floats({1, 1, 1, 8}, iota_floats(8))});
    EXPECT_EQ(out[0].shape, (std::vector<int64_t>{1, 2, 2, 2}));
    EXPECT_EQ(out[0].floats, (std::vector<float>{0, 1, 2, 3, 4, 5, 6, 7}));
  }
}

// The file order is not trusted: the same one-op graph with the op listed before its inputs.
TEST(GraphModelOps, NodesOutOfOrderAreSorted) {
  TinyGraph g;
  g.op("DepthToSpace", {"x"}, {{"block_size", {{"i", "2"}}}});
  g.placeholder({1, 1, 1, 4});
  const auto out = g.load().run({HostTensor::from_floats({1, 1, 1, 4}, {1, 2, 3, 4})});
  EXPECT_EQ(out[0].floats, (std::vector<float>{1, 2, 3, 4}));
}

}  // namespace
}  // namespace reenact::pose

// base64 of long attribute strings (a fuzzing finding: the decoder's bit buffer grew without bound,
// a signed overflow after 6 characters, undefined behaviour — the seeds' own models triggered it).
TEST(GraphModel, Base64DecodesLongStringsExactly) {
  std::string bytes;
  for (int i = 0; i < 3000; ++i) bytes.push_back(static_cast<char>((i * 37 + 11) & 0xFF));
  const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string text;  // encoded here independently
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint8_t(bytes[i]) << 16) | (i + 1 < bytes.size() ? uint8_t(bytes[i + 1]) << 8 : 0) |
                       (i + 2 < bytes.size() ? uint8_t(bytes[i + 2]) : 0);
    text += a[(n >> 18) & 63], text += a[(n >> 12) & 63];
    text += i + 1 < bytes.size() ? a[(n >> 6) & 63] : '=';
    text += i + 2 < bytes.size() ? a[n & 63] : '=';
  }
  EXPECT_EQ(reenact::pose::detail::base64_decode(text), bytes);
}
