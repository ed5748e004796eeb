#include "appearance/perceptual_loss.h"

#include <torch/torch.h>

#include <filesystem>

#include "io/core/error.h"
#include "pose/detail/graph_model_torch.h"
#include "pose/pose_models.h"

namespace reenact::appearance {
namespace {

constexpr uint64_t kRandomSeed = 20210601;  // fixed: the random features are part of the objective
constexpr std::array<int64_t, 4> kRandomWidths = {3, 32, 64, 128};

}  // namespace

PerceptualLoss::PerceptualLoss(const ObjectiveOptions& o, const std::string& models_dir)
    : kind_(o.perceptual), layers_(o.perceptual_layers), weights_(o.perceptual_weights) {
  if (kind_ == PerceptualNet::kBlazePose) {
    graph_ = std::make_shared<const pose::GraphModel>(pose::load_pose_model(models_dir, o.perceptual_model));
    // Fails now, naming the layer, rather than at the first training step.
    torch::NoGradGuard no_grad;
    features(torch::zeros({1, 3, 32, 32}));
  } else if (kind_ == PerceptualNet::kRandomConv) {
    auto gen = at::detail::createCPUGenerator(kRandomSeed);
    torch::NoGradGuard no_grad;
    for (size_t s = 1; s < kRandomWidths.size(); ++s) {
      for (int k = 0; k < 2; ++k) {
        const int64_t in = k == 0 ? kRandomWidths[s - 1] : kRandomWidths[s], out = kRandomWidths[s];
        // He initialisation from our own generator, so the stack is the same in every process.
        random_.emplace_back(at::randn({out, in, 3, 3}, gen) * std::sqrt(2.0 / (in * 9)), torch::zeros({out}));
      }
    }
    if (weights_.empty()) weights_ = {1.0, 1.0, 1.0};
    if (weights_.size() != 3)
      throw Error(ErrorCode::kConfig, "objective.perceptual_weights: random_conv has 3 layers, " +
                                          std::to_string(weights_.size()) + " weights given");
  }
}

PerceptualLoss::~PerceptualLoss() = default;

std::vector<torch::Tensor> PerceptualLoss::features(const torch::Tensor& rgb01) const {
  if (kind_ == PerceptualNet::kBlazePose)
    return pose::detail::features(*graph_, rgb01.permute({0, 2, 3, 1}).contiguous(), layers_);
  std::vector<torch::Tensor> out;
  if (kind_ == PerceptualNet::kRandomConv) {
    // ImageNet-style centring keeps the random ReLU features from being all on or all off.
    torch::Tensor h = (rgb01 - 0.45) / 0.25;
    for (size_t s = 0; s < 3; ++s) {
      if (s > 0) h = torch::avg_pool2d(h, 2);
      h = torch::relu(torch::conv2d(h, random_[2 * s].first, random_[2 * s].second, 1, 1));
      h = torch::relu(torch::conv2d(h, random_[2 * s + 1].first, random_[2 * s + 1].second, 1, 1));
      out.push_back(h);
    }
  }
  return out;
}

torch::Tensor PerceptualLoss::operator()(const torch::Tensor& prediction, const torch::Tensor& truth,
                                        const Means& whole_batch) const {
  if (kind_ == PerceptualNet::kNone) return torch::zeros({}, prediction.options());
  // The truth's pass outside autograd: in one batch with the prediction, the backward pass
  // ran every layer's gradient over both halves.
  std::vector<torch::Tensor> truth_f;
  {
    torch::NoGradGuard no_grad;
    truth_f = features(truth);
  }
  const std::vector<torch::Tensor> pred_f = features(prediction);
  // Each layer's distance relative to the truth's mean activation: layers of very different
  // magnitude (ReLU6 maps vs unbounded residual sums) weigh alike, and the term is O(1).
  std::vector<torch::Tensor> scale;
  for (const torch::Tensor& fl : truth_f) scale.push_back(fl.abs().mean());
  if (whole_batch) {
    std::vector<double> means;
    for (const torch::Tensor& m : scale) means.push_back(m.item<double>());
    whole_batch(means);
    for (size_t l = 0; l < truth_f.size(); ++l) scale[l] = torch::tensor(means[l], prediction.options());
  }
  torch::Tensor loss = torch::zeros({}, prediction.options());
  for (size_t l = 0; l < pred_f.size(); ++l)
    loss = loss + weights_[l] * (pred_f[l] - truth_f[l]).abs().mean() / (scale[l] + 1e-6);
  return loss;
}

}  // namespace reenact::appearance
