#include "pose/pose_config.h"

#include "io/config_reader.h"

namespace reenact::pose {

PoseConfig read_pose_config(const std::string& path) {
  const YAML::Node root = io::load_yaml_file(path);
  PoseConfig c;
  io::ConfigReader top(root, path);
  if (const YAML::Node t = top.child("tracker")) {
    io::ConfigReader in(t, path + ":tracker");
    in.read("min_detection_score", c.tracker.min_detection_score);
    in.read("min_pose_score", c.tracker.min_pose_score);
    in.read("refine_with_heatmap", c.tracker.refine_with_heatmap);
    in.read("segmentation", c.tracker.segmentation);
    in.read("tile_px", c.tracker.tile_px);
    in.read("keep_sides", c.tracker.keep_sides);
    in.read("side_override_cost", c.tracker.side_override_cost);
    in.read("side_jump_margin", c.tracker.side_jump_margin);
    in.reject_unknown();
  }
  if (const YAML::Node s = top.child("smoothing")) {
    io::ConfigReader in(s, path + ":smoothing");
    in.read("enabled", c.tracker.smoothing);
    if (const YAML::Node n = in.child("landmarks")) c.tracker.landmark_filter = read_one_euro(n, path + ":smoothing.landmarks");
    if (const YAML::Node n = in.child("aux")) c.tracker.aux_filter = read_one_euro(n, path + ":smoothing.aux");
    if (const YAML::Node n = in.child("world")) c.tracker.world_filter = read_one_euro(n, path + ":smoothing.world");
    in.reject_unknown();
  }
  if (const YAML::Node l = top.child("lifting")) {
    io::ConfigReader in(l, path + ":lifting");
    in.read("focal_px", c.lifting.focal_px);
    in.read("horizontal_fov_deg", c.lifting.horizontal_fov_deg);
    in.read("estimate_focal", c.lifting.estimate_focal);
    in.reject_unknown();
  }
  top.reject_unknown();
  try {
    c.tracker.validate();
    c.lifting.validate();
  } catch (const Error& e) {
    throw Error(ErrorCode::kConfig, path + ": " + e.what());
  }
  return c;
}

}  // namespace reenact::pose
