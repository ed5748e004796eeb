#include <ATen/ATen.h>

#include "io/core/error.h"
#include "pose/detail/graph_ops.h"

namespace reenact::pose::detail {

at::Tensor tf_view(const Value& v) { return v.nchw ? v.t.permute({0, 2, 3, 1}) : v.t; }

at::Tensor nchw_view(const Value& v) {
  if (v.nchw) return v.t;
  if (v.t.dim() != 4) throw Error(ErrorCode::kInternal, "nchw_view of a " + std::to_string(v.t.dim()) + "-D tensor");
  return v.t.permute({0, 3, 1, 2});
}

Value from_tf(at::Tensor t) {
  if (t.dim() == 4 && t.scalar_type() == at::kFloat) return {t.permute({0, 3, 1, 2}), true};
  return {std::move(t), false};
}

Value from_nchw(at::Tensor t) { return {std::move(t), true}; }

void apply_activation_(at::Tensor& t, Activation act) {
  switch (act) {
    case Activation::kNone: break;
    case Activation::kRelu: t.relu_(); break;
    case Activation::kRelu6: t.clamp_(0.0, 6.0); break;
    case Activation::kSigmoid: t.sigmoid_(); break;
  }
}

const at::Tensor& OpContext::constant(size_t input, const char* role) const {
  if (input >= constants.size())
    throw Error(ErrorCode::kModel, node.where(std::string("missing input ") + std::to_string(input) + " (" + role + ")"));
  if (!constants[input])
    throw Error(ErrorCode::kModel, node.where(std::string("input ") + std::to_string(input) + " (" + role +
                                              ") must be a Const node"));
  return *constants[input];
}

std::vector<int64_t> OpContext::constant_ints(size_t input, const char* role) const {
  const at::Tensor t = constant(input, role).to(at::kLong).contiguous().reshape({-1});
  return std::vector<int64_t>(t.data_ptr<int64_t>(), t.data_ptr<int64_t>() + t.numel());
}

std::unique_ptr<Op> make_op(const OpContext& ctx) {
  if (auto op = make_conv_op(ctx)) return op;
  if (auto op = make_tensor_op(ctx)) return op;
  if (auto op = make_control_op(ctx)) return op;
  throw Error(ErrorCode::kModel, ctx.node.where("unknown op '" + ctx.node.op +
                                                "': the graph runner does not implement it"));
}

}  // namespace reenact::pose::detail
