// Renderer: a trained appearance model bound to one person's appearance, rendering crops of that
// person in new poses. The appearance is encoded once (the posterior means of one or several
// reference crops, averaged), then every pose is one decoder pass.
//
// In: crops' 17 H36M joints in crop pixels (S = the model's resolution). Out: BGR crop and alpha.
// State: the appearance code; set_appearance() replaces it. Heavy: the model, shared read-only.
//
//   Renderer r(model);
//   r.set_appearance({crop}, {crop_joints});
//   std::vector<RenderedCrop> out = r.render(poses);
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"

namespace reenact::appearance {

struct AppearanceModel;

struct RenderedCrop {
  cv::Mat bgr;    // CV_8UC3, S x S
  cv::Mat alpha;  // CV_8U, S x S, 255 = person (all 255 for a model without alpha)
};

class Renderer {
 public:
  explicit Renderer(std::shared_ptr<AppearanceModel> model);
  ~Renderer();
  int resolution() const;
  const StickmanOptions& stickman_options() const;  // how the model's shape input is drawn
  // crops: CV_8UC3 S x S; joints in crop px. Error(kModel) for crops of another size.
  void set_appearance(const std::vector<cv::Mat>& crops, const std::vector<BodyKeypoints>& joints);
  std::vector<RenderedCrop> render(const std::vector<BodyKeypoints>& poses, int batch = 8);

 private:
  struct Code;
  std::shared_ptr<AppearanceModel> model_;
  std::unique_ptr<Code> code_;
};

}  // namespace reenact::appearance
