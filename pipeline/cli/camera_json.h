// The lifted camera's --json reports, shared by `reenact pose` and `reenact transfer` (the target's):
// where the focal length came from, and where "up" came from with the evidence for it
// (pose/lifting.h, pose/scene_verticals.h). Defined in pose.cpp.
#pragma once

#include <nlohmann/json.hpp>

#include "pose/lifting.h"

namespace reenact::pipeline {

nlohmann::json focal_json(const pose::LiftedCamera& cam);
nlohmann::json up_json(const pose::LiftedCamera& cam);

}  // namespace reenact::pipeline
