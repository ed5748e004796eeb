// Batches of the renderer's tensors from a PersonDataset: pairs (target, appearance) with the
// training augmentation, and plain frames for evaluation. Shared by the trainer and evaluation.
#pragma once

#include <torch/types.h>

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <vector>

#include "appearance/appearance_options.h"
#include "appearance/person_dataset.h"

namespace reenact::appearance::detail {

struct PairBatch {
  torch::Tensor target;           // [B, 3, S, S] RGB [-1, 1]
  torch::Tensor target_mask;      // [B, 1, S, S] [0, 1]
  torch::Tensor target_stickman;  // [B, Cs, S, S]
  torch::Tensor target_shape;     // the decoder's input: the stickman (+ the appearance's part warp onto it)
  torch::Tensor target_joints;    // [B, 34] crop coordinates scaled to [-1, 1]
  torch::Tensor appearance;       // [B, 3, S, S]
  torch::Tensor appearance_stickman;
  torch::Tensor appearance_joints;  // [B, 34]: what the adversarial regressor must not read from the code
  torch::Tensor appearance_mask;    // [B, 1, S, S]: where the look term reads the appearance's colours
  // The augmented frames' crops and joints, for shape inputs of other pairings (the look term).
  std::vector<cv::Mat> appearance_crops;
  std::vector<BodyKeypoints> appearance_keypoints, target_keypoints;
};

// The training frames of each person, and for a frame the training frames of its person that are
// at least min_apart_s away in time (all of that person's other frames if none are).
class PairSampler {
 public:
  PairSampler(const PersonDataset& data, double min_apart_s = 0.5);
  int64_t train_frames() const { return static_cast<int64_t>(train_.size()); }
  // B pairs drawn with `rng`: {target index, appearance index}.
  std::vector<std::pair<int, int>> draw(int batch, std::mt19937_64& rng) const;

 private:
  const PersonDataset& data_;
  std::vector<int> train_;
  std::vector<std::vector<int>> partners_;  // per train_ entry
};

// flip: mirror both frames (and their joints, labels swapped); color: (gain, offset) applied to
// both images; hue: both images' hues turned by this many degrees; stretch: each frame (image,
// mask, joints) scaled about the crop centre by its own (x, y) factors. Identity augmentation:
// the defaults.
struct Augment {
  bool flip = false;
  float gain = 1, offset = 0;
  float hue_deg = 0;
  Eigen::Vector2f target_stretch{1, 1}, appearance_stretch{1, 1};
};
PairBatch make_pair_batch(const PersonDataset& data, const std::vector<std::pair<int, int>>& pairs,
                          const std::vector<Augment>& augment, const AppearanceOptions& options);

// Joints in crop px -> [34] in [-1, 1].
torch::Tensor joints_tensor(const std::vector<BodyKeypoints>& joints, int size);

}  // namespace reenact::appearance::detail
