// What evaluate_appearance (evaluation.cpp) and evaluate_swaps (swap_evaluation.cpp) share: the
// MoveNet-thunder judge, the plan of persons and frames, rendering composites, the pose tally and
// the report's number formats. Included by those two files only.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "appearance/evaluation.h"
#include "pose/graph_model.h"

namespace reenact::appearance {
class Renderer;
}  // namespace reenact::appearance

namespace reenact::appearance::detail {

// MoveNet-thunder on one crop: the 17 COCO keypoints as (x, y) in the crop's pixels and score.
// Error(kModel) if the model is missing or its input is not int32 [1, 256, 256, 3].
class MoveNet {
 public:
  explicit MoveNet(const std::string& models_dir);
  std::array<Eigen::Vector3f, 17> keypoints(const cv::Mat& bgr) const;

 private:
  pose::GraphModel model_;
};

// The held-out frames of one person that are scored, in time order, and its training frames.
struct PersonPlan {
  int person = 0;
  std::vector<int> held;   // indices into data.frames
  std::vector<int> train;
  int appearance = 0;      // the fixed training frame the appearance comes from (the middle one)
};

// The persons with both training and held-out frames, held-out frames cut to max_frames (0 = all).
// Error(kInput) if there is none.
std::vector<PersonPlan> plan_persons(const PersonDataset& data, int max_frames);

// Predicts the composites over grey of the frames `chunk` (indices into data.frames) with the
// appearance of `plan`'s person.
using Predict = std::function<std::vector<cv::Mat>(const PersonPlan& plan, const std::vector<int>& chunk)>;

// Renders the chunk's joints with the appearance of plan.appearance (encoded once per person).
Predict render_with(const PersonDataset& data, Renderer& renderer, int batch);

// MoveNet on a prediction composite against the joints that conditioned it.
PoseAgreement judge_pose(const MoveNet& movenet, const cv::Mat& composite, const BodyKeypoints& conditioning,
                         double min_keypoint_score);
void accumulate(PoseAgreement& sum, const PoseAgreement& a);
double pose_error(const PoseAgreement& sum);   // torso lengths; NaN when nothing was detected
double missed_rate(const PoseAgreement& sum);  // [0, 1]; NaN without keypoints

// Report formats: a table cell ("—" for NaN/inf), a JSON number (null for NaN/inf), a JSON string.
std::string cell(double v, int digits);
std::string percent_cell(double fraction);
std::string json_number(double v);
std::string json_string(const std::string& s);
// The "swaps" array of to_json (swap_evaluation.cpp).
std::string swaps_json(const std::vector<SwapScores>& swaps);

}  // namespace reenact::appearance::detail
