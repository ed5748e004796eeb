// Builds a GraphPlan from model.json: parse, resolve "name:k" references, keep the nodes the
// signature outputs need, sort them topologically (the file order is not trusted), convert the
// constants once, and fuse an activation node into its only producer.
#include <ATen/ATen.h>

#include <fstream>
#include <map>
#include <sstream>

#include "io/core/error.h"
#include "pose/detail/graph_attr.h"
#include "pose/detail/graph_plan.h"
#include "pose/detail/graph_weights.h"

namespace reenact::pose::detail {

namespace {

using Json = nlohmann::ordered_json;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw Error(ErrorCode::kModel, "'" + file + "': " + what);
}

Json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open the model file");
  std::stringstream text;
  text << in.rdbuf();
  try {
    return Json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("malformed JSON: ") + e.what());
  }
}

TensorType parse_type(const std::string& dtype, const std::string& file, const std::string& name) {
  if (dtype == "DT_FLOAT") return TensorType::kFloat32;
  if (dtype == "DT_INT32") return TensorType::kInt32;
  fail(file, "tensor '" + name + "' has unsupported dtype '" + dtype + "'");
}

// Signature entries {key: {name: "node:0", dtype, tensorShape: {dim: [{size}]}}} in file order.
std::vector<std::pair<TensorSpec, TensorRef>> signature_entries(const Json& entries, const std::string& file,
                                                                bool key_is_name) {
  std::vector<std::pair<TensorSpec, TensorRef>> out;
  for (const auto& [key, v] : entries.items()) {
    try {
      TensorSpec spec;
      const TensorRef ref = parse_tensor_ref(v.at("name").get<std::string>());
      spec.name = key_is_name ? ref.node : key;
      spec.type = parse_type(v.value("dtype", "DT_FLOAT"), file, key);
      if (v.contains("tensorShape") && v["tensorShape"].contains("dim"))
        for (const auto& d : v["tensorShape"]["dim"]) spec.shape.push_back(std::stoll(d.value("size", "-1")));
      out.emplace_back(spec, ref);
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {  // JSON type errors; a dimension that is no integer (found by fuzzing)
      fail(file, "malformed signature entry '" + key + "': " + e.what());
    }
  }
  return out;
}

struct Graph {
  std::vector<NodeDef> nodes;
  std::map<std::string, size_t> index;
};

Graph parse_graph(const Json& doc, const std::string& file) {
  Graph g;
  if (!doc.contains("modelTopology") || !doc["modelTopology"].contains("node") ||
      !doc["modelTopology"]["node"].is_array())
    fail(file, "no 'modelTopology.node' list: not a TF.js graph model");
  for (const auto& n : doc["modelTopology"]["node"]) {
    NodeDef def = parse_node(n, file);
    if (!g.index.emplace(def.name, g.nodes.size()).second) fail(file, "duplicate node name '" + def.name + "'");
    g.nodes.push_back(std::move(def));
  }
  for (const NodeDef& n : g.nodes)
    for (const TensorRef& r : n.inputs)
      if (!g.index.count(r.node)) throw Error(ErrorCode::kModel, n.where("input '" + r.node + "' is not a node"));
  return g;
}

// Depth-first post-order from the outputs: only the needed nodes, each after its inputs.
std::vector<size_t> topo_order(const Graph& g, const std::vector<TensorRef>& outputs, const std::string& file) {
  enum Mark { kNew, kOpen, kDone };
  std::vector<Mark> mark(g.nodes.size(), kNew);
  std::vector<size_t> order;
  for (const TensorRef& out : outputs) {
    std::vector<std::pair<size_t, size_t>> stack{{g.index.at(out.node), 0}};  // node, next input
    while (!stack.empty()) {
      auto& [node, next] = stack.back();
      if (next == 0 && mark[node] == kDone) { stack.pop_back(); continue; }
      mark[node] = kOpen;
      if (next < g.nodes[node].inputs.size()) {
        const size_t in = g.index.at(g.nodes[node].inputs[next++].node);
        if (mark[in] == kOpen) throw Error(ErrorCode::kModel, g.nodes[in].where("the graph has a cycle here"));
        if (mark[in] == kNew) stack.emplace_back(in, 0);
        continue;
      }
      mark[node] = kDone;
      order.push_back(node);
      stack.pop_back();
    }
  }
  return order;
}

bool activation_of(const std::string& op, Activation* act) {
  if (op == "Relu") *act = Activation::kRelu;
  else if (op == "Relu6") *act = Activation::kRelu6;
  else if (op == "Sigmoid") *act = Activation::kSigmoid;
  else return false;
  return true;
}

class PlanBuilder {
 public:
  PlanBuilder(const Graph& g, GraphPlan& plan, std::map<std::string, at::Tensor>& weights)
      : g_(g), plan_(plan), weights_(weights) {}

  void build(const std::vector<size_t>& order, const std::vector<TensorRef>& inputs,
             const std::vector<TensorRef>& outputs) {
    for (size_t n : order) count_uses(n);
    for (const TensorRef& r : outputs) ++uses_[{r.node, r.index}];
    for (size_t n : order) add_node(g_.nodes[n]);
    for (const TensorRef& r : outputs) plan_.output_slots.push_back(slot_of(g_.nodes[g_.index.at(r.node)], r));
    for (const TensorRef& r : inputs) {  // -1: a placeholder no output needs
      const auto it = slots_.find(r.node);
      plan_.input_slots.push_back(it == slots_.end() ? -1 : it->second[0]);
    }
    drop_dead_steps();
    mark_releases();
  }

 private:
  void count_uses(size_t n) {
    for (const TensorRef& r : g_.nodes[n].inputs) ++uses_[{r.node, r.index}];
  }

  int new_slot(Value v = {}) {
    plan_.initial.push_back(std::move(v));
    return static_cast<int>(plan_.initial.size()) - 1;
  }

  int slot_of(const NodeDef& consumer, const TensorRef& r) const {
    const auto it = slots_.find(r.node);
    if (it == slots_.end()) throw Error(ErrorCode::kInternal, consumer.where("input not built: " + r.node));
    if (r.index >= static_cast<int>(it->second.size()))
      throw Error(ErrorCode::kModel, consumer.where("input '" + r.node + ":" + std::to_string(r.index) +
                                                    "' refers to an output the node does not have"));
    return it->second[r.index];
  }

  void add_node(const NodeDef& node) {
    if (node.op == "Const") {
      const auto w = weights_.find(node.name);
      if (w == weights_.end())
        throw Error(ErrorCode::kModel, node.where("no weight of this name in the weightsManifest"));
      slots_[node.name] = {new_slot(Value{w->second, false})};
      return;
    }
    if (node.op == "Placeholder") {
      slots_[node.name] = {new_slot()};
      return;
    }
    Activation act;
    if (node.inputs.size() == 1 && activation_of(node.op, &act) && try_fuse(node, act)) return;
    OpContext ctx{node, {}};
    for (const TensorRef& r : node.inputs) ctx.constants.push_back(constant_at(slot_of(node, r)));
    GraphPlan::Step step;
    step.op = make_op(ctx);
    step.name = node.name;
    step.op_name = node.op;
    for (const TensorRef& r : node.inputs) step.inputs.push_back(slot_of(node, r));
    absorb_pad(step);
    std::vector<int>& outs = slots_[node.name];
    for (int i = 0; i < step.op->num_outputs(); ++i) outs.push_back(new_slot());
    step.outputs = outs;
    // A Const seen through Identity or Switch (how tf.cond hands constants into a branch, RVM's
    // box-filter kernels): still a constant for the ops that read it. At run time the step reads
    // the slot as usual, so a dead branch stays dead.
    if ((node.op == "Identity" || node.op == "Switch") && !ctx.constants.empty() && ctx.constants[0])
      for (int o : outs) passed_constant_[o] = *ctx.constants[0];  // a handle: initial may reallocate
    producer_[node.name] = plan_.steps.size();
    plan_.steps.push_back(std::move(step));
  }

  const at::Tensor* constant_at(int slot) const {
    const Value& v = plan_.initial[slot];
    if (v.t.defined()) return &v.t;
    const auto it = passed_constant_.find(slot);
    return it == passed_constant_.end() ? nullptr : &it->second;
  }

  // A conv reading a zero Pad of H/W pads itself instead (the Pad step dies if nobody else reads it).
  void absorb_pad(GraphPlan::Step& step) {
    if (step.inputs.empty()) return;
    for (const GraphPlan::Step& pad : plan_.steps) {
      std::array<int64_t, 4> p;
      if (pad.outputs.size() == 1 && pad.outputs[0] == step.inputs[0] && pad.op->spatial_padding(&p) &&
          step.op->absorb_padding(p)) {
        step.inputs[0] = pad.inputs[0];
        step.name = pad.name + "+" + step.name;
        return;
      }
    }
  }

  // Steps none of whose outputs is read (e.g. a Pad every consumer absorbed).
  void drop_dead_steps() {
    for (bool changed = true; changed;) {
      changed = false;
      std::vector<bool> read(plan_.initial.size(), false);
      for (const GraphPlan::Step& s : plan_.steps)
        for (int slot : s.inputs) read[slot] = true;
      for (int slot : plan_.output_slots) read[slot] = true;
      for (size_t i = plan_.steps.size(); i-- > 0;) {
        bool used = false;
        for (int slot : plan_.steps[i].outputs) used = used || read[slot];
        if (!used) {
          plan_.steps.erase(plan_.steps.begin() + static_cast<std::ptrdiff_t>(i));
          changed = true;
        }
      }
    }
  }

  // Relu/Relu6/Sigmoid whose input is read by nothing else: run it inside the producing op.
  bool try_fuse(const NodeDef& node, Activation act) {
    const TensorRef& in = node.inputs[0];
    const auto p = producer_.find(in.node);
    if (p == producer_.end() || uses_[{in.node, in.index}] != 1) return false;
    GraphPlan::Step& step = plan_.steps[p->second];
    if (step.outputs.size() != 1 || !step.op->fuse_activation(act)) return false;
    slots_[node.name] = step.outputs;
    producer_[node.name] = p->second;
    step.name += "+" + node.name;
    return true;
  }

  void mark_releases() {
    std::vector<int> last(plan_.initial.size(), -1);
    for (size_t s = 0; s < plan_.steps.size(); ++s)
      for (int slot : plan_.steps[s].inputs) last[slot] = static_cast<int>(s);
    for (int slot : plan_.output_slots) last[slot] = -1;
    for (size_t slot = 0; slot < last.size(); ++slot)
      if (last[slot] >= 0 && !plan_.initial[slot].t.defined())
        plan_.steps[last[slot]].release.push_back(static_cast<int>(slot));
  }

  const Graph& g_;
  GraphPlan& plan_;
  std::map<std::string, at::Tensor>& weights_;
  std::map<std::pair<std::string, int>, int> uses_;
  std::map<std::string, std::vector<int>> slots_;
  std::map<std::string, size_t> producer_;
  std::map<int, at::Tensor> passed_constant_;  // slot → the Const an Identity/Switch passes on
};

}  // namespace

std::unique_ptr<GraphPlan> load_graph_plan(const std::string& model_json) {
  const Json doc = read_json(model_json);
  auto plan = std::make_unique<GraphPlan>();
  plan->path = model_json;
  const Graph g = parse_graph(doc, model_json);

  std::vector<TensorRef> input_refs, output_refs;
  const Json sig = doc.value("signature", Json::object());
  if (sig.contains("inputs")) {
    for (auto& [spec, ref] : signature_entries(sig["inputs"], model_json, true)) {
      plan->inputs.push_back(spec);
      input_refs.push_back(ref);
    }
  } else {
    for (const NodeDef& n : g.nodes)
      if (n.op == "Placeholder") {
        plan->inputs.push_back({n.name, parse_type(n.attr_type("dtype", "DT_FLOAT"), model_json, n.name), {}});
        input_refs.push_back({n.name, 0});
      }
  }
  if (sig.contains("outputs")) {
    for (auto& [spec, ref] : signature_entries(sig["outputs"], model_json, false)) {
      plan->outputs.push_back(spec);
      output_refs.push_back(ref);
    }
  } else {  // like TF.js: the nodes nobody consumes
    std::map<std::string, int> consumed;
    for (const NodeDef& n : g.nodes)
      for (const TensorRef& r : n.inputs) ++consumed[r.node];
    for (const NodeDef& n : g.nodes)
      if (n.op != "Const" && !consumed.count(n.name)) {
        plan->outputs.push_back({n.name, TensorType::kFloat32, {}});
        output_refs.push_back({n.name, 0});
      }
  }
  for (const TensorRef& r : input_refs)
    if (!g.index.count(r.node) || g.nodes[g.index.at(r.node)].op != "Placeholder")
      fail(model_json, "signature input '" + r.node + "' is not a Placeholder node");
  for (const TensorRef& r : output_refs)
    if (!g.index.count(r.node)) fail(model_json, "signature output '" + r.node + "' is not a node");
  if (output_refs.empty()) fail(model_json, "the graph has no outputs");

  std::map<std::string, at::Tensor> weights = read_weights(doc.value("weightsManifest", Json()), model_json);
  const std::vector<size_t> order = topo_order(g, output_refs, model_json);
  PlanBuilder(g, *plan, weights).build(order, input_refs, output_refs);
  return plan;
}

}  // namespace reenact::pose::detail
