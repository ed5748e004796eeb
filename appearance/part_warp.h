// The appearance image carried onto another pose part by part — the renderer's optional second
// shape input (network.warp_appearance; beyond the paper, after the part-wise warps of
// Balakrishnan et al., CVPR 2018, and Siarohin et al.'s deformable skips, CVPR 2018).
//
// Why: with a handful of people the decoder can tell them apart by their stickmen and keep their
// looks in its weights, so the appearance code carries nothing and identity swaps render the pose
// person's clothes (README "Identity swaps"). Pixels of the appearance image laid where the target
// pose's parts are give the U-Net's full-resolution skips colours to copy, which works for anyone.
//
// Each target pixel belongs to at most one part: the nearest limb segment (upper arms, forearms
// extended over the hands, thighs, shins extended over the feet) within that limb's radius, else
// the torso quadrilateral (hips and shoulders), else the head (thorax to head top). Radii and
// extensions are fractions of the target's torso length. A limb pixel at (along u, across v) of
// its target segment takes the appearance pixel at the same u of the appearance segment and v
// scaled by the people's size ratio; a torso pixel maps through the torso's axis the same way,
// across it scaled by the torso widths' ratio (so a side view samples a frontal torso squeezed).
// Occlusions are not modelled: the network sees where the warp is wrong from the stickman.
//
//   cv::Mat w = warp_parts(appearance_crop, appearance_joints, pose_joints, 128);  // CV_8UC4
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <torch/types.h>

#include "appearance/appearance_options.h"
#include "appearance/stickman.h"

namespace reenact::appearance {

// Channels the warp adds to the shape input: RGB and coverage.
constexpr int kPartWarpChannels = 4;

// appearance: CV_8UC3, `size` x `size` (its crop); from: its joints; to: the target pose's joints,
// both in crop pixels. -> CV_8UC4 size x size: BGR of the warped appearance (0 where no part),
// coverage 255 where a part lies, else 0.
cv::Mat warp_parts(const cv::Mat& appearance, const BodyKeypoints& from, const BodyKeypoints& to, int size);

// The same warp as sampling maps, for callers that compose it with another (native_render.h):
// map_x, map_y CV_32F size x size (appearance px of each target pixel), coverage CV_8U (255 = a part);
// contested CV_8U: 255 where an arm whose bone lies over the torso's quadrilateral took a pixel of it (an arm over the body:
// whether it is in front is not known here).
// part CV_8U: which part took each pixel (0 = none, 1 + the limb's index in the list above, or
// kTorsoPart), so a caller can tell where one part's warp meets another's.
// warp_parts(a, from, to, size) = cv::remap(a, map_x, map_y, INTER_LINEAR) where covered, else 0.
struct PartWarpMaps {
  cv::Mat map_x, map_y, coverage, contested, part;
};
// The labels of `part`: limbs in the order of the comment above (right upper arm, forearm, left
// upper arm, forearm, right thigh, shin, left thigh, shin, neck, head), then the torso.
enum PartLabel : uint8_t { kNoPart = 0, kNeckPart = 9, kHeadPart = 10, kTorsoPart = 11 };
PartWarpMaps part_warp_maps(const BodyKeypoints& from, const BodyKeypoints& to, int size);

// CV_8UC4 warps -> [B, 4, S, S]: RGB in [-1, 1] (0 where not covered), coverage in [0, 1].
torch::Tensor part_warp_tensor(const std::vector<cv::Mat>& warps);

// The decoder's shape input (VUNetImpl::decode) for the poses `to`: their stickmen, followed with
// network.warp_appearance by the part warps of appearance[i] (joints from[i]) onto to[i];
// `appearance` and `from` are then one per pose, else unused (may be empty).
torch::Tensor decoder_shape_input(const AppearanceOptions& options, const std::vector<BodyKeypoints>& to,
                                  const std::vector<cv::Mat>& appearance, const std::vector<BodyKeypoints>& from);

}  // namespace reenact::appearance
