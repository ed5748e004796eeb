// TF v1 control flow as tf.cond leaves it in a frozen graph (RVM: resize the input and refine
// the output only when downsample_ratio != 1). Switch(data, pred) sends data to output 1 when pred
// holds, else to output 0, the other output dead; Merge forwards whichever input is live.
#include <ATen/ATen.h>

#include "io/core/error.h"
#include "pose/detail/graph_ops.h"

namespace reenact::pose::detail {

namespace {

class SwitchOp : public Op {
 public:
  explicit SwitchOp(const OpContext& ctx) : node_(ctx.node) {
    if (node_.inputs.size() != 2) throw Error(ErrorCode::kModel, node_.where("needs 2 inputs (data, pred)"));
  }
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    const at::Tensor& pred = in[1]->t;
    if (pred.numel() != 1) throw Error(ErrorCode::kModel, node_.where("the predicate must be a scalar"));
    const bool taken = pred.to(at::kBool).item<bool>();
    Value dead;
    dead.dead = true;
    return taken ? std::vector<Value>{dead, *in[0]} : std::vector<Value>{*in[0], dead};
  }
  int num_outputs() const override { return 2; }

 private:
  NodeDef node_;
};

class MergeOp : public Op {
 public:
  explicit MergeOp(const OpContext& ctx) {}
  std::vector<Value> run(const std::vector<const Value*>& in) const override {
    for (size_t i = 0; i < in.size(); ++i)
      if (!in[i]->dead) return {*in[i], from_tf(at::scalar_tensor(static_cast<int>(i), at::kInt))};
    Value dead;
    dead.dead = true;
    return {dead, dead};
  }
  int num_outputs() const override { return 2; }  // output, value_index
  bool takes_dead_inputs() const override { return true; }
};

}  // namespace

std::unique_ptr<Op> make_control_op(const OpContext& ctx) {
  const std::string& op = ctx.node.op;
  if (op == "Switch") return std::make_unique<SwitchOp>(ctx);
  if (op == "Merge") return std::make_unique<MergeOp>(ctx);
  return nullptr;
}

}  // namespace reenact::pose::detail
