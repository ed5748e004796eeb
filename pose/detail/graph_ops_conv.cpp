// Conv-like ops of the graph runner: convolutions (plain, fused, depthwise), pooling, padding,
// resizing and DepthToSpace. They read and write 4-D float activations as NCHW channels-last views.
#include <ATen/ATen.h>

#include <array>
#include <cmath>
#include <limits>

#include "io/core/error.h"
#include "pose/detail/graph_ops.h"

namespace reenact::pose::detail {

namespace {

[[noreturn]] void fail(const NodeDef& node, const std::string& what) {
  throw Error(ErrorCode::kModel, node.where(what));
}

// TF 4-D attributes [1, h, w, 1] (NHWC) → {h, w}.
std::pair<int64_t, int64_t> spatial_pair(const NodeDef& node, const std::string& key, int64_t fallback) {
  const std::vector<int64_t> v = node.attr_ints(key);
  if (v.empty()) return {fallback, fallback};
  if (v.size() != 4 || v[0] != 1 || v[3] != 1) fail(node, "attribute '" + key + "' must be [1, h, w, 1]");
  return {v[1], v[2]};
}

void require_nhwc(const NodeDef& node) {
  const std::string format = node.attr_string("data_format", "NHWC");
  if (format != "NHWC") fail(node, "data_format '" + format + "' is not supported (only NHWC)");
}

// Padding of a window op: SAME (TF's, possibly asymmetric), VALID, or EXPLICIT.
struct WindowPadding {
  enum class Kind { kSame, kValid, kExplicit } kind = Kind::kValid;
  int64_t top = 0, bottom = 0, left = 0, right = 0;  // kExplicit only

  static WindowPadding parse(const NodeDef& node) {
    WindowPadding p;
    const std::string s = node.attr_string("padding", "VALID");
    if (s == "SAME") {
      p.kind = Kind::kSame;
    } else if (s == "VALID") {
      p.kind = Kind::kValid;
    } else if (s == "EXPLICIT") {
      p.kind = Kind::kExplicit;
      const std::vector<int64_t> e = node.attr_ints("explicit_paddings");
      if (e.size() != 8 || e[0] || e[1] || e[6] || e[7])
        fail(node, "explicit_paddings must pad only H and W (8 values)");
      p.top = e[2], p.bottom = e[3], p.left = e[4], p.right = e[5];
    } else {
      fail(node, "padding '" + s + "' is not supported");
    }
    return p;
  }

  // {top, bottom, left, right} for an input of h x w.
  std::array<int64_t, 4> resolve(int64_t h, int64_t w, std::pair<int64_t, int64_t> k,
                                 std::pair<int64_t, int64_t> s, std::pair<int64_t, int64_t> d) const {
    if (kind == Kind::kValid) return {0, 0, 0, 0};
    if (kind == Kind::kExplicit) return {top, bottom, left, right};
    const auto [t, b] = same_padding(h, k.first, s.first, d.first);
    const auto [l, r] = same_padding(w, k.second, s.second, d.second);
    return {t, b, l, r};
  }
};

// Pads H and W of an NCHW channels-last activation by padding its NHWC view, which keeps the
// result channels-last (torch's constant_pad_nd on the NCHW view may return NCHW-contiguous).
at::Tensor pad_hw(const at::Tensor& x, const std::array<int64_t, 4>& p, double value) {
  at::Tensor nhwc = x.permute({0, 2, 3, 1});
  return at::constant_pad_nd(nhwc, {0, 0, p[2], p[3], p[0], p[1]}, value).permute({0, 3, 1, 2});
}

Activation parse_activation(const NodeDef& node, const std::string& name) {
  if (name == "Relu") return Activation::kRelu;
  if (name == "Relu6") return Activation::kRelu6;
  if (name == "Sigmoid") return Activation::kSigmoid;
  fail(node, "fused activation '" + name + "' is not supported (BiasAdd, Relu, Relu6, Sigmoid are)");
}

// Conv2D, _FusedConv2D, DepthwiseConv2dNative, FusedDepthwiseConv2dNative.
class ConvOp : public Op {
 public:
  ConvOp(const OpContext& ctx, bool depthwise, bool fused) : node_(ctx.node) {
    require_nhwc(node_);
    const at::Tensor& filter = ctx.constant(1, "filter");
    if (filter.dim() != 4) fail(node_, "filter must be 4-D, got " + std::to_string(filter.dim()) + "-D");
    kernel_ = {filter.size(0), filter.size(1)};
    if (depthwise) {  // [kh, kw, Cin, mult] → [Cin*mult, 1, kh, kw]: output channel c*mult + m
      in_channels_ = filter.size(2);
      groups_ = filter.size(2);
      weight_ = filter.permute({2, 3, 0, 1}).reshape({filter.size(2) * filter.size(3), 1, kernel_.first,
                                                      kernel_.second});
    } else {  // HWIO → OIHW
      in_channels_ = filter.size(2);
      weight_ = filter.permute({3, 2, 0, 1});
    }
    weight_ = weight_.contiguous(at::MemoryFormat::ChannelsLast);
    strides_ = spatial_pair(node_, "strides", 1);
    dilations_ = spatial_pair(node_, "dilations", 1);
    padding_ = WindowPadding::parse(node_);
    if (fused) parse_fused(ctx);
  }

  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = nchw_view(*in[0]);
    if (x.size(1) != in_channels_)
      fail(node_, "input has " + std::to_string(x.size(1)) + " channels, filter expects " +
                      std::to_string(in_channels_));
    std::array<int64_t, 4> p = padding_.resolve(x.size(2), x.size(3), kernel_, strides_, dilations_);
    if (p[0] != p[1] || p[2] != p[3]) {  // asymmetric SAME: torch's padding= can't express it
      x = pad_hw(x, p, 0.0);
      p = {0, 0, 0, 0};
    }
    at::Tensor y = at::conv2d(x, weight_, bias_, {strides_.first, strides_.second}, {p[0], p[2]},
                              {dilations_.first, dilations_.second}, groups_);
    apply_activation_(y, activation_);
    return {from_nchw(y)};
  }

  bool fuse_activation(Activation act) override {
    if (activation_ != Activation::kNone) return false;
    activation_ = act;
    return true;
  }

  // Pad + VALID conv = conv with explicit padding, without the padded copy.
  bool absorb_padding(const std::array<int64_t, 4>& p) override {
    if (padding_.kind != WindowPadding::Kind::kValid) return false;
    padding_.kind = WindowPadding::Kind::kExplicit;
    padding_.top = p[0], padding_.bottom = p[1], padding_.left = p[2], padding_.right = p[3];
    return true;
  }

 private:
  void parse_fused(const OpContext& ctx) {
    const std::vector<std::string> ops = node_.attr_strings("fused_ops");
    if (ops.empty() || ops[0] != "BiasAdd")
      fail(node_, "fused_ops must start with BiasAdd (FusedBatchNorm is not supported)");
    if (ops.size() > 2) fail(node_, "more than one fused activation");
    if (ops.size() == 2) activation_ = parse_activation(node_, ops[1]);
    bias_ = ctx.constant(2, "bias").reshape({-1}).contiguous();
    if (bias_.size(0) != weight_.size(0))
      fail(node_, "bias has " + std::to_string(bias_.size(0)) + " values for " +
                      std::to_string(weight_.size(0)) + " output channels");
  }

  NodeDef node_;
  at::Tensor weight_;  // OIHW channels-last
  at::Tensor bias_;    // [O] or undefined
  int64_t groups_ = 1;
  int64_t in_channels_ = 0;
  std::pair<int64_t, int64_t> kernel_, strides_, dilations_;
  WindowPadding padding_;
  Activation activation_ = Activation::kNone;
};

// MaxPool and AvgPool: window, strides and padding from the node's attributes.
class PoolOp : public Op {
 protected:
  explicit PoolOp(const OpContext& ctx) : node_(ctx.node) {
    require_nhwc(node_);
    kernel_ = spatial_pair(node_, "ksize", 1);
    strides_ = spatial_pair(node_, "strides", 1);
    padding_ = WindowPadding::parse(node_);
  }
  std::array<int64_t, 4> padding_of(const at::Tensor& x) const {
    return padding_.resolve(x.size(2), x.size(3), kernel_, strides_, {1, 1});
  }
  std::vector<int64_t> kernel() const { return {kernel_.first, kernel_.second}; }
  std::vector<int64_t> strides() const { return {strides_.first, strides_.second}; }

  NodeDef node_;
  std::pair<int64_t, int64_t> kernel_, strides_;
  WindowPadding padding_;
};

class MaxPoolOp : public PoolOp {
 public:
  explicit MaxPoolOp(const OpContext& ctx) : PoolOp(ctx) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = nchw_view(*in[0]);
    const std::array<int64_t, 4> p = padding_of(x);
    if (p[0] || p[1] || p[2] || p[3]) x = pad_hw(x, p, -std::numeric_limits<double>::infinity());
    return {from_nchw(at::max_pool2d(x, kernel(), strides()))};
  }
};

// Pad / PadV2 with constant paddings [rank, 2] in TF axis order; heavy pads the channel axis too.
class PadOp : public Op {
 public:
  explicit PadOp(const OpContext& ctx) : node_(ctx.node) {
    const std::vector<int64_t> p = ctx.constant_ints(1, "paddings");
    if (p.size() % 2) fail(node_, "paddings must be [rank, 2]");
    for (size_t i = p.size(); i >= 2; i -= 2) {  // torch lists the last axis first
      pads_.push_back(p[i - 2]);
      pads_.push_back(p[i - 1]);
    }
    if (node_.op == "PadV2") value_ = ctx.constant(2, "constant_values").item<double>();
  }
  bool spatial_padding(std::array<int64_t, 4>* p) const override {
    // pads_ = {c0, c1, w0, w1, h0, h1, n0, n1} for a 4-D input
    if (pads_.size() != 8 || value_ != 0.0 || pads_[0] || pads_[1] || pads_[6] || pads_[7]) return false;
    *p = {pads_[4], pads_[5], pads_[2], pads_[3]};
    return true;
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    if (static_cast<size_t>(x.dim()) * 2 != pads_.size())
      fail(node_, "paddings are for rank " + std::to_string(pads_.size() / 2) + ", input has rank " +
                      std::to_string(x.dim()));
    return {from_tf(at::constant_pad_nd(x, pads_, value_))};
  }

 private:
  NodeDef node_;
  std::vector<int64_t> pads_;
  double value_ = 0.0;
};

class ResizeBilinearOp : public Op {
 public:
  explicit ResizeBilinearOp(const OpContext& ctx) : node_(ctx.node) {
    if (node_.inputs.size() != 2) fail(node_, "needs 2 inputs (images, size)");
    if (ctx.constants[1]) {  // else computed at run time (RVM: from downsample_ratio)
      size_ = ctx.constant_ints(1, "size");
      if (size_.size() != 2) fail(node_, "size must hold 2 values [h, w]");
    }
    align_corners_ = node_.attr_bool("align_corners");
    // TF's legacy mode (neither flag) has no half-pixel offset and no torch equivalent.
    if (!align_corners_ && !node_.attr_bool("half_pixel_centers"))
      fail(node_, "align_corners=false with half_pixel_centers=false is not supported");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = nchw_view(*in[0]);
    std::vector<int64_t> size = size_;
    if (size.empty()) {
      const at::Tensor s = in[1]->t.to(at::kLong).contiguous().reshape({-1});
      size.assign(s.data_ptr<int64_t>(), s.data_ptr<int64_t>() + s.numel());
      if (size.size() != 2 || size[0] < 1 || size[1] < 1) fail(node_, "size must be 2 positive values [h, w]");
    }
    return {from_nchw(at::upsample_bilinear2d(x, size, align_corners_))};
  }

 private:
  NodeDef node_;
  std::vector<int64_t> size_;  // empty: from the second input
  bool align_corners_ = false;
};

// AvgPool: TF averages over the window's pixels inside the image (SAME padding is not counted).
class AvgPoolOp : public PoolOp {
 public:
  explicit AvgPoolOp(const OpContext& ctx) : PoolOp(ctx) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    at::Tensor x = nchw_view(*in[0]);
    const std::array<int64_t, 4> p = padding_of(x);
    if (!(p[0] || p[1] || p[2] || p[3])) return {from_nchw(at::avg_pool2d(x, kernel(), strides()))};
    // Sum over the zero-padded window ÷ the number of real pixels in it.
    const at::Tensor ones = at::ones({1, 1, x.size(2), x.size(3)}, x.options());
    const at::Tensor sum = at::avg_pool2d(pad_hw(x, p, 0.0), kernel(), strides());
    const at::Tensor count = at::avg_pool2d(at::constant_pad_nd(ones, {p[2], p[3], p[0], p[1]}, 0.0), kernel(), strides());
    return {from_nchw((sum / count).contiguous(at::MemoryFormat::ChannelsLast))};
  }
};

// SpaceToBatchND / BatchToSpaceND on [B, H, W, C] with a 2-D block: how TF writes a dilated
// depthwise convolution (pad, fold the dilation into the batch, convolve, unfold, crop).
class SpaceBatchOp : public Op {
 public:
  SpaceBatchOp(const OpContext& ctx, bool to_batch) : node_(ctx.node), to_batch_(to_batch) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    const at::Tensor bt = in[1]->t.to(at::kLong).contiguous().reshape({-1});
    const at::Tensor pt = in[2]->t.to(at::kLong).contiguous().reshape({-1});
    if (x.dim() != 4 || bt.numel() != 2 || pt.numel() != 4)
      fail(node_, "only 4-D input with a 2-D block and [2, 2] paddings/crops is supported");
    const int64_t bh = bt.data_ptr<int64_t>()[0], bw = bt.data_ptr<int64_t>()[1];
    const int64_t* p = pt.data_ptr<int64_t>();  // {top, bottom, left, right}
    if (bh < 1 || bw < 1 || p[0] < 0 || p[1] < 0 || p[2] < 0 || p[3] < 0) fail(node_, "bad block or padding");
    const int64_t b = x.size(0), h = x.size(1), w = x.size(2), c = x.size(3);
    if (to_batch_) {
      const at::Tensor padded = at::constant_pad_nd(x, {0, 0, p[2], p[3], p[0], p[1]}, 0.0);
      const int64_t hp = h + p[0] + p[1], wp = w + p[2] + p[3];
      if (hp % bh || wp % bw) fail(node_, "the padded size is not a multiple of the block");
      at::Tensor y = padded.reshape({b, hp / bh, bh, wp / bw, bw, c}).permute({2, 4, 0, 1, 3, 5});
      return {from_tf(y.reshape({bh * bw * b, hp / bh, wp / bw, c}))};
    }
    if (b % (bh * bw)) fail(node_, "the batch is not a multiple of the block");
    const int64_t n = b / (bh * bw);
    at::Tensor y = x.reshape({bh, bw, n, h, w, c}).permute({2, 3, 0, 4, 1, 5}).reshape({n, h * bh, w * bw, c});
    if (p[0] + p[1] > h * bh || p[2] + p[3] > w * bw) fail(node_, "crops exceed the output");
    y = y.slice(1, p[0], h * bh - p[1]).slice(2, p[2], w * bw - p[3]);
    return {from_tf(y.contiguous())};
  }

 private:
  NodeDef node_;
  bool to_batch_;
};

// TF's DepthToSpace is DCR: input channel (i*bs + j)*C + c goes to pixel (y*bs + i, x*bs + j),
// channel c. (torch's pixel_shuffle is CRD and would be wrong.)
class DepthToSpaceOp : public Op {
 public:
  explicit DepthToSpaceOp(const OpContext& ctx) : node_(ctx.node) {
    require_nhwc(node_);
    block_ = node_.attr_int("block_size", 0);
    if (block_ < 1) fail(node_, "block_size must be >= 1");
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor x = tf_view(*in[0]);
    if (x.dim() != 4 || x.size(3) % (block_ * block_) != 0)
      fail(node_, "input must be 4-D with channels a multiple of block_size^2");
    const int64_t b = x.size(0), h = x.size(1), w = x.size(2), c = x.size(3) / (block_ * block_);
    at::Tensor y = x.reshape({b, h, w, block_, block_, c}).permute({0, 1, 3, 2, 4, 5});
    return {from_tf(y.reshape({b, h * block_, w * block_, c}))};
  }

 private:
  NodeDef node_;
  int64_t block_ = 2;
};

}  // namespace

std::pair<int64_t, int64_t> same_padding(int64_t in, int64_t kernel, int64_t stride, int64_t dilation) {
  const int64_t out = (in + stride - 1) / stride;
  const int64_t total = std::max<int64_t>((out - 1) * stride + (kernel - 1) * dilation + 1 - in, 0);
  return {total / 2, total - total / 2};
}

std::unique_ptr<Op> make_conv_op(const OpContext& ctx) {
  const std::string& op = ctx.node.op;
  if (op == "Conv2D") return std::make_unique<ConvOp>(ctx, false, false);
  if (op == "_FusedConv2D") return std::make_unique<ConvOp>(ctx, false, true);
  if (op == "DepthwiseConv2dNative") return std::make_unique<ConvOp>(ctx, true, false);
  if (op == "FusedDepthwiseConv2dNative") return std::make_unique<ConvOp>(ctx, true, true);
  if (op == "MaxPool") return std::make_unique<MaxPoolOp>(ctx);
  if (op == "Pad" || op == "PadV2") return std::make_unique<PadOp>(ctx);
  if (op == "ResizeBilinear") return std::make_unique<ResizeBilinearOp>(ctx);
  if (op == "DepthToSpace") return std::make_unique<DepthToSpaceOp>(ctx);
  if (op == "AvgPool") return std::make_unique<AvgPoolOp>(ctx);
  if (op == "SpaceToBatchND") return std::make_unique<SpaceBatchOp>(ctx, true);
  if (op == "BatchToSpaceND") return std::make_unique<SpaceBatchOp>(ctx, false);
  return nullptr;
}

}  // namespace reenact::pose::detail
