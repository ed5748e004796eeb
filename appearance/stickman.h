// The shape input of the appearance renderer: the body drawn as a "stickman" image, as in the
// official VUNet code (make_joint_img): channel 0 the right limbs, channel 1 the left limbs,
// channel 2 the torso polygon (hips and shoulders) filled; the neck/head lines at half intensity
// in both limb channels — or, with 4 channels, at full intensity in a channel of their own.
// Drawn from the 17 H36M joints in pixels of the image the stickman stands for (a crop), so a
// pose from a video and a re-enacted 3D pose projected by a camera give the same kind of input.
// Lines are line_width_px wide at 128 px and scale with the image (official: 3 px at 128).
//
//   BodyKeypoints kp = ...;                       // crop pixels
//   cv::Mat s = draw_stickman(kp, 128, options);  // CV_8UC3, 128 x 128
#pragma once

#include <array>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "appearance/appearance_options.h"

namespace reenact::appearance {

// The 17 H36M joints (io/core/skeleton.h order) in pixels of one image, with BlazePose's visibility.
struct BodyKeypoints {
  std::array<Eigen::Vector2f, 17> px{};
  std::array<float, 17> visibility{};
  // The same points mirrored left/right in an image `width` pixels wide, labels swapped (the
  // person's left stays the person's left): for flip augmentation.
  BodyKeypoints mirrored(int width) const;
};

// CV_8UC(channels), size x size, 0 or 255 (127 for the head lines of the 3-channel layout).
cv::Mat draw_stickman(const BodyKeypoints& keypoints, int size, const StickmanOptions& options);

}  // namespace reenact::appearance
