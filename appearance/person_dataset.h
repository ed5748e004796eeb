// PersonDataset: the training data of the appearance renderer, made from videos of people.
//
// For every frame with a pose: a person-centred square crop (CropBox from the 17 H36M joints,
// smoothed over time; the box is stored so a render can be pasted back), the person mask
// (BlazePose's segmentation, cropped the same way), the 17 joints and the 33 BlazePose landmarks
// in crop pixels. Each video is one appearance (`person`). Split by time: the last
// held_out_fraction of each video is held out, and the gap_s before it is dropped (neighbouring
// frames are near-duplicates; a random split would leak).
//
// File (.npz, numpy.load-able):
//   images    uint8   [N, S, S, 3]  BGR crops          masks  uint8 [N, S, S] (255 = person)
//   joints    float32 [N, 17, 3]    x, y crop px, visibility (H36M-17, io/core/skeleton.h order)
//   landmarks float32 [N, 33, 3]    x, y crop px, visibility (BlazePose order)
//   boxes     float64 [N, 3]        cx, cy, side in the video's pixels
//   person int32 [N], frame int64 [N], pts_s float64 [N], held_out bool [N]
//   videos <U [V], video_size int32 [V, 2] (w, h), fps float64 [V], crop_size int32, format <U
//
//   PersonDataset d = build_person_dataset({pose::track_video("a.mp4", masks_on)}, {}, progress);
//   save_person_dataset(d, "person.npz");
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "appearance/person_crop.h"
#include "appearance/stickman.h"

namespace reenact::pose {
struct VideoTrack;
}  // namespace reenact::pose

namespace reenact::appearance {

struct PersonFrame {
  int person = 0;            // index into PersonDataset::videos
  int64_t frame = 0;         // frame index in its video
  double pts_s = 0;
  bool held_out = false;
  CropBox box;               // in the video's pixels
  cv::Mat image;             // CV_8UC3 BGR, S x S
  cv::Mat mask;              // CV_8U, S x S, 255 = person
  BodyKeypoints joints;      // crop px
  std::array<Eigen::Vector3f, 33> landmarks{};  // x, y crop px, visibility
};

struct VideoEntry {
  std::string path;
  int width = 0, height = 0;
  double fps = 0;
};

struct PersonDataset {
  int crop_size = 256;
  std::vector<VideoEntry> videos;
  std::vector<PersonFrame> frames;
  std::vector<int> indices(bool held_out, int person = -1) const;  // person -1: all
};

// Where the person mask comes from: BlazePose's segmentation (the tracked person only, 0/255) or
// RVM's alpha matte (pose/matting.h: soft edges, hair; every person in the picture, so it is kept
// only inside the tracked person's BlazePose mask dilated by 5 % of the frame's longer side).
enum class MaskSource { kBlazePose, kRvm };
MaskSource parse_mask_source(const std::string& name);  // "blazepose" | "rvm"; Error(kUsage)
const char* to_string(MaskSource source);

struct DatasetOptions {
  int crop_size = 256;             // pixels; must equal the model's network.resolution
  MaskSource mask = MaskSource::kBlazePose;
  std::string models_dir;          // the RVM model's folder; empty = pose::default_models_dir()
  CropOptions crop;
  double held_out_fraction = 0.15; // last part of each video, by time
  double gap_s = 1.0;              // dropped before the held-out part
  int min_train_frames = 20;       // fewer usable frames in a video is an error (kInput)
  void validate() const;           // Error(kConfig)
};

struct DatasetProgress {
  std::function<void(const std::string& video, int64_t done, int64_t total)> frame;  // frames decoded
};

// The crops of each video from its pose track with masks (pose::track_video, masks on), so the
// data follows whatever landmark model and settings tracked it. Error(kNoPerson) naming the video
// when it has nobody in it; Error(kInput) when too few frames have a pose, or a track has no masks.
PersonDataset build_person_dataset(const std::vector<pose::VideoTrack>& tracks, const DatasetOptions& options,
                                   const DatasetProgress& progress = {});
// The same, one video at a time (a track with masks is large: many videos are tracked one by one).
void add_person_video(PersonDataset& data, const pose::VideoTrack& track, const DatasetOptions& options,
                      const DatasetProgress& progress = {});

void save_person_dataset(const PersonDataset& data, const std::string& path);  // atomic; Error(kOutput)
// Error(kInput) naming the file: missing, not a person dataset, inconsistent arrays.
PersonDataset load_person_dataset(const std::string& path);

}  // namespace reenact::appearance
