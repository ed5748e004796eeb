// Renderer: a trained appearance model bound to one person's appearance, rendering crops of that
// person in new poses. The appearance is encoded once (the posterior means of one or several
// reference crops, averaged), then every pose is one decoder pass.
//
// In: crops' 17 H36M joints in crop pixels (S = the model's resolution). Out: BGR crop and alpha.
// Precision: the decoder runs in float32, or in bfloat16 (autocast, NHWC activations), which halves
// its time on CPUs with native bf16 dot products (AVX512-BF16, AMX) and renders the same picture
// to within a grey level or two; kAuto picks bf16 only on such CPUs (elsewhere oneDNN emulates it,
// slower than float32).
// A model with network.warp_appearance also takes, for each pose, the reference crop whose pose is
// nearest to it, warped part by part onto that pose (appearance/part_warp.h).
// State: the appearance code (and the reference crops); set_appearance() replaces it.
// Heavy: the model, shared read-only.
//
//   Renderer r(model);
//   r.set_appearance({crop}, {crop_joints});
//   std::vector<RenderedCrop> out = r.render(poses);
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"

namespace reenact::appearance {

struct AppearanceModel;

enum class RenderPrecision { kAuto, kFloat32, kBFloat16 };

// "auto", "fp32", "bf16" <-> RenderPrecision; Error(kInput) for anything else.
RenderPrecision parse_render_precision(const std::string& name);
std::string render_precision_name(RenderPrecision p);
// Whether this CPU computes bf16 dot products natively (CPUID: AVX512_BF16 or AMX-BF16).
bool cpu_has_native_bf16();

struct RenderedCrop {
  cv::Mat bgr;    // CV_8UC3, S x S
  cv::Mat alpha;  // CV_8U, S x S, 255 = person (all 255 for a model without alpha)
};

class Renderer {
 public:
  // kAuto resolves here: bf16 where cpu_has_native_bf16(), else float32.
  explicit Renderer(std::shared_ptr<AppearanceModel> model, RenderPrecision precision = RenderPrecision::kAuto);
  ~Renderer();
  int resolution() const;
  const StickmanOptions& stickman_options() const;  // how the model's shape input is drawn
  RenderPrecision precision() const { return precision_; }  // kFloat32 or kBFloat16, never kAuto
  // crops: CV_8UC3 S x S; joints in crop px. Error(kModel) for crops of another size.
  void set_appearance(const std::vector<cv::Mat>& crops, const std::vector<BodyKeypoints>& joints);
  std::vector<RenderedCrop> render(const std::vector<BodyKeypoints>& poses, int batch = 8);

 private:
  struct Code;
  std::shared_ptr<AppearanceModel> model_;
  std::unique_ptr<Code> code_;
  RenderPrecision precision_;
};

}  // namespace reenact::appearance
