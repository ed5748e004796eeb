// Camera motion of a target video filmed hand-held (issue 16): per frame, the homography taking
// its pixels to a reference frame's, estimated on the background only (the person masked out), and
// the frame's exposure relative to the reference. The clean plate is then built in the reference
// frame, and each output frame composited back through the inverse, so the output keeps the
// target's own camera shake.
//
// Method, per frame (in decoding order, online): corners of the reference's background
// (Shi-Tomasi, at `analysis_width`) tracked into the frame by pyramidal Lucas-Kanade from the
// previous frame's estimate, kept if the backward track returns within 0.5 px and the point is
// not on the frame's person; a RANSAC homography for the inliers, then by least squares on them
// the simplest of identity, translation, similarity, affine and homography that fits about as
// well as the best (residual variance per remaining degree of freedom within 25 %). Exposure:
// per channel, frame ~ gain * reference + offset over the background pixels both see (robust
// least squares, at 320 px). A frame fails when too few points survive, the inliers are too few
// or the residual is too large (parallax, motion blur, a pan beyond the reference).
// Texture-poor backgrounds (a white studio: too few corners Lucas-Kanade can follow) are not
// measurable and count as static, as does a camera whose measured frames stay within static_px.
//
//   CameraAligner a(reference_bgr, reference_person_mask, {});
//   FrameAlignment f = a.align(bgr, person_mask);       // every frame, in order
//   CameraMotion m = a.finish();                       // static? how well does it fit?
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

namespace reenact::pipeline {

struct CameraMotionOptions {
  int analysis_width = 1280;       // px: frames are tracked at this width (accuracy is sub-pixel there)
  int max_features = 800;
  int mask_dilation_px = 16;      // at analysis width: no features this close to the person
  double static_px = 0.5;         // corner motion (full-resolution px) below which the camera counts as static
  double max_rms_px = 2.0;        // full-resolution px: a frame whose inliers fit worse fails
  double min_inlier_fraction = 0.5;
  int min_points = 12;            // tracked background points a frame needs
  double max_failed_fraction = 0.5;   // more failed frames than this: alignment failed for the video;
                                      // fewer are bridged from their aligned neighbours (backdrop.h)
  void validate() const;          // Error(kConfig)
};

struct FrameAlignment {
  cv::Matx33d to_reference = cv::Matx33d::eye();  // frame px -> reference frame px (full resolution)
  double rms_px = 0;              // inlier residual, full-resolution px
  double inlier_fraction = 1;
  int points = 0;                 // background points tracked
  double corner_shift_px = 0;     // largest displacement of the four image corners under to_reference
  cv::Vec3d gain = {1, 1, 1};     // exposure per BGR channel: frame ~ gain * reference + offset
  cv::Vec3d offset = {0, 0, 0};
  bool ok = true;
};

struct CameraMotion {
  int64_t reference = 0;                 // frame index of the reference
  std::vector<FrameAlignment> frames;    // one per video frame
  bool is_static = true;                 // the measured frames (>= half) within static_px: transforms are identity
  bool aligned = true;                   // false: too many frames failed (fall back, see transfer)
  bool measurable = true;                // false: the reference's background has too few corners
  int64_t failed = 0;
  double max_corner_shift_px = 0, median_rms_px = 0, min_inlier_fraction = 1;
  double seconds = 0;                    // spent aligning
  std::string summary() const;           // one line for the log
};

class CameraAligner {
 public:
  // reference_bgr: CV_8UC3; reference_mask: CV_8U (255 = person) or empty (no person found).
  CameraAligner(const cv::Mat& reference_bgr, const cv::Mat& reference_mask, const CameraMotionOptions& options,
                int64_t reference_index = 0);
  // The next frame in order (the first call may be the reference itself): measure() from the last
  // aligned frame's transform, then record().
  const FrameAlignment& align(const cv::Mat& bgr, const cv::Mat& person_mask);
  // One frame against the reference, the search starting from `guess` (frame px -> reference px;
  // a neighbouring frame's): reads only the reference, so frames may be measured on many threads.
  // bgr: the frame, or analysis_frame() of it (the same result; a smaller one to keep).
  FrameAlignment measure(const cv::Mat& bgr, const cv::Mat& person_mask, const cv::Matx33d& guess) const;
  cv::Mat analysis_frame(const cv::Mat& bgr) const;  // the frame at the analysis width
  // The next frame's alignment in order, `seconds` spent on it.
  const FrameAlignment& record(const FrameAlignment& f, double seconds);
  // Decides static / aligned over the frames so far; a static camera's transforms become identity.
  CameraMotion finish();

 private:
  CameraMotionOptions options_;
  double scale_ = 1;                  // analysis px per full-resolution px
  double exposure_scale_ = 1;         // exposure px per full-resolution px
  cv::Size full_size_;
  cv::Mat reference_gray_, reference_bgr_small_, reference_free_;
  cv::Mat reference_bgr_exposure_, reference_free_exposure_;
  std::vector<cv::Point2f> reference_points_;
  cv::Matx33d previous_ = cv::Matx33d::eye();
  CameraMotion motion_;
};

// The four image corners of a w x h frame moved by h (px): the largest displacement.
double corner_shift(const cv::Matx33d& h, cv::Size size);
// Largest distance between the corners as mapped by a and by b.
double corner_distance(const cv::Matx33d& a, const cv::Matx33d& b, cv::Size size);

}  // namespace reenact::pipeline
