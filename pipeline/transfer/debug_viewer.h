// Frame-by-frame debugging of a transfer or sample (`--debug DIR`): per output frame the panels
// source (its frame and skeleton), skeleton (the re-enacted pose), stickman (the renderer's shape
// input), crop (the rendered crop), alpha and composite as frames/NNNNN_<panel>.png; run.json
// (settings, versions, per-stage timings, behavior codes, d_β per window); and index.html, a
// viewer that works from the file system (no server: its data is a <script> file, data.js):
// slider, arrow keys (←/→ one frame, Home/End), play/pause (space), all panels side by side and
// joint-trajectory plots with the current frame marked; the target's clean plate (plate.png) and
// its camera fit per frame (hand-held targets, transfer/backdrop.h).
//
// The folder is written as DIR.part and renamed to DIR by finish(), so an interrupted run leaves
// no half debug folder; an existing DIR is replaced only if it is a reenact debug folder.
//
//   DebugWriter debug("dbg");
//   debug.add(t, frame);  ...;  debug.finish(run_json);
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "appearance/stickman.h"

namespace reenact::pipeline {

struct DebugFrame {
  cv::Mat source, skeleton, stickman, crop, alpha, composite;  // any size; frame-sized ones are shrunk
  std::optional<appearance::BodyKeypoints> source_joints;     // source image px
  appearance::BodyKeypoints result_joints;                     // target image px
};

class DebugWriter {
 public:
  // Error(kOutput) if DIR exists and is not a debug folder, or cannot be created.
  explicit DebugWriter(const std::string& dir, int max_panel_height = 360);
  ~DebugWriter();  // without finish(): DIR.part is removed
  DebugWriter(const DebugWriter&) = delete;
  DebugWriter& operator=(const DebugWriter&) = delete;

  // Frames in order from 0, each with the panels frame 0 had (an empty one is skipped).
  void add(const DebugFrame& frame);
  // Image sizes of the source and target (for the trajectory plots).
  void set_sizes(int source_w, int source_h, int target_w, int target_h);
  // The target's background: its clean plate (plate.png; a hand-held target's is in the reference
  // frame), how frames were composited, and per output frame the camera fit of the target frame
  // it follows ({target_frame, corner_shift_px, rms_px, inlier_fraction, ok}), plotted by the viewer.
  void set_camera(const cv::Mat& plate, const nlohmann::json& camera);
  // Where the body was placed (pipeline/transfer/placement.h), plotted top-down by the viewer:
  // {root, region: [[x, z]...] cells of region_cell_m the camera sees, source_path, placed_path}.
  void set_placement(const nlohmann::json& placement) { placement_ = placement; }
  // Writes run.json, data.js and index.html and renames DIR.part to DIR.
  void finish(const nlohmann::json& run);
  static const char* panels[6];

 private:
  std::string dir_, part_;
  int max_h_;
  int64_t frames_ = 0;
  int sizes_[4] = {1, 1, 1, 1};
  std::vector<std::string> present_;  // the panels frame 0 has (sample: no source)
  nlohmann::json source_xy_ = nlohmann::json::array(), result_xy_ = nlohmann::json::array();
  nlohmann::json camera_, placement_;
  bool finished_ = false;
};

// The viewer page itself (static; reads data.js).
const char* debug_viewer_html();

}  // namespace reenact::pipeline
