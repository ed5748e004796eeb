// The torch-facing entry of GraphModel, for reenact_pose's own .cpp files (it costs an ATen
// include). Inputs: NHWC CPU tensors, float32 (int32 for MoveNet), in GraphModel::inputs() order.
// Outputs: contiguous CPU tensors with TF's shapes, in GraphModel::outputs() order. No host copies.
//
//   std::vector<at::Tensor> out = pose::detail::run(model, {image_nhwc});
#pragma once

#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "pose/graph_model.h"

namespace reenact::pose::detail {

std::vector<at::Tensor> run(const GraphModel& model, const std::vector<at::Tensor>& inputs);

// Intermediate activations (NCHW) of named nodes, differentiable with respect to the input
// ([N, H, W, C] float32): for feature losses (appearance/perceptual_loss.h). See GraphPlan::features.
std::vector<at::Tensor> features(const GraphModel& model, const at::Tensor& input, const std::vector<std::string>& nodes);

}  // namespace reenact::pose::detail
