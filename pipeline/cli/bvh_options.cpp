#include "pipeline/cli/bvh_options.h"

#include <spdlog/spdlog.h>

namespace reenact::pipeline {

void add_bvh_options(CLI::App* cmd, io::BvhWriteOptions& options) {
  // Not --unit: that already names the length unit of an input BVH.
  cmd->add_option("--bvh-unit", options.unit, "Length unit of a written BVH: cm or m")
      ->capture_default_str()
      ->check(CLI::IsMember({"cm", "m"}));
  cmd->add_option("--rotation-order", options.rotation_order, "Order of a written BVH's rotation channels")
      ->capture_default_str()
      ->check(CLI::IsMember({"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}));
  cmd->add_option("--up", options.up, "Up axis of a written BVH: y (the BVH convention) or z")
      ->capture_default_str()
      ->check(CLI::IsMember({"y", "z"}));
}

void write_bvh_logged(const PoseSequence& body, const std::string& path, const io::BvhWriteOptions& options) {
  const io::BvhWriteReport r = io::write_bvh(body, path, options);
  spdlog::info("wrote '{}': {} frames at {:g} fps, {}, {} up, rotations {}", path, r.frames, body.fps, options.unit,
               options.up, options.rotation_order);
  if (r.interpolated + r.held > 0)
    spdlog::warn("'{}': {} frames without a pose were interpolated between their neighbours, {} at the ends held",
                 path, r.interpolated, r.held);
}

}  // namespace reenact::pipeline
