// GraphPlan: a loaded TF.js graph as a list of steps over numbered value slots, in topological
// order, with constants converted once. Built by load_graph_plan (graph_model_load.cpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "pose/detail/graph_ops.h"
#include "pose/graph_model.h"

namespace reenact::pose::detail {

class GraphPlan {
 public:
  struct Step {
    std::unique_ptr<Op> op;
    std::string name;            // node name and op, for messages
    std::string op_name;
    std::vector<int> inputs;     // slots read
    std::vector<int> outputs;    // slots written
    std::vector<int> release;    // slots whose last reader is this step
  };

  std::string path;
  std::vector<TensorSpec> inputs, outputs;
  std::vector<int> input_slots, output_slots;
  std::vector<Value> initial;  // per slot: the Const tensor, else empty
  std::vector<Step> steps;

  // inputs: NHWC, float32 (int32 for int placeholders), shapes as the signature declares.
  std::vector<at::Tensor> run(const std::vector<at::Tensor>& inputs) const;

  // Intermediate activations of a one-input graph, as NCHW tensors in the order of `nodes`, with
  // autograd recording (gradients flow back to `input`; the weights are constants). Runs the steps
  // only up to the last node asked for, and does not check the input's spatial size (the early
  // layers are fully convolutional). Error(kModel) naming a node the graph does not have.
  // input: [N, H, W, C] float32.
  std::vector<at::Tensor> features(const at::Tensor& input, const std::vector<std::string>& nodes) const;

 private:
  // Runs one step on `slots`, stores its outputs and releases the slots it read last; returns the
  // outputs' values. Error(kModel) naming the node if the op fails.
  std::vector<Value> run_step(const Step& step, std::vector<Value>& slots) const;
};

std::unique_ptr<GraphPlan> load_graph_plan(const std::string& model_json);

}  // namespace reenact::pose::detail
