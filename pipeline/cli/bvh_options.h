// The BVH export options shared by `motion convert` and `behavior transfer|sample --bvh`.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "io/mocap/bvh_writer.h"

namespace reenact::pipeline {

// --bvh-unit, --rotation-order, --up.
void add_bvh_options(CLI::App* cmd, io::BvhWriteOptions& options);

// write_bvh, then one log line with the frames and what was filled in.
void write_bvh_logged(const PoseSequence& body, const std::string& path, const io::BvhWriteOptions& options);

}  // namespace reenact::pipeline
