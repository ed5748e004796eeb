// A TF.js graph model (pose/graph_model.h): model JSON (topology + weight manifest) and its weights.
// input = JSON <separator> WEIGHTS; the weights are written as "weights.bin" beside the JSON (the
// seeds' manifests name that file), and the graph is loaded, planned and its weights converted.
#include "pose/graph_model.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_tfjs_model(const uint8_t* data, size_t size) {
  const auto [json, weights] = split(data, size);
  const std::string model = as_named_file(reinterpret_cast<const uint8_t*>(json.data()), json.size(), "model.json");
  as_named_file(reinterpret_cast<const uint8_t*>(weights.data()), weights.size(), "weights.bin");
  expect_only_errors([&] { (void)reenact::pose::GraphModel::load(model); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_tfjs_model)
