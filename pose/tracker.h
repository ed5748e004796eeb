// PoseTracker: BlazePose on consecutive video frames, as MediaPipe Pose runs it.
//
// In: io::Frame (BGR, pts in s). Out: FramePose — 33 landmarks in image pixels (+ z, visibility,
// presence), 33 world landmarks (metres, hip-centred, camera-aligned), the ROI, scores, and the
// person mask; found == false when there is no person (a normal output, not an error).
// State: the tracking ROI (from the previous frame's aux landmarks), the smoothers, the last
// position of the tracked person; reset() drops all of it.
// Heavy: PoseModels, loaded once by the caller and shared read-only.
// Detection runs only when there is no track or the pose score drops below min_pose_score. When
// several people are found, the one chosen is the largest, the n-th by size, or the one nearest
// to a point; after a loss the tracker re-acquires the detection nearest to where the person was,
// and logs both events, so it never silently switches person.
//
//   PoseTracker tracker(options, models);
//   for (io::Frame f; reader.read(f);) { FramePose p = tracker.process(f); ... }
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "io/video/frame.h"
#include "pose/detection.h"
#include "pose/landmarks.h"
#include "pose/one_euro.h"
#include "pose/pose_models.h"
#include "pose/pose_smoother.h"
#include "pose/roi.h"

namespace reenact::pose {

struct TrackerOptions {
  float min_detection_score = 0.5f;  // detector probability to start a track (MediaPipe: 0.5)
  float min_pose_score = 0.5f;       // landmark model's pose flag to keep a track (MediaPipe: 0.5)
  bool refine_with_heatmap = true;   // MediaPipe's RefineLandmarksFromHeatmap
  bool segmentation = true;          // compute the person mask
  bool smoothing = true;             // One-Euro smoothing with MediaPipe's presets
  OneEuroOptions landmark_filter = landmark_one_euro();
  OneEuroOptions aux_filter = aux_one_euro();
  OneEuroOptions world_filter = world_one_euro();
  enum class Person { kLargest, kIndex, kNearest };
  Person person = Person::kLargest;  // which detection starts the track when there are several
  int person_index = 0;              // kIndex: 0 = largest, 1 = second largest, ...
  Eigen::Vector2f near_px{0, 0};     // kNearest: image point the person is nearest to
  bool keep_sides = true;            // decide left/right over the whole track (pose/sides.h): undo the
                                     // landmark model's label swaps, which break the limbs' continuity
  float side_override_cost = 0.02f;  // keep_sides: cost of overriding the model's labels on one frame,
                                     // in torso lengths of limb motion (higher = trust the model more)
  float side_jump_margin = 0.1f;     // the side-jump metric: mirrored more continuous by this much
  int tile_px = 0;                   // > 0: also detect on square tiles of this size (stride half a
                                     // tile) when the whole frame finds nobody: small people
  void validate() const;             // Error(kConfig)
};

struct FramePose {
  bool found = false;
  int64_t index = 0;
  double pts_s = 0.0;
  PoseLandmarks landmarks;        // body (33), aux (2), world (33): smoothed, sides decided
  PoseLandmarks raw;              // the model's landmarks before smoothing (finish_track starts from them)
  unsigned sides_swapped = 0;     // finish_track swapped the model's left/right labels of these groups
                                  // (bit g = pose::SideGroup g) on this frame
  bool depth_mirrored = false;    // finish_track mirrored the model's depth back on this frame
  Roi roi;                        // the crop the landmarks came from
  float detection_score = 0.0f;   // of the detection that started the track (0 while tracking)
  float pose_score = 0.0f;        // landmark model's pose flag
  bool detected = false;          // the detector ran on this frame
  cv::Mat mask;                   // CV_8U, 255 = person, frame size; empty without segmentation
};

class PoseTracker {
 public:
  PoseTracker(const TrackerOptions& options, std::shared_ptr<const PoseModels> models);
  FramePose process(const io::Frame& frame);
  void reset();
  // All detections of a frame (letterbox removed, normalised coordinates), for debugging.
  std::vector<Detection> detect(const cv::Mat& bgr) const;

 private:
  std::optional<Detection> choose(const std::vector<Detection>& found, int width, int height) const;
  bool run_landmarks(const cv::Mat& bgr, const Roi& roi, FramePose& out) const;

  TrackerOptions options_;
  std::shared_ptr<const PoseModels> models_;
  std::optional<Roi> roi_;                    // tracking ROI for the next frame
  std::optional<Eigen::Vector2f> last_hip_;   // image px of the tracked person's hip centre
  int64_t lost_at_ = -1;
  PoseSmoother smoother_;
};

}  // namespace reenact::pose
