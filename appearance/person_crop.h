// Person-centred square crops: where the crop of a frame lies (from the body's keypoints, smoothed
// over time so the crop does not jitter), the crop itself, and the way back (a rendered crop and
// its alpha pasted into the full frame).
//
// A CropBox is a square in image pixels: centre (cx, cy), side `side_px`. An image point p maps to
// the crop point (p - corner) * size / side_px with corner = centre - side/2, for a crop of
// size x size pixels; pixel centres follow OpenCV's warpAffine convention both ways, so
// crop -> paste is the identity up to resampling.
//
//   CropBox box = crop_box_for(keypoints_px, {});
//   cv::Mat crop = crop_image(frame.bgr, box, 128);
//   BodyKeypoints in_crop = to_crop(keypoints_px, box, 128);
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"

namespace reenact::appearance {

struct CropBox {
  double cx = 0, cy = 0;  // centre, image px
  double side_px = 1;     // side of the square, image px
  // Image px -> crop px for a crop of `size` pixels (2 x 3, CV_64F), and its inverse.
  cv::Mat crop_from_image(int size) const;
  cv::Mat image_from_crop(int size) const;
};

struct CropOptions {
  double margin = 1.3;          // side = margin x the longer side of the keypoints' bounding box
                                // (head_top is below the vertex and the feet extend past the ankles)
  double smoothing_s = 0.33;    // centred moving average of centre and side over this window
};

// The square around one pose (image px). Uses every joint.
CropBox crop_box_for(const BodyKeypoints& image_px, const CropOptions& options);
// One box per frame; frames without a pose (nullopt) get the nearest frame's box. `fps` converts
// the smoothing window to frames. Error(kInternal) if no frame has a box.
std::vector<CropBox> smooth_boxes(const std::vector<std::optional<CropBox>>& boxes, double fps,
                                  const CropOptions& options);

// `box` changed as little as it takes (moved, and grown only where the body is bigger) to keep every
// keypoint at least `margin_fraction` x the keypoints' longer extent inside: a smoothed box lags a
// body that moves or shrinks fast, and a render cut by the crop's edge shows as a flat edge in the
// frame (UBC-Fashion A's hair on the first frame of a dance whose head drops 60 px in 5 frames).
CropBox enclose(const CropBox& box, const BodyKeypoints& image_px, double margin_fraction);

// size x size crop of `image` (any type; bilinear, outside the image: replicated border for
// colour, zero for masks — `mask` picks which).
cv::Mat crop_image(const cv::Mat& image, const CropBox& box, int size, bool mask = false);
BodyKeypoints to_crop(const BodyKeypoints& image_px, const CropBox& box, int size);
BodyKeypoints to_image(const BodyKeypoints& crop_px, const CropBox& box, int size);

// Composites a rendered crop (CV_8UC3) with its alpha (CV_8U, 255 = person) into `frame` (CV_8UC3)
// over what is already there, in place.
void paste_crop(cv::Mat& frame, const cv::Mat& crop_bgr, const cv::Mat& crop_alpha, const CropBox& box);

}  // namespace reenact::appearance
