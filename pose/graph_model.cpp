#include "pose/graph_model.h"

#include <ATen/ATen.h>

#include "io/core/error.h"
#include "pose/detail/graph_plan.h"

namespace reenact::pose {

HostTensor HostTensor::from_floats(std::vector<int64_t> shape, std::vector<float> values) {
  HostTensor t;
  t.type = TensorType::kFloat32;
  t.shape = std::move(shape);
  t.floats = std::move(values);
  return t;
}

HostTensor HostTensor::from_ints(std::vector<int64_t> shape, std::vector<int32_t> values) {
  HostTensor t;
  t.type = TensorType::kInt32;
  t.shape = std::move(shape);
  t.ints = std::move(values);
  return t;
}

int64_t HostTensor::size() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

GraphModel::GraphModel(std::unique_ptr<detail::GraphPlan> plan) : plan_(std::move(plan)) {}
GraphModel::GraphModel(GraphModel&&) noexcept = default;
GraphModel& GraphModel::operator=(GraphModel&&) noexcept = default;
GraphModel::~GraphModel() = default;

GraphModel GraphModel::load(const std::string& model_json) {
  try {
    return GraphModel(detail::load_graph_plan(model_json));
  } catch (const c10::Error& e) {  // a constant of the wrong shape for its op, etc.
    throw Error(ErrorCode::kModel, "'" + model_json + "': " + e.what_without_backtrace());
  }
}

const std::vector<TensorSpec>& GraphModel::inputs() const { return plan_->inputs; }
const std::vector<TensorSpec>& GraphModel::outputs() const { return plan_->outputs; }
const std::string& GraphModel::path() const { return plan_->path; }

std::vector<std::string> GraphModel::input_names() const {
  std::vector<std::string> names;
  for (const TensorSpec& s : plan_->inputs) names.push_back(s.name);
  return names;
}

std::vector<std::string> GraphModel::output_names() const {
  std::vector<std::string> names;
  for (const TensorSpec& s : plan_->outputs) names.push_back(s.name);
  return names;
}

std::vector<HostTensor> GraphModel::run(const std::vector<HostTensor>& inputs) const {
  std::vector<at::Tensor> in;
  for (const HostTensor& h : inputs) {
    const bool is_int = h.type == TensorType::kInt32;
    const size_t n = is_int ? h.ints.size() : h.floats.size();
    if (static_cast<int64_t>(n) != h.size())
      throw Error(ErrorCode::kInput, "'" + plan_->path + "': a HostTensor holds " + std::to_string(n) +
                                         " values for its shape of " + std::to_string(h.size()));
    void* data = is_int ? const_cast<int32_t*>(h.ints.data()) : static_cast<void*>(const_cast<float*>(h.floats.data()));
    in.push_back(at::from_blob(data, h.shape, is_int ? at::kInt : at::kFloat));  // read-only use
  }
  std::vector<HostTensor> out;
  for (const at::Tensor& t : plan_->run(in)) {
    const std::vector<int64_t> shape(t.sizes().begin(), t.sizes().end());
    if (t.scalar_type() == at::kInt) {
      out.push_back(HostTensor::from_ints(shape, std::vector<int32_t>(t.data_ptr<int32_t>(), t.data_ptr<int32_t>() + t.numel())));
    } else {
      const at::Tensor f = t.to(at::kFloat).contiguous();
      out.push_back(HostTensor::from_floats(shape, std::vector<float>(f.data_ptr<float>(), f.data_ptr<float>() + f.numel())));
    }
  }
  return out;
}

}  // namespace reenact::pose
