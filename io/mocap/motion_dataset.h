// Motion datasets for the behavior model: clips from folders of mocap files, mapped to H36M-17,
// resampled (25 Hz), cut into windows (51 frames, never across clips), each window put in the
// canonical frame of its first frame, split into train/test by subject or clip with no leakage,
// with z-score statistics from the training windows only. Built from a YAML config
// (configs/motion/*.yaml, every field documented there), saved as one .npz.
//
// Labels: action from the CMU index descriptions (cmu_index), Bandai Namco's content labels
// (bandai), or the reader's own label / file name (filename). The same CMU take can exist in
// several conversions (ASF/AMC, cgspeed BVH, iClone): with dedupe_cmu_takes only the first source
// listed keeps it.
//
//   MotionDataset data = build_dataset(read_dataset_options("configs/motion/cmu.yaml"), {});
//   save_dataset(data, "cmu.npz");  std::cout << summary_table(data);
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "io/core/motion.h"
#include "io/mocap/motion_file.h"

namespace reenact::io {

struct MotionSource {
  std::string name;       // short name for the summary ("cmu_asf_amc")
  std::string path;       // folder (searched recursively) or file, relative to data_root
  std::string manifest;   // instead of path: a text file listing motion files (relative to data_root),
                          // one per line, '#' starts a comment
  std::string extension;  // files to take: ".bvh", ".amc", ".txt", ".npz"
  std::string match;      // only file names containing this (empty: all)
  std::string licence;    // printed in the summary and stored per clip
  std::string labels = "filename";  // cmu_index | bandai | filename
  std::string split_by = "subject"; // subject | clip: the unit that never straddles train/test
  MotionReadOptions read;           // unit, fps, asf, character, rig_mapping
  int skip_start_frames = 0;        // frames dropped at the start (iClone files begin with a T-pose)
};

struct DatasetOptions {
  std::string data_root = "../shared/data";  // relative to the working directory
  double fps = 25.0;            // the paper's rate (Human3.6M 50 Hz subsampled by 2)
  int window = 51;              // frames per sample: 50 encoded + 1 (the paper's protocol)
  int stride = 10;              // frames between window starts (overlap augments small data)
  double test_fraction = 0.2;   // share of split units (subjects or clips) held out
  uint64_t seed = 0;            // for the split
  bool dedupe_cmu_takes = true;
  std::string cmu_index = "cmu_mocap/index/cmu-mocap-index.csv";  // relative to data_root
  CanonicalOptions canonical;
  std::vector<MotionSource> sources;
  std::string config_text;      // the YAML it came from, stored with the dataset
  void validate() const;
};

// Error(kConfig) naming file and field for a bad value or an unknown key.
DatasetOptions read_dataset_options(const std::string& yaml_path);
// The `canonical:` mapping of a dataset config (also stored in behavior model files); `where`
// names it in errors.
CanonicalOptions read_canonical_options(const YAML::Node& node, const std::string& where);

struct DatasetClip {
  std::string source;   // MotionSource::name
  std::string path;
  std::string subject;
  std::string action;
  std::string licence;
  int64_t frames = 0;   // at the dataset's fps
  bool test = false;
  int64_t windows = 0;
};

struct MotionDataset {
  double fps = 25.0;
  int window = 51;
  std::string config_text;
  std::vector<DatasetClip> clips;
  std::vector<std::string> actions;  // sorted; window action ids index it
  // Windows, canonical metres: [n][window][17][3].
  std::vector<float> train, test;
  std::vector<int32_t> train_clip, test_clip;    // index into clips
  std::vector<int32_t> train_start, test_start;  // first frame in the clip
  std::vector<int32_t> train_action, test_action;
  std::vector<float> mean, std;  // [51] over every frame of every training window
  int64_t train_windows() const { return static_cast<int64_t>(train_clip.size()); }
  int64_t test_windows() const { return static_cast<int64_t>(test_clip.size()); }
};

using DatasetProgress = std::function<void(int64_t done, int64_t total)>;

MotionDataset build_dataset(const DatasetOptions& options, const DatasetProgress& progress = {});
void save_dataset(const MotionDataset& data, const std::string& path);
MotionDataset load_dataset(const std::string& path);
// Markdown: per source and licence, clips, frames, hours, actions, windows per split; totals.
std::string summary_table(const MotionDataset& data);

// CMU description ("walk on uneven terrain", "basketball - forward dribble") -> action class.
std::string cmu_action_class(const std::string& description);

}  // namespace reenact::io
