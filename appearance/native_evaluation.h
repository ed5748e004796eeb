// The renderer judged as a user sees it: held-out renders at the video's own resolution.
//
// evaluate_appearance (evaluation.h) scores 128² crops, where a soft figure and a sharp one look
// alike. Here, for each person of a PersonDataset, the held-out frames of evaluate_appearance
// (the same appearance frame: the middle training frame) are predicted at the size of the
// person's box in the video (N = the box's side in px, box snapped to whole pixels so the real
// crop is the video's pixels untouched) and judged against the real frame there:
//   "nearest neighbour"  the training frame with the nearest aligned pose, its own box's pixels
//                        brought to the held-out box (the scale of the two boxes), its mask as alpha
//   "model, upscaled"    the model's 128² render scaled up to N, as the transfer composited it so far
//   "model, native"      native_crop (native_render.h): the render plus the detail of the training
//                        frame nearest in pose (as the transfer takes the nearest of its target frames)
// Composites over grey 128 (alpha, or for the truth the dataset's mask scaled up), then:
//   psnr, ssim, l1_masked  as evaluate_appearance's, at N px (the mask dilation scaled by N / S)
//   sharpness  var(Laplacian) of the prediction's grey image over the truth's, inside the truth
//              mask eroded by 2 N / S px (the outline is the compositor's, not texture): 1 = as
//              sharp as the video; noise would also raise it, so it is read beside PSNR and L1.
//              Calibration: a real frame scaled to 1/2 and back scores ~0.25, to 1/6.6 ~0.03.
//   pose_error, pose_missed  MoveNet-thunder on the composite (evaluation.h), torso lengths
//   face_*, hands_*  the same L1 (over the box, [0, 1]) and sharpness (inside the truth mask) in a
//              face box (centred between the nose and the head top, twice their distance wide) and
//              hand boxes (a third of the forearm beyond each visible wrist, 0.8 forearms wide),
//              where the stickman draws no face or fingers: what the renderer makes of them
//   flicker    evaluate_appearance's (evaluation.h) at native size: over consecutive held-out
//              frames (the previous one's composites brought into the current box), the mean change
//              inside the two truth masks over the real video's — the alpha's outline and the detail
//              switching between references show here (1 = as steady as the video)
// Rows: one per person and method, then per method over all frames ("all").
// examples_dir: <video stem>_<frame>.png, the composites of one held-out frame side by side at N
// px: real (the face and hand boxes drawn) | nearest neighbour | model, upscaled | model, native (the
// folder must exist).
//
//   auto rows = evaluate_native(model, data, {});
//   std::cout << to_markdown(rows);
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/native_render.h"
#include "appearance/person_dataset.h"
#include "appearance/renderer.h"

namespace reenact::appearance {

struct AppearanceModel;

struct NativeEvalOptions {
  int max_frames_per_person = 0;   // the first held-out frames in time; 0 = all
  double mask_dilation_px = 3;     // at the dataset's crop size; scaled by N / S
  double min_keypoint_score = 0.3; // MoveNet keypoints below this count as missed
  std::string models_dir;          // MoveNet-thunder's folder; "" = pose::default_models_dir()
  int render_batch = 8;
  RenderPrecision precision = RenderPrecision::kFloat32;
  DetailOptions detail;            // "model, native"
  // "model, native" with each person's strength chosen as `transfer --detail auto` does
  // (detail_strength_for): from held-out frames spread over the person's, rendered at strength 1
  // and judged against their nearest training frame (not the truth); detail.strength is then unused.
  bool detail_auto = false;
  double detail_goal = 0.3, detail_most = 1.25;  // transfer's
  int detail_samples = 8;
  bool detail_from_nearest = true; // its detail from the nearest-pose training frame (as the transfer takes
                                   // the nearest of its references), else from the appearance frame
  std::string examples_dir;        // if set: per person, the first held-out frame as a PNG (see below)
  void validate() const;           // Error(kConfig)
};

struct NativeScores {
  std::string person;  // the video's file name, or "all"
  std::string method;
  int frames = 0;
  double side_px = 0;  // mean N
  double psnr = 0, ssim = 0, l1_masked = 0, sharpness = 0;
  double pose_error = 0, pose_missed = 0;
  double face_l1 = 0, face_sharpness = 0, hands_l1 = 0, hands_sharpness = 0;  // NaN without boxes
  double flicker = 0;  // NaN without consecutive held-out frames
  double detail_strength = std::numeric_limits<double>::quiet_NaN();  // "model, native": the strength used
  double seconds_per_frame = 0;  // the prediction's, not the scoring's
};

// The face box and the visible hands' boxes of a pose (pixels of its image), clipped to `bounds`;
// empty rects where a part is not visible or too small (< 8 px).
struct PartBoxes {
  cv::Rect face;
  std::array<cv::Rect, 2> hands;  // left, right
};
PartBoxes part_boxes(const BodyKeypoints& pose, const cv::Rect& bounds);

using NativeEvalProgress = std::function<void(const std::string& stage, int64_t done, int64_t total)>;

// Reads each person's video (data.videos[p].path) for the frames it needs. Error(kInput) if a video
// is missing or not the size the dataset recorded, Error(kModel) if the model's size is not the
// dataset's crops'.
std::vector<NativeScores> evaluate_native(const std::shared_ptr<AppearanceModel>& model, const PersonDataset& data,
                                          const NativeEvalOptions& options, const NativeEvalProgress& progress = {});

std::string to_markdown(const std::vector<NativeScores>& rows);
std::string to_json(const std::vector<NativeScores>& rows, const NativeEvalOptions& options);

// var(Laplacian) of pred's grey image over truth's, inside region (CV_8U, non-zero); NaN if the
// region is empty or the truth is flat there. pred, truth: CV_8UC3 of one size.
double sharpness_ratio(const cv::Mat& pred, const cv::Mat& truth, const cv::Mat& region);
// var(Laplacian) of a CV_8UC3 image's grey values inside region (CV_8U, non-zero); NaN if empty.
double laplacian_variance(const cv::Mat& bgr, const cv::Mat& region);

// Without a truth (a transfer): the rendered person (`rendered` at native size, its alpha) against
// the target person as their own video shows them (`reference`: its box and mask), both at the
// smaller of their two sizes (a person rendered far away is judged against the video brought to
// that size), each inside its alpha / mask eroded by `erode_px` (at the reference's size, scaled
// with it): 1 = as sharp as the video. NaN without a reference mask or where either region is empty.
double sharpness_against(const cv::Mat& rendered_bgr, const cv::Mat& rendered_alpha, const NativeReference& reference,
                         double erode_px);

// box with its corner on whole pixels and side round(side_px): cropping it at its side copies pixels.
CropBox pixel_box(const CropBox& box);

// crop (CV_8UC3 or CV_8U, any size) made for box `from` brought into the square of `to` at `size`
// px (bilinear; outside `from`: 0).
cv::Mat rebox(const cv::Mat& crop, const CropBox& from, const CropBox& to, int size);

}  // namespace reenact::appearance
