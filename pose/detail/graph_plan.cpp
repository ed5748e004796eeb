#include "pose/detail/graph_plan.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>

#include "io/core/error.h"
#include "pose/detail/graph_model_torch.h"

namespace reenact::pose::detail {

namespace {

std::string shape_str(at::IntArrayRef s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

std::string shape_str(const std::vector<int64_t>& s) { return shape_str(at::IntArrayRef(s)); }

void check_input(const TensorSpec& spec, const at::Tensor& t, const std::string& file) {
  const at::ScalarType want = spec.type == TensorType::kInt32 ? at::kInt : at::kFloat;
  const char* type_name = spec.type == TensorType::kInt32 ? "int32" : "float32";
  if (!t.defined() || t.scalar_type() != want || t.device().type() != at::kCPU)
    throw Error(ErrorCode::kInput, "'" + file + "': input '" + spec.name + "' must be a " + type_name + " CPU tensor");
  bool ok = spec.shape.empty() || t.dim() == static_cast<int64_t>(spec.shape.size());
  for (size_t i = 0; ok && i < spec.shape.size(); ++i) ok = spec.shape[i] < 0 || spec.shape[i] == t.size(i);
  if (!ok)
    throw Error(ErrorCode::kInput, "'" + file + "': input '" + spec.name + "' has shape " + shape_str(t.sizes()) +
                                       ", the model expects " + shape_str(spec.shape) + " (-1 = any)");
}

}  // namespace

std::vector<at::Tensor> GraphPlan::run(const std::vector<at::Tensor>& in) const {
  c10::InferenceMode guard;
  if (in.size() != inputs.size())
    throw Error(ErrorCode::kInput, "'" + path + "': " + std::to_string(in.size()) + " inputs given, the model takes " +
                                       std::to_string(inputs.size()));
  std::vector<Value> slots = initial;
  for (size_t i = 0; i < in.size(); ++i) {
    check_input(inputs[i], in[i], path);
    if (input_slots[i] >= 0) slots[input_slots[i]] = from_tf(in[i].contiguous());
  }
  for (const Step& step : steps) run_step(step, slots);
  std::vector<at::Tensor> result;
  for (size_t k = 0; k < output_slots.size(); ++k) {
    const Value& v = slots[output_slots[k]];
    if (v.dead)
      throw Error(ErrorCode::kModel, "'" + path + "': output '" + outputs[k].name + "' lies on a branch not taken");
    result.push_back(tf_view(v).contiguous());
  }
  return result;
}

std::vector<Value> GraphPlan::run_step(const Step& step, std::vector<Value>& slots) const {
  std::vector<const Value*> args;
  for (int s : step.inputs) args.push_back(&slots[s]);
  std::vector<Value> out;
  bool dead = false;
  for (const Value* a : args) dead = dead || a->dead;
  try {
    if (dead && !step.op->takes_dead_inputs()) {
      Value d;
      d.dead = true;
      out.assign(step.outputs.size(), d);
    } else {
      out = step.op->run(args);
    }
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, "'" + path + "': node '" + step.name + "' (" + step.op_name +
                                       ") failed: " + e.what_without_backtrace());
  }
  for (size_t k = 0; k < step.outputs.size(); ++k) slots[step.outputs[k]] = out.at(k);  // shared tensors, no copy
  for (int s : step.release) slots[s] = Value{};
  return out;
}

std::vector<at::Tensor> GraphPlan::features(const at::Tensor& input, const std::vector<std::string>& nodes) const {
  if (input_slots.size() != 1 || input_slots[0] < 0)
    throw Error(ErrorCode::kModel, "'" + path + "': features() needs a graph with one input");
  if (!input.defined() || input.scalar_type() != at::kFloat || input.dim() != 4)
    throw Error(ErrorCode::kInput, "'" + path + "': features() takes a [N, H, W, C] float32 tensor");
  // A step's name joins the nodes fused into it with '+'; the step's first output is the last one's.
  std::vector<int> step_of(nodes.size(), -1);
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string& name = steps[i].name;
    for (size_t k = 0; k < nodes.size(); ++k) {
      const std::string& n = nodes[k];
      for (size_t at = name.find(n); at != std::string::npos; at = name.find(n, at + 1)) {
        const bool starts = at == 0 || name[at - 1] == '+';
        const bool ends = at + n.size() == name.size() || name[at + n.size()] == '+';
        if (starts && ends) step_of[k] = static_cast<int>(i);
      }
    }
  }
  int last = -1;
  for (size_t k = 0; k < nodes.size(); ++k) {
    if (step_of[k] < 0) throw Error(ErrorCode::kModel, "'" + path + "' has no node '" + nodes[k] + "'");
    last = std::max(last, step_of[k]);
  }
  std::vector<Value> slots = initial;
  slots[input_slots[0]] = from_tf(input.contiguous());
  std::vector<at::Tensor> result(nodes.size());
  for (int i = 0; i <= last; ++i) {
    const std::vector<Value> out = run_step(steps[i], slots);
    for (size_t k = 0; k < nodes.size(); ++k)
      if (step_of[k] == i) result[k] = nchw_view(out.at(0));
  }
  return result;
}

std::vector<at::Tensor> run(const GraphModel& model, const std::vector<at::Tensor>& inputs) {
  return model.plan().run(inputs);
}

std::vector<at::Tensor> features(const GraphModel& model, const at::Tensor& input, const std::vector<std::string>& nodes) {
  return model.plan().features(input, nodes);
}

}  // namespace reenact::pose::detail
