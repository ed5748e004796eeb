// GraphModel: runs a TF.js graph model (model.json + .bin weight shards, as written by
// tensorflowjs_converter) on ATen, op for op as TF.js executes it. Used for the BlazePose detector,
// BlazePose lite/full/heavy landmark models, MoveNet and the RVM matting model (pose/detail/graph_ops.h
// lists the ops; RVM's tf.cond branches run as TF's Switch/Merge with dead values).
//
// Inputs and outputs are exactly what TF.js's GraphModel.execute takes and returns: inputs NHWC in
// signature input order (float32 images, int32 for MoveNet), outputs in signature output order
// (the order of `signature.outputs` in model.json), each with its TF shape.
//
// State: none per call; the weights are converted once at load (float16 → float32, conv filters
// to OIHW channels-last). run() is const and may be called from several threads.
// Heavy resources: the weights (BlazePose heavy: 55 MB as float32).
//
//   pose::GraphModel model = pose::GraphModel::load("models/.../blazepose-full.json");
//   std::vector<pose::HostTensor> out = model.run({pose::HostTensor::floats({1,256,256,3}, rgb01)});
//
// The torch-facing run (at::Tensor in and out, no copies) is in pose/detail/graph_model_torch.h.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace reenact::pose {

namespace detail {
class GraphPlan;
}

enum class TensorType { kFloat32, kInt32 };

// A named graph input or output as declared by the model's signature. shape: -1 = any size.
struct TensorSpec {
  std::string name;  // input: placeholder node name ("input_1"); output: signature key ("ld_3d")
  TensorType type = TensorType::kFloat32;
  std::vector<int64_t> shape;
};

// A dense C-order host tensor for the torch-free API; only the vector matching `type` is used.
struct HostTensor {
  TensorType type = TensorType::kFloat32;
  std::vector<int64_t> shape;
  std::vector<float> floats;
  std::vector<int32_t> ints;

  static HostTensor from_floats(std::vector<int64_t> shape, std::vector<float> values);
  static HostTensor from_ints(std::vector<int64_t> shape, std::vector<int32_t> values);
  int64_t size() const;  // number of elements
};

class GraphModel {
 public:
  // Reads model.json and its weight shards (paths relative to the json's folder). Error(kModel)
  // naming the file and the node/weight for malformed JSON, an unknown op, a missing weight, a
  // shard of the wrong size or an unsupported attribute; Error(kInput) if the file is missing.
  static GraphModel load(const std::string& model_json);

  GraphModel(GraphModel&&) noexcept;
  GraphModel& operator=(GraphModel&&) noexcept;
  ~GraphModel();

  const std::vector<TensorSpec>& inputs() const;
  const std::vector<TensorSpec>& outputs() const;
  std::vector<std::string> input_names() const;
  std::vector<std::string> output_names() const;
  const std::string& path() const;  // the model.json it was loaded from

  // One inference. Error(kInput) for a wrong input count, type or shape; Error(kModel) naming the
  // node if an op fails on these inputs.
  std::vector<HostTensor> run(const std::vector<HostTensor>& inputs) const;

  const detail::GraphPlan& plan() const { return *plan_; }

 private:
  explicit GraphModel(std::unique_ptr<detail::GraphPlan> plan);
  std::unique_ptr<detail::GraphPlan> plan_;
};

}  // namespace reenact::pose
