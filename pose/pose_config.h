// Reading the pose stage's YAML settings (configs/pose/default.yaml documents every key) into the
// tracker and lifting options. Error(kConfig) naming the file and key for a bad value or an
// unknown key.
//
//   PoseConfig c = read_pose_config("configs/pose/default.yaml");
#pragma once

#include <string>

#include "pose/lifting.h"
#include "pose/tracker.h"

namespace reenact::pose {

struct PoseConfig {
  TrackerOptions tracker;
  LiftOptions lifting;
};

PoseConfig read_pose_config(const std::string& yaml_path);

// Every setting of `c` as one line of text: equal settings, equal text (whatever file or flags
// they came from), so caches key on what was computed, not on how it was asked for.
std::string settings_text(const PoseConfig& c);

}  // namespace reenact::pose
