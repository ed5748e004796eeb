#include "appearance/renderer.h"

#include <cpuid.h>
#include <torch/torch.h>

#include "appearance/appearance_model.h"
#include "appearance/evaluation.h"
#include "appearance/part_warp.h"
#include "io/core/error.h"

namespace reenact::appearance {

RenderPrecision parse_render_precision(const std::string& name) {
  if (name == "auto") return RenderPrecision::kAuto;
  if (name == "fp32") return RenderPrecision::kFloat32;
  if (name == "bf16") return RenderPrecision::kBFloat16;
  throw Error(ErrorCode::kInput, "render precision '" + name + "': use auto, fp32 or bf16");
}

std::string render_precision_name(RenderPrecision p) {
  switch (p) {
    case RenderPrecision::kFloat32: return "fp32";
    case RenderPrecision::kBFloat16: return "bf16";
    default: return "auto";
  }
}

bool cpu_has_native_bf16() {
#if defined(__x86_64__) || defined(__i386__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (__get_cpuid_max(0, nullptr) < 7) return false;
  __cpuid_count(7, 0, a, b, c, d);
  const bool amx_bf16 = d & (1u << 22);
  const unsigned max_sub = a;
  bool avx512_bf16 = false;
  if (max_sub >= 1) {
    __cpuid_count(7, 1, a, b, c, d);
    avx512_bf16 = a & (1u << 5);
  }
  return avx512_bf16 || amx_bf16;
#else
  return false;  // aarch64 bf16 goes through other oneDNN paths; not measured here
#endif
}

struct Renderer::Code {
  std::vector<torch::Tensor> z;  // [1, C_k, r_k, r_k], coarsest first
  std::vector<cv::Mat> crops;    // the reference crops and joints, for the part warp (network.warp_appearance)
  std::vector<BodyKeypoints> joints;
  VUNet bf16{nullptr};           // the bf16 copy of the decoder's network, for RenderPrecision::kBFloat16
};

Renderer::Renderer(std::shared_ptr<AppearanceModel> model, RenderPrecision precision)
    : model_(std::move(model)), code_(std::make_unique<Code>()),
      precision_(precision != RenderPrecision::kAuto ? precision
                 : cpu_has_native_bf16()             ? RenderPrecision::kBFloat16
                                                     : RenderPrecision::kFloat32) {
  model_->eval();
  if (precision_ == RenderPrecision::kBFloat16) code_->bf16 = bf16_copy(*model_->net);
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
  code_->crops = crops, code_->joints = joints;
}

std::vector<RenderedCrop> Renderer::render(const std::vector<BodyKeypoints>& poses, int batch) {
  const bool branch = model_->options.network.appearance_branch;
  if (branch && code_->z.empty()) throw Error(ErrorCode::kInternal, "Renderer::render before set_appearance");
  c10::InferenceMode inference;  // no autograd bookkeeping at all (NoGradGuard still tracks versions)
  const bool bf16 = precision_ == RenderPrecision::kBFloat16;
  std::vector<RenderedCrop> out;
  for (size_t i = 0; i < poses.size(); i += batch) {
    const size_t n = std::min(poses.size() - i, static_cast<size_t>(batch));
    const std::vector<BodyKeypoints> chunk(poses.begin() + i, poses.begin() + i + n);
    // With the part warp, each pose warps the reference crop whose pose is nearest to it.
    std::vector<cv::Mat> looks;
    std::vector<BodyKeypoints> look_joints;
    if (model_->options.network.warp_appearance) {
      if (code_->crops.empty()) throw Error(ErrorCode::kInternal, "Renderer::render before set_appearance");
      for (const BodyKeypoints& p : chunk) {
        const int best = nearest_pose(p, code_->joints);
        looks.push_back(code_->crops[best]), look_joints.push_back(code_->joints[best]);
      }
    }
    std::vector<torch::Tensor> z;
    for (const torch::Tensor& c : code_->z) z.push_back(c.expand({static_cast<int64_t>(n), -1, -1, -1}));
    const torch::Tensor shape = decoder_shape_input(model_->options, chunk, looks, look_joints);
    const torch::Tensor y = bf16 ? decode_bf16(*code_->bf16, shape, z) : model_->net->decode(shape, z);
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
