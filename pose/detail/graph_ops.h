// The ops of the TF.js graph runner. Each model.json node becomes one Op, built once at load
// (constants such as conv filters are converted there) and run per call.
//
// Layout: TF tensors are NHWC. A 4-D float activation produced by a conv-like op is kept as a
// torch NCHW tensor in channels-last memory (Value::nchw = true), whose bytes are exactly the NHWC
// tensor's, so switching views is free (tf_view / nchw_view). Ops whose constants use TF axis
// numbers (Reshape, Shape, StridedSlice, Pack, ConcatV2, GatherNd, ...) work on the TF view.
//
// Ops used by the six pose models (blazepose detector/lite/full/heavy, movenet lightning/thunder)
// and the RVM matting model:
//   conv-like (graph_ops_conv.cpp): Conv2D, _FusedConv2D, DepthwiseConv2dNative,
//     FusedDepthwiseConv2dNative, MaxPool, AvgPool, Pad, ResizeBilinear, DepthToSpace,
//     SpaceToBatchND, BatchToSpaceND
//   tensor (graph_ops_tensor.cpp): Identity, Add, AddV2, Sub, Mul, RealDiv, FloorDiv, FloorMod,
//     SquaredDifference, Maximum, Minimum, Equal, Relu, Relu6, Sigmoid, Tanh, Sqrt, Square, Cast,
//     Reshape, Shape, StridedSlice, Slice, Pack, Unpack, ConcatV2, Split, SplitV, ExpandDims,
//     Squeeze, BroadcastTo, Mean, ArgMax, GatherNd
//   control flow (graph_ops_control.cpp): Switch, Merge — TF's v1 conditionals. The branch not
//     taken carries "dead" values: a step with a dead input is skipped and its outputs are dead,
//     except Merge, which forwards its live input (as TF's executor does).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "pose/detail/graph_attr.h"

namespace reenact::pose::detail {

struct Value {
  at::Tensor t;
  bool nchw = false;  // t is the NCHW (channels-last) view of a TF NHWC tensor
  bool dead = false;  // on the untaken side of a Switch: no tensor
};

at::Tensor tf_view(const Value& v);     // the tensor with TF's axis order (a view, no copy)
at::Tensor nchw_view(const Value& v);   // 4-D only: NCHW view; channels-last if v is contiguous NHWC
Value from_tf(at::Tensor t);            // a TF-order result; 4-D float becomes an NCHW view
Value from_nchw(at::Tensor t);

// An activation fused into the producing op (TF.js fused_ops, or a following Relu/Relu6 node).
enum class Activation { kNone, kRelu, kRelu6, kSigmoid };
void apply_activation_(at::Tensor& t, Activation act);

class Op {
 public:
  virtual ~Op() = default;
  // in: one Value per node input; returns one Value per node output.
  virtual std::vector<Value> run(const std::vector<const Value*>& in) const = 0;
  virtual int num_outputs() const { return 1; }
  // Merge: runs with dead inputs (every other op is skipped and its outputs are dead).
  virtual bool takes_dead_inputs() const { return false; }
  // Fuses a following elementwise activation; false if this op cannot.
  virtual bool fuse_activation(Activation act) { return false; }
  // Pad: its zero padding {top, bottom, left, right} if it pads only H and W of a 4-D tensor.
  virtual bool spatial_padding(std::array<int64_t, 4>* pads) const { return false; }
  // Conv: takes over a preceding zero Pad when its own padding is VALID; false if it cannot.
  virtual bool absorb_padding(const std::array<int64_t, 4>& pads) { return false; }
};

// What an op factory sees at load: the node and the constants among its inputs.
struct OpContext {
  const NodeDef& node;
  std::vector<const at::Tensor*> constants;  // per input: the Const tensor, or nullptr

  const at::Tensor& constant(size_t input, const char* role) const;  // Error(kModel) if not a Const
  std::vector<int64_t> constant_ints(size_t input, const char* role) const;
};

// Error(kModel) "unknown op" naming node and file when the op is not supported.
std::unique_ptr<Op> make_op(const OpContext& ctx);

// Factories by role; each returns nullptr when it does not know the op.
std::unique_ptr<Op> make_conv_op(const OpContext& ctx);
std::unique_ptr<Op> make_tensor_op(const OpContext& ctx);
std::unique_ptr<Op> make_control_op(const OpContext& ctx);

// TF "SAME" padding along one axis: {before, after}, after = total - before (asymmetric for stride 2).
std::pair<int64_t, int64_t> same_padding(int64_t in, int64_t kernel, int64_t stride, int64_t dilation);

}  // namespace reenact::pose::detail
