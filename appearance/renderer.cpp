#include "appearance/renderer.h"

#include <torch/torch.h>

#include "appearance/appearance_model.h"
#include "io/error.h"

namespace reenact::appearance {

struct Renderer::Code {
  std::vector<torch::Tensor> z;  // [1, C_k, r_k, r_k], coarsest first
};

Renderer::Renderer(std::shared_ptr<AppearanceModel> model) : model_(std::move(model)), code_(std::make_unique<Code>()) {
  model_->eval();
}
Renderer::~Renderer() = default;
int Renderer::resolution() const { return model_->resolution(); }

const StickmanOptions& Renderer::stickman_options() const { return model_->options.stickman; }

void Renderer::set_appearance(const std::vector<cv::Mat>& crops, const std::vector<BodyKeypoints>& joints) {
  if (crops.empty() || crops.size() != joints.size())
    throw Error(ErrorCode::kInput, "set_appearance: give one or more crops, each with its joints");
  for (const cv::Mat& c : crops) require_resolution(*model_, c.cols, "the appearance crop", "rendering");
  torch::NoGradGuard no_grad;
  std::vector<cv::Mat> sticks;
  for (const BodyKeypoints& j : joints) sticks.push_back(draw_stickman(j, resolution(), model_->options.stickman));
  const Posterior q = model_->net->encode(image_tensor(crops), stickman_tensor(sticks));
  code_->z.clear();
  for (const torch::Tensor& m : q.mean) code_->z.push_back(m.mean(0, true));
}

std::vector<RenderedCrop> Renderer::render(const std::vector<BodyKeypoints>& poses, int batch) {
  const bool branch = model_->options.network.appearance_branch;
  if (branch && code_->z.empty()) throw Error(ErrorCode::kInternal, "Renderer::render before set_appearance");
  c10::InferenceMode inference;  // no autograd bookkeeping at all (NoGradGuard still tracks versions)
  std::vector<RenderedCrop> out;
  for (size_t i = 0; i < poses.size(); i += batch) {
    const size_t n = std::min(poses.size() - i, static_cast<size_t>(batch));
    std::vector<cv::Mat> sticks;
    for (size_t k = 0; k < n; ++k) sticks.push_back(draw_stickman(poses[i + k], resolution(), model_->options.stickman));
    std::vector<torch::Tensor> z;
    for (const torch::Tensor& c : code_->z) z.push_back(c.expand({static_cast<int64_t>(n), -1, -1, -1}));
    const torch::Tensor y = model_->net->decode(stickman_tensor(sticks), z);
    for (size_t k = 0; k < n; ++k) {
      RenderedCrop r;
      r.bgr = to_bgr(y[k].narrow(0, 0, 3));
      r.alpha = y.size(1) > 3 ? to_mask(torch::sigmoid(y[k].narrow(0, 3, 1)))
                              : cv::Mat(resolution(), resolution(), CV_8U, cv::Scalar(255));
      out.push_back(std::move(r));
    }
  }
  return out;
}

}  // namespace reenact::appearance
