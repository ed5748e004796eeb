#include "pose/pose_config.h"

#include <fmt/format.h>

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
    in.read("scene_verticals", c.lifting.scene_verticals);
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

std::string settings_text(const PoseConfig& c) {
  const TrackerOptions& t = c.tracker;
  auto euro = [](const OneEuroOptions& e) { return fmt::format("{:.9g}/{:.9g}/{:.9g}", e.min_cutoff_hz, e.beta, e.derivative_cutoff_hz); };
  const LiftOptions& l = c.lifting;
  return fmt::format("det={:.9g} pose={:.9g} refine={} seg={} smooth={} lm={} aux={} world={} person={}/{}/{:.9g},{:.9g} "
                     "sides={}/{:.9g}/{:.9g} tile={} | focal={:.9g} fov={:.9g} estimate={} metadata={:.9g} verticals={}",
                     t.min_detection_score, t.min_pose_score, t.refine_with_heatmap, t.segmentation, t.smoothing,
                     euro(t.landmark_filter), euro(t.aux_filter), euro(t.world_filter), static_cast<int>(t.person),
                     t.person_index, t.near_px.x(), t.near_px.y(), t.keep_sides, t.side_override_cost,
                     t.side_jump_margin, t.tile_px, l.focal_px, l.horizontal_fov_deg, l.estimate_focal,
                     l.metadata_focal_px, l.scene_verticals);
}

}  // namespace reenact::pose
