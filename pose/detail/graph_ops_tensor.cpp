// Elementwise and shape ops of the graph runner, including MoveNet's int32 post-processing
// (Cast, Unpack, ArgMax, FloorDiv, GatherNd, ...). Shape-like ops work on TF's axis order.
#include <ATen/ATen.h>

#include "io/core/error.h"
#include "pose/detail/graph_ops.h"

namespace reenact::pose::detail {

namespace {

[[noreturn]] void fail(const NodeDef& node, const std::string& what) {
  throw Error(ErrorCode::kModel, node.where(what));
}

std::vector<int64_t> to_ints(const at::Tensor& t) {
  const at::Tensor c = t.to(at::kLong).contiguous().reshape({-1});
  return std::vector<int64_t>(c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + c.numel());
}

int64_t normalize_axis(const NodeDef& node, int64_t axis, int64_t rank) {
  if (axis < -rank || axis >= rank)
    fail(node, "axis " + std::to_string(axis) + " is out of range for rank " + std::to_string(rank));
  return axis < 0 ? axis + rank : axis;
}

// TF's NHWC axis → the same axis of the NCHW view.
constexpr int64_t kTfToNchw[4] = {0, 2, 3, 1};

// A value that broadcasts the same way in NHWC and NCHW order (a scalar or a single element).
bool layout_free(const Value& v) { return !v.nchw && v.t.numel() == 1 && v.t.dim() <= 4; }

enum class Binary { kAdd, kSub, kMul, kRealDiv, kFloorDiv, kFloorMod, kSquaredDifference, kMaximum, kMinimum, kEqual };

class BinaryOp : public Op {
 public:
  BinaryOp(const OpContext& ctx, Binary kind) : node_(ctx.node), kind_(kind) {
    if (node_.inputs.size() != 2) fail(node_, "needs 2 inputs");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const Value& a = *in[0];
    const Value& b = *in[1];
    // Keep the NCHW view when both sides are NCHW or the other side is layout-free.
    const bool nchw = (a.nchw || layout_free(a)) && (b.nchw || layout_free(b)) && (a.nchw || b.nchw);
    const at::Tensor x = nchw || layout_free(a) ? a.t : tf_view(a);
    const at::Tensor y = nchw || layout_free(b) ? b.t : tf_view(b);
    at::Tensor r = compute(x, y);
    apply_activation_(r, activation_);
    return {nchw ? from_nchw(r) : from_tf(r)};
  }
  bool fuse_activation(Activation act) override {
    if (activation_ != Activation::kNone || !r_is_float()) return false;
    activation_ = act;
    return true;
  }

 private:
  bool r_is_float() const { return node_.attr_type("T", "DT_FLOAT") == "DT_FLOAT"; }
  at::Tensor compute(const at::Tensor& x, const at::Tensor& y) const {
    switch (kind_) {
      case Binary::kAdd: return at::add(x, y);
      case Binary::kSub: return at::sub(x, y);
      case Binary::kMul: return at::mul(x, y);
      case Binary::kRealDiv: return at::div(x, y);
      case Binary::kFloorDiv: return at::div(x, y, "floor");
      case Binary::kFloorMod: return at::remainder(x, y);  // the sign of y, as TF's FloorMod
      case Binary::kEqual: return at::eq(x, y);
      case Binary::kSquaredDifference: {
        at::Tensor d = at::sub(x, y);
        return d.mul_(d);
      }
      case Binary::kMaximum: return at::maximum(x, y);
      case Binary::kMinimum: return at::minimum(x, y);
    }
    return {};
  }
  NodeDef node_;
  Binary kind_;
  Activation activation_ = Activation::kNone;
};

enum class Unary { kIdentity, kRelu, kRelu6, kSigmoid, kTanh, kSqrt, kSquare };

class UnaryOp : public Op {
 public:
  UnaryOp(const OpContext& ctx, Unary kind) : kind_(kind) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    Value v = *in[0];
    switch (kind_) {
      case Unary::kIdentity: break;
      case Unary::kRelu: v.t = at::relu(v.t); break;
      case Unary::kRelu6: v.t = at::clamp(v.t, 0.0, 6.0); break;
      case Unary::kSigmoid: v.t = at::sigmoid(v.t); break;
      case Unary::kTanh: v.t = at::tanh(v.t); break;
      case Unary::kSqrt: v.t = at::sqrt(v.t); break;
      case Unary::kSquare: v.t = at::mul(v.t, v.t); break;
    }
    return {v};
  }

 private:
  Unary kind_;
};

class CastOp : public Op {
 public:
  explicit CastOp(const OpContext& ctx) {
    const std::string dst = ctx.node.attr_type("DstT");
    if (dst == "DT_FLOAT") type_ = at::kFloat;
    else if (dst == "DT_INT32") type_ = at::kInt;
    else if (dst == "DT_BOOL") type_ = at::kBool;
    else fail(ctx.node, "cast to '" + dst + "' is not supported");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    Value v = *in[0];
    v.t = v.t.to(type_);  // float → int truncates toward zero, as TF does
    return {v};
  }

 private:
  at::ScalarType type_ = at::kFloat;
};

class ReshapeOp : public Op {
 public:
  explicit ReshapeOp(const OpContext& ctx) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    return {from_tf(tf_view(*in[0]).reshape(to_ints(in[1]->t)))};  // sees NHWC memory order
  }
};

class ShapeOp : public Op {
 public:
  explicit ShapeOp(const OpContext& ctx) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor view = tf_view(*in[0]);  // sizes() points into the tensor: keep it alive
    const at::IntArrayRef sizes = view.sizes();
    std::vector<int32_t> s(sizes.begin(), sizes.end());
    return {from_tf(at::tensor(s, at::kInt))};
  }
};

class StridedSliceOp : public Op {
 public:
  explicit StridedSliceOp(const OpContext& ctx) : node_(ctx.node) {
    begin_mask_ = node_.attr_int("begin_mask");
    end_mask_ = node_.attr_int("end_mask");
    shrink_mask_ = node_.attr_int("shrink_axis_mask");
    if (node_.attr_int("ellipsis_mask") || node_.attr_int("new_axis_mask"))
      fail(node_, "ellipsis_mask / new_axis_mask are not supported");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = tf_view(*in[0]);
    const std::vector<int64_t> begin = to_ints(in[1]->t), end = to_ints(in[2]->t), stride = to_ints(in[3]->t);
    if (begin.size() != end.size() || begin.size() != stride.size() || begin.size() > size_t(x.dim()))
      fail(node_, "begin/end/strides sizes do not match the input rank");
    std::vector<int64_t> shrink;
    for (size_t i = 0; i < begin.size(); ++i) {
      const int64_t n = x.size(static_cast<int64_t>(i));
      if (stride[i] <= 0) fail(node_, "only positive strides are supported");
      int64_t b = (begin_mask_ >> i) & 1 ? 0 : begin[i];
      int64_t e = (end_mask_ >> i) & 1 ? n : end[i];
      if (b < 0) b += n;
      if (e < 0) e += n;
      if ((shrink_mask_ >> i) & 1) {
        if (b < 0 || b >= n) fail(node_, "shrink index out of range");
        e = b + 1;
        shrink.push_back(static_cast<int64_t>(i));
      }
      b = std::clamp<int64_t>(b, 0, n);
      e = std::clamp<int64_t>(e, b, n);
      x = x.slice(static_cast<int64_t>(i), b, e, stride[i]);
    }
    for (auto it = shrink.rbegin(); it != shrink.rend(); ++it) x = x.squeeze(*it);
    return {from_tf(x)};
  }

 private:
  NodeDef node_;
  int64_t begin_mask_ = 0, end_mask_ = 0, shrink_mask_ = 0;
};

class PackOp : public Op {
 public:
  explicit PackOp(const OpContext& ctx) : node_(ctx.node), axis_(ctx.node.attr_int("axis")) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    std::vector<at::Tensor> ts;
    for (const Value* v : in) ts.push_back(tf_view(*v));
    const int64_t axis = normalize_axis(node_, axis_, ts.at(0).dim() + 1);
    return {from_tf(at::stack(ts, axis))};
  }

 private:
  NodeDef node_;
  int64_t axis_;
};

class UnpackOp : public Op {
 public:
  explicit UnpackOp(const OpContext& ctx)
      : node_(ctx.node), axis_(ctx.node.attr_int("axis")), num_(ctx.node.attr_int("num", 1)) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    const int64_t axis = normalize_axis(node_, axis_, x.dim());
    if (x.size(axis) != num_) fail(node_, "axis size differs from num");
    std::vector<Value> out;
    for (const at::Tensor& t : x.unbind(axis)) out.push_back(from_tf(t));
    return out;
  }
  int num_outputs() const override { return static_cast<int>(num_); }

 private:
  NodeDef node_;
  int64_t axis_, num_;
};

class ConcatOp : public Op {
 public:
  explicit ConcatOp(const OpContext& ctx) : node_(ctx.node) {
    if (node_.inputs.size() < 2) fail(node_, "needs at least one tensor and the axis");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const int64_t axis_tf = to_ints(in.back()->t).at(0);
    bool all_nchw = true;
    for (size_t i = 0; i + 1 < in.size(); ++i) all_nchw = all_nchw && in[i]->nchw;
    std::vector<at::Tensor> ts;
    for (size_t i = 0; i + 1 < in.size(); ++i) ts.push_back(all_nchw ? in[i]->t : tf_view(*in[i]));
    const int64_t axis = normalize_axis(node_, axis_tf, ts[0].dim());
    if (all_nchw) {
      return {from_nchw(at::cat(ts, kTfToNchw[axis]))};
    }
    return {from_tf(at::cat(ts, axis))};
  }

 private:
  NodeDef node_;
};

class ExpandDimsOp : public Op {
 public:
  explicit ExpandDimsOp(const OpContext& ctx) : node_(ctx.node) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    const int64_t axis = normalize_axis(node_, to_ints(in[1]->t).at(0), x.dim() + 1);
    return {from_tf(x.unsqueeze(axis))};
  }

 private:
  NodeDef node_;
};

class SqueezeOp : public Op {
 public:
  explicit SqueezeOp(const OpContext& ctx) : node_(ctx.node), dims_(ctx.node.attr_ints("squeeze_dims")) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = tf_view(*in[0]);
    if (dims_.empty()) return {from_tf(x.squeeze())};
    std::vector<int64_t> dims;
    for (int64_t d : dims_) dims.push_back(normalize_axis(node_, d, x.dim()));
    std::sort(dims.rbegin(), dims.rend());
    for (int64_t d : dims) {
      if (x.size(d) != 1) fail(node_, "cannot squeeze axis " + std::to_string(d) + " of size " +
                                          std::to_string(x.size(d)));
      x = x.squeeze(d);
    }
    return {from_tf(x)};
  }

 private:
  NodeDef node_;
  std::vector<int64_t> dims_;
};

class ArgMaxOp : public Op {
 public:
  explicit ArgMaxOp(const OpContext& ctx) : node_(ctx.node) {
    const std::string out = node_.attr_type("output_type", "DT_INT64");
    type_ = out == "DT_INT32" ? at::kInt : at::kLong;
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    const int64_t axis = normalize_axis(node_, to_ints(in[1]->t).at(0), x.dim());
    return {from_tf(at::argmax(x, axis).to(type_))};  // first maximum on ties, like TF
  }

 private:
  NodeDef node_;
  at::ScalarType type_;
};

// GatherNd: indices [..., k] select params[i0..ik-1]; out = indices.shape[:-1] + params.shape[k:].
class GatherNdOp : public Op {
 public:
  explicit GatherNdOp(const OpContext& ctx) : node_(ctx.node) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor params = tf_view(*in[0]).contiguous();
    const at::Tensor indices = tf_view(*in[1]).to(at::kLong);
    const int64_t k = indices.size(-1);
    if (k > params.dim()) fail(node_, "index depth exceeds the params rank");
    std::vector<int64_t> strides(k);
    int64_t stride = 1;
    for (int64_t d = k - 1; d >= 0; --d) {
      strides[d] = stride;
      stride *= params.size(d);
    }
    const at::Tensor lo = at::zeros({k}, at::kLong);
    const at::Tensor hi = at::tensor(std::vector<int64_t>(params.sizes().begin(), params.sizes().begin() + k));
    if ((indices < lo).any().item<bool>() || (indices >= hi).any().item<bool>())
      fail(node_, "index out of range");
    const at::Tensor flat = (indices * at::tensor(strides)).sum(-1).reshape({-1});
    std::vector<int64_t> shape(indices.sizes().begin(), indices.sizes().end() - 1);
    shape.insert(shape.end(), params.sizes().begin() + k, params.sizes().end());
    return {from_tf(params.reshape({stride, -1}).index_select(0, flat).reshape(shape))};
  }

 private:
  NodeDef node_;
};


// Slice(x, begin, size): size -1 = to the end of the axis.
class SliceOp : public Op {
 public:
  explicit SliceOp(const OpContext& ctx) : node_(ctx.node) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = tf_view(*in[0]);
    const std::vector<int64_t> begin = to_ints(in[1]->t), size = to_ints(in[2]->t);
    if (begin.size() != size.size() || begin.size() != static_cast<size_t>(x.dim()))
      fail(node_, "begin and size must have one value per input axis");
    for (size_t i = 0; i < begin.size(); ++i) {
      const int64_t n = x.size(static_cast<int64_t>(i));
      const int64_t b = begin[i], e = size[i] < 0 ? n : b + size[i];
      if (b < 0 || e > n || e < b) fail(node_, "slice out of range on axis " + std::to_string(i));
      x = x.slice(static_cast<int64_t>(i), b, e);
    }
    return {from_tf(x)};
  }

 private:
  NodeDef node_;
};

// Split(axis, x) into num_split equal parts; SplitV(x, sizes, axis), one size may be -1.
class SplitOp : public Op {
 public:
  SplitOp(const OpContext& ctx, bool sized) : node_(ctx.node), sized_(sized), num_(ctx.node.attr_int("num_split", 1)) {
    if (num_ < 1) fail(node_, "num_split must be >= 1");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(sized_ ? *in[0] : *in[1]);
    const int64_t axis = normalize_axis(node_, to_ints((sized_ ? in[2] : in[0])->t).at(0), x.dim());
    std::vector<int64_t> sizes;
    if (sized_) {
      sizes = to_ints(in[1]->t);
      int64_t known = 0, unknown = -1;
      for (size_t i = 0; i < sizes.size(); ++i) {
        if (sizes[i] < 0) unknown = static_cast<int64_t>(i);
        else known += sizes[i];
      }
      if (unknown >= 0) sizes[unknown] = x.size(axis) - known;
    } else {
      if (x.size(axis) % num_) fail(node_, "axis size is not a multiple of num_split");
      sizes.assign(num_, x.size(axis) / num_);
    }
    int64_t total = 0;
    bool negative = false;
    for (int64_t s : sizes) total += s, negative = negative || s < 0;
    if (static_cast<int64_t>(sizes.size()) != num_ || negative || total != x.size(axis))
      fail(node_, "split sizes do not add up to the axis size");
    std::vector<Value> out;
    for (const at::Tensor& t : x.split_with_sizes(sizes, axis)) out.push_back(from_tf(t));
    return out;
  }
  int num_outputs() const override { return static_cast<int>(num_); }

 private:
  NodeDef node_;
  bool sized_;
  int64_t num_;
};

class BroadcastToOp : public Op {
 public:
  explicit BroadcastToOp(const OpContext& ctx) : node_(ctx.node) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    const std::vector<int64_t> shape = to_ints(in[1]->t);
    if (shape.size() < static_cast<size_t>(x.dim())) fail(node_, "the shape has fewer axes than the input");
    for (size_t i = 0; i < static_cast<size_t>(x.dim()); ++i) {
      const int64_t a = x.size(static_cast<int64_t>(i)), b = shape[shape.size() - x.dim() + i];
      if (a != 1 && a != b) fail(node_, "the input does not broadcast to the shape");
    }
    return {from_tf(x.expand(shape).contiguous())};
  }

 private:
  NodeDef node_;
};

class MeanOp : public Op {
 public:
  explicit MeanOp(const OpContext& ctx) : node_(ctx.node), keep_(ctx.node.attr_bool("keep_dims")) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const Value& v = *in[0];
    std::vector<int64_t> axes;
    const int64_t rank = tf_view(v).dim();
    for (int64_t a : to_ints(in[1]->t)) axes.push_back(normalize_axis(node_, a, rank));
    if (v.nchw && keep_) {  // stays NCHW: TF axis → NCHW axis
      for (int64_t& a : axes) a = kTfToNchw[a];
      return {from_nchw(at::mean(v.t, axes, true))};
    }
    return {from_tf(at::mean(tf_view(v), axes, keep_))};
  }

 private:
  NodeDef node_;
  bool keep_;
};

}  // namespace

std::unique_ptr<Op> make_tensor_op(const OpContext& ctx) {
  const std::string& op = ctx.node.op;
  if (op == "AddV2" || op == "Add") return std::make_unique<BinaryOp>(ctx, Binary::kAdd);
  if (op == "Sub") return std::make_unique<BinaryOp>(ctx, Binary::kSub);
  if (op == "Mul") return std::make_unique<BinaryOp>(ctx, Binary::kMul);
  if (op == "RealDiv") return std::make_unique<BinaryOp>(ctx, Binary::kRealDiv);
  if (op == "FloorDiv") return std::make_unique<BinaryOp>(ctx, Binary::kFloorDiv);
  if (op == "FloorMod") return std::make_unique<BinaryOp>(ctx, Binary::kFloorMod);
  if (op == "Equal") return std::make_unique<BinaryOp>(ctx, Binary::kEqual);
  if (op == "SquaredDifference") return std::make_unique<BinaryOp>(ctx, Binary::kSquaredDifference);
  if (op == "Maximum") return std::make_unique<BinaryOp>(ctx, Binary::kMaximum);
  if (op == "Minimum") return std::make_unique<BinaryOp>(ctx, Binary::kMinimum);
  if (op == "Identity") return std::make_unique<UnaryOp>(ctx, Unary::kIdentity);
  if (op == "Relu") return std::make_unique<UnaryOp>(ctx, Unary::kRelu);
  if (op == "Relu6") return std::make_unique<UnaryOp>(ctx, Unary::kRelu6);
  if (op == "Sigmoid") return std::make_unique<UnaryOp>(ctx, Unary::kSigmoid);
  if (op == "Tanh") return std::make_unique<UnaryOp>(ctx, Unary::kTanh);
  if (op == "Sqrt") return std::make_unique<UnaryOp>(ctx, Unary::kSqrt);
  if (op == "Square") return std::make_unique<UnaryOp>(ctx, Unary::kSquare);
  if (op == "Slice") return std::make_unique<SliceOp>(ctx);
  if (op == "Split") return std::make_unique<SplitOp>(ctx, false);
  if (op == "SplitV") return std::make_unique<SplitOp>(ctx, true);
  if (op == "BroadcastTo") return std::make_unique<BroadcastToOp>(ctx);
  if (op == "Mean") return std::make_unique<MeanOp>(ctx);
  if (op == "Cast") return std::make_unique<CastOp>(ctx);
  if (op == "Reshape") return std::make_unique<ReshapeOp>(ctx);
  if (op == "Shape") return std::make_unique<ShapeOp>(ctx);
  if (op == "StridedSlice") return std::make_unique<StridedSliceOp>(ctx);
  if (op == "Pack") return std::make_unique<PackOp>(ctx);
  if (op == "Unpack") return std::make_unique<UnpackOp>(ctx);
  if (op == "ConcatV2") return std::make_unique<ConcatOp>(ctx);
  if (op == "ExpandDims") return std::make_unique<ExpandDimsOp>(ctx);
  if (op == "Squeeze") return std::make_unique<SqueezeOp>(ctx);
  if (op == "ArgMax") return std::make_unique<ArgMaxOp>(ctx);
  if (op == "GatherNd") return std::make_unique<GatherNdOp>(ctx);
  return nullptr;
}

}  // namespace reenact::pose::detail
