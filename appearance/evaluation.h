// Held-out evaluation of the appearance renderer (self-reenactment; ../shared/docs/appearance-reference.md,
// "Honest evaluation offline"). For each person p of a PersonDataset and each of its held-out
// frames h: the appearance comes from one fixed training frame of p (the middle one of
// indices(false, p), as trainer.h's held_out_l1), the pose is h's 17 joints (crop px), and the
// render is judged against h's real crop. Every method goes through the same metric code:
//   - each AppearanceModel given (the model; the U-Net without appearance branch, a baseline),
//     rendered by appearance::Renderer;
//   - nearest-neighbour retrieval: the training frame of p whose aligned pose (nearest_pose) is
//     closest to h's, pasted as is (its mask as alpha);
//   - "real frames": the truth itself, a reference row for the pose numbers (MoveNet's own error
//     and misses on real crops) and for flicker (1 by definition); its image metrics are NaN.
//
// Images are judged as composites over grey 128: prediction alpha·rgb + (1 − alpha)·grey, truth
// mask·image + (1 − mask)·grey (the trainer's convention: the person is judged, the background is
// the compositor's business).
//   psnr, ssim     on the whole crop (SSIM: Wang et al. 2004, 11x11 Gaussian σ = 1.5, K = 0.01/0.03,
//                  "valid" window positions only, mean over the three colour channels)
//   l1_masked      mean |pred − truth| in [0, 1] inside the truth mask dilated by mask_dilation_px
//   l1             the same over the whole crop
//   pose_error     MoveNet-thunder (a different detector from BlazePose, which made the conditioning)
//                  on the prediction composite scaled to 256 px: mean distance of its keypoints to
//                  the conditioning joints at the 12 joints COCO-17 and H36M-17 share, in torso
//                  lengths of the conditioning pose (shoulder midpoint to hip midpoint), over
//                  keypoints with score >= min_keypoint_score (FOMM's AKD)
//   pose_missed    the share of those 12 keypoints scored below min_keypoint_score (FOMM's MKR)
//   pose_error_vs_real  the same judge on the prediction vs on the real frame (judge_agreement:
//                  FOMM's AKD as FOMM computes it, one detector on both). pose_error's floor is
//                  the two detectors' disagreement (its "real frames" row); this one's is 0.
//   pose_error_by_part, pose_missed_by_part  pose_error and pose_missed of each left/right pair
//                  (shoulders, elbows, wrists, hips, knees, ankles): where a render loses the pose
//   flicker        over consecutive held-out frames (frame index t and t − 1): mean over pairs of
//                  mean |pred_t − pred_{t−1}| inside the union of the two truth masks, divided by
//                  the same for the truth composites (1 = as steady as the video; > 1 flickers)
// Per-frame metrics are averaged over frames (PSNR too: the mean of per-frame dB).
//
// Swaps (evaluate_swaps), the disentanglement check "appearance of one person, poses of another":
// for every ordered pair of persons (a, b), a = b included as the reference diagonal, the model
// renders b's held-out joints with a's appearance (a's middle training frame, as above) and the
// pose is judged as above against b's joints. Crop coordinates are comparable across persons:
// every crop is person-centred and scale-normalised. No image metric: there is no truth of a in
// b's pose. An appearance code that carries a's pose (poor disentanglement) pulls the render away
// from b's joints: off-diagonal pose errors and misses above the diagonal's.
//
// Heavy resources: the models (shared, read-only) and MoveNet-thunder, loaded here from models_dir.
//
//   std::vector<AppearanceScores> rows = evaluate_appearance({{"model", model}}, data, {});
//   std::cout << to_markdown(rows);
//   cv::Mat grid;
//   std::cout << to_markdown(evaluate_swaps(model, data, {}, &grid));
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "appearance/person_dataset.h"
#include "appearance/renderer.h"
#include "appearance/stickman.h"

namespace reenact::appearance {

// The 12 shared keypoints in left/right pairs (COCO 5+6, 7+8, …, 15+16), for the per-part numbers.
inline constexpr int kBodyParts = 6;
inline constexpr std::array<const char*, kBodyParts> kBodyPartNames = {"shoulders", "elbows", "wrists",
                                                                       "hips",      "knees",  "ankles"};
// Part of COCO keypoint k (5..16); -1 for the face keypoints.
inline constexpr int body_part_of_coco(int k) { return k >= 5 ? (k - 5) / 2 : -1; }

struct AppearanceModel;

struct AppearanceEvalOptions {
  int max_frames_per_person = 0;    // held-out frames per person, the first ones in time (consecutive,
                                    // so flicker stays measurable); 0 = all
  std::string models_dir;           // folder of movenet-thunder.json; "" = pose::default_models_dir()
  int mask_dilation_px = 3;         // radius of the disk the truth mask is dilated by for l1_masked
                                    // (the person's outline is uncertain by a few pixels in the mask)
  double min_keypoint_score = 0.3;  // MoveNet keypoints below this count as missed (MoveNet's demo threshold)
  int render_batch = 8;             // poses per decoder pass
  // float32 by default, so the numbers are the same on every CPU (bf16 shifts them in the 3rd digit)
  RenderPrecision precision = RenderPrecision::kFloat32;
  void validate() const;            // Error(kConfig) naming field and value
};

struct AppearanceScores {
  std::string method;      // "model", "U-Net (no appearance)", "nearest neighbour", "real frames"
  int frames = 0;          // held-out frames scored
  int pairs = 0;           // consecutive pairs behind `flicker`
  double psnr = 0;         // dB, mean over frames (NaN for the real frames)
  double ssim = 0;         // mean over frames (NaN for the real frames)
  double l1_masked = 0;    // [0, 1] (NaN for the real frames)
  double l1 = 0;           // [0, 1] (NaN for the real frames)
  double pose_error = 0;   // torso lengths (NaN when no keypoint was detected)
  double pose_missed = 0;  // fraction of the 12 shared keypoints
  double pose_error_vs_real = 0;  // torso lengths, against MoveNet on the real frame (judge_agreement)
  double flicker = 0;      // ratio (NaN without consecutive held-out frames)
  // pose_error and pose_missed per part (kBodyPartNames), NaN where the part has no keypoint.
  std::array<double, kBodyParts> pose_error_by_part{}, pose_missed_by_part{};
};

// A model to score and its row name. A model whose network has no appearance branch is rendered
// the same way (the Renderer ignores the appearance code).
struct EvaluatedModel {
  std::string method;
  std::shared_ptr<AppearanceModel> model;
};

// stage: the method being scored; done/total: frames over all methods.
using AppearanceEvalProgress = std::function<void(const std::string& stage, int64_t done, int64_t total)>;

// Rows: the models in order, then "nearest neighbour", then "real frames". Error(kModel) if a
// model renders another size than the data's crops; Error(kInput) if the data has no held-out
// frame of a person with training frames; Error(kModel) if MoveNet-thunder is missing or its
// input is not int32 [1, 256, 256, 3].
std::vector<AppearanceScores> evaluate_appearance(const std::vector<EvaluatedModel>& models, const PersonDataset& data,
                                                  const AppearanceEvalOptions& options,
                                                  const AppearanceEvalProgress& progress = {});

// One ordered pair of persons of evaluate_swaps.
struct SwapScores {
  int appearance_person = 0;  // index into PersonDataset::videos: whose look is rendered
  std::string appearance;     // that person's video file name (no folder)
  int pose_person = 0;        // whose held-out joints condition the renders
  std::string pose;           // that person's video file name
  int frames = 0;             // the pose person's held-out frames rendered
  double pose_error = 0;      // torso lengths of the pose person's joints (NaN when no keypoint was detected)
  double pose_missed = 0;     // fraction of the 12 shared keypoints
  // Whose clothes the renders wear: the fraction of renders whose colours (colour_histogram inside
  // the conditioning frame's mask) are nearer to the appearance person's training frames than to
  // any other person's. Identity swaps work when this is near 1 for every pair; 0 for the pairs
  // of two people means the renders wear the pose person's look.
  double look_match = 0;
};

// Side of a grid cell: the crop size, at least this (small crops are enlarged, nearest neighbour,
// so the labels fit).
inline constexpr int kSwapGridMinCell = 96;
// Renders per appearance person in the grid: at most this many held-out poses, evenly spaced in time.
inline constexpr int kSwapGridPoses = 6;

// Rows: for each person a with training and held-out frames (in dataset order), for each such
// person b (the same order, a itself included): b's held-out joints (the first
// max_frames_per_person in time) rendered with a's appearance. Errors as evaluate_appearance's.
//
// grid (if not null): BGR, cells of side c = max(crop size, kSwapGridMinCell), two rows of cells
// per appearance person a (dataset order) and 1 + K columns, K = min(kSwapGridPoses, the fewest
// held-out frames scored of a person): the upper row holds a label cell ("look" a, "pose" b) and
// the real crops of K evenly spaced held-out frames of a's pose person b (their frame index
// written in the corner); the lower row a's appearance crop, then those K poses rendered with a's
// appearance (composites over grey). b is the next person after a, cyclically (with two persons
// the other one; with one person a itself). Each row of renders has its own row of poses because
// the pose person differs from row to row.
std::vector<SwapScores> evaluate_swaps(const std::shared_ptr<AppearanceModel>& model, const PersonDataset& data,
                                       const AppearanceEvalOptions& options, cv::Mat* grid = nullptr,
                                       const AppearanceEvalProgress& progress = {});

std::string to_markdown(const std::vector<AppearanceScores>& rows);
// A table with one row per pair.
std::string to_markdown(const std::vector<SwapScores>& swaps);
// One JSON object: {"options": {...}, "rows": [{"method": ..., ...}], "swaps": [{"appearance": ...,
// ...}]}; "swaps" only when `swaps` is not empty; NaN as null.
std::string to_json(const std::vector<AppearanceScores>& rows, const AppearanceEvalOptions& options,
                    const std::vector<SwapScores>& swaps = {});

// ---- Pure metrics (for tests; all images the same size) ----

// bgr CV_8UC3 over grey 128 through alpha CV_8U (255 = bgr): alpha·bgr + (1 − alpha)·128, rounded.
cv::Mat composite_over_grey(const cv::Mat& bgr, const cv::Mat& alpha);
// PSNR in dB of two CV_8UC3 (or CV_8U) images, over all channels; +inf when identical.
double psnr(const cv::Mat& a, const cv::Mat& b);
// Mean SSIM of two CV_8UC3 (or CV_8U) images at least 11 px on a side (see above).
double ssim(const cv::Mat& a, const cv::Mat& b);
// Mean |a − b| / 255 over the pixels where `region` (CV_8U) is non-zero and all channels; empty
// region = the whole image. NaN if the region is empty of pixels.
double mean_abs_difference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region = cv::Mat());
// mean_abs_difference inside `mask` (CV_8U, non-zero = person) dilated by a disk of radius dilation_px.
double masked_l1(const cv::Mat& pred, const cv::Mat& truth, const cv::Mat& mask, int dilation_px);
// One consecutive pair's terms of the flicker ratio: {mean |pred_t − pred_{t−1}|, the same for the
// truth}, inside the union of the two masks; {NaN, NaN} if the union is empty.
std::pair<double, double> flicker_terms(const cv::Mat& pred_prev, const cv::Mat& pred, const cv::Mat& truth_prev,
                                        const cv::Mat& truth, const cv::Mat& mask_prev, const cv::Mat& mask);
// Flicker of a sequence against the truth (see above): the sum of the pairs' first terms over the
// sum of their second ones; frame[i] is the frame index of image i,
// only pairs with frame[i] = frame[i − 1] + 1 count. NaN without such a pair.
double flicker_ratio(const std::vector<cv::Mat>& pred, const std::vector<cv::Mat>& truth,
                     const std::vector<cv::Mat>& masks, const std::vector<int64_t>& frame);

// Colours of a person: an 8x8x8 BGR histogram (sums to 1) of the pixels where `mask` (CV_8U) is
// set, eroded by 2 px so the border with the background does not count; all zeros if none is left.
cv::Mat colour_histogram(const cv::Mat& bgr, const cv::Mat& mask);
// Total variation distance of two colour histograms: 0 (the same) .. 1 (no colour in common).
double histogram_distance(const cv::Mat& a, const cv::Mat& b);

// The joints aligned for retrieval: minus the pelvis (joint 0), divided by the torso length.
std::array<Eigen::Vector2f, 17> aligned_pose(const BodyKeypoints& joints);
// Distance from the shoulder midpoint to the hip midpoint (H36M joints 11/14 and 4/1), px.
double torso_length_px(const BodyKeypoints& joints);
// Index of the candidate whose aligned pose has the smallest mean joint distance to the query's;
// -1 if there is none.
int nearest_pose(const BodyKeypoints& query, const std::vector<BodyKeypoints>& candidates);

// COCO-17 keypoint k is H36M joint kH36mFromCoco[k] at the 12 body joints (5..16); the face
// keypoints (0..4) have no H36M counterpart (-1).
inline constexpr std::array<int, 17> kH36mFromCoco = {-1, -1, -1, -1, -1, 11, 14, 12, 15, 13, 16, 4, 1, 5, 2, 6, 3};

struct PoseAgreement {
  double distance_sum = 0;  // sum over detected keypoints of distance / torso length
  int detected = 0;         // shared keypoints scored >= min_score
  int missed = 0;           // shared keypoints scored below
  // The same, per part (kBodyPartNames): where the judge and the pose part ways.
  std::array<double, kBodyParts> part_distance_sum{};
  std::array<int, kBodyParts> part_detected{}, part_missed{};
};
// coco: MoveNet's 17 keypoints as (x, y) in the conditioning's pixels and score.
PoseAgreement pose_agreement(const std::array<Eigen::Vector3f, 17>& coco, const BodyKeypoints& conditioning,
                             double min_score);
// The judge against itself (FOMM's AKD proper): MoveNet on the render vs MoveNet on the real
// frame, at the 12 shared body keypoints the judge finds on the real frame (score >= min_score);
// of those, the render's below min_score are missed. Torso lengths of the conditioning pose.
PoseAgreement judge_agreement(const std::array<Eigen::Vector3f, 17>& render, const std::array<Eigen::Vector3f, 17>& real,
                              const BodyKeypoints& conditioning, double min_score);

}  // namespace reenact::appearance
