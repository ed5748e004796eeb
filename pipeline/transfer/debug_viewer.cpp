#include "pipeline/transfer/debug_viewer.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"
#include "pipeline/process/file_output.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

nlohmann::json joints_json(const appearance::BodyKeypoints& k) {
  nlohmann::json a = nlohmann::json::array();
  for (int j = 0; j < 17; ++j) a.push_back({std::round(k.px[j].x() * 10) / 10, std::round(k.px[j].y() * 10) / 10});
  return a;
}

}  // namespace

const char* DebugWriter::panels[6] = {"source", "skeleton", "stickman", "crop", "alpha", "composite"};

DebugWriter::DebugWriter(const std::string& dir, int max_panel_height)
    : dir_(fs::absolute(dir).lexically_normal().string()), part_(dir_ + ".part"), max_h_(max_panel_height) {
  if (fs::exists(dir_) && !(fs::is_directory(dir_) && (fs::exists(fs::path(dir_) / "run.json") || fs::is_empty(dir_))))
    throw Error(ErrorCode::kOutput, "--debug '" + dir + "' exists and is not a reenact debug folder; give a new folder");
  const fs::path parent = fs::path(dir_).parent_path();
  if (!fs::is_directory(parent))
    throw Error(ErrorCode::kOutput, "cannot write --debug '" + dir + "': folder '" + parent.string() + "' does not exist");
  std::error_code ec;
  fs::remove_all(part_, ec);
  fs::create_directories(fs::path(part_) / "frames", ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot create '" + part_ + "': " + ec.message());
}

DebugWriter::~DebugWriter() {
  if (finished_) return;
  std::error_code ec;
  fs::remove_all(part_, ec);
}

void DebugWriter::set_sizes(int sw, int sh, int tw, int th) { sizes_[0] = sw, sizes_[1] = sh, sizes_[2] = tw, sizes_[3] = th; }

void DebugWriter::set_camera(const cv::Mat& plate, const nlohmann::json& camera) {
  cv::Mat img = plate;
  if (img.rows > max_h_) {
    const int w = static_cast<int>(std::lround(img.cols * double(max_h_) / img.rows));
    cv::resize(img, img, {w, max_h_}, 0, 0, cv::INTER_AREA);
  }
  write_png(img, fs::path(part_) / "plate.png");
  camera_ = camera;
}

void DebugWriter::add(const DebugFrame& f) {
  const cv::Mat* images[6] = {&f.source, &f.skeleton, &f.stickman, &f.crop, &f.alpha, &f.composite};
  for (int p = 0; p < 6; ++p) {
    if (frames_ == 0 && !images[p]->empty()) present_.push_back(panels[p]);
    if (images[p]->empty()) continue;
    cv::Mat img = *images[p];
    if (img.rows > max_h_) {
      const int w = static_cast<int>(std::lround(img.cols * double(max_h_) / img.rows));
      cv::resize(img, img, {w, max_h_}, 0, 0, cv::INTER_AREA);
    }
    char name[64];
    std::snprintf(name, sizeof name, "%05lld_%s.png", static_cast<long long>(frames_), panels[p]);
    write_png(img, fs::path(part_) / "frames" / name);
  }
  source_xy_.push_back(f.source_joints ? joints_json(*f.source_joints) : nlohmann::json());
  result_xy_.push_back(joints_json(f.result_joints));
  ++frames_;
}

void DebugWriter::finish(const nlohmann::json& run) {
  write_text_file(run.dump(2) + "\n", fs::path(part_) / "run.json");
  nlohmann::json data = {{"frames", frames_},
                         {"panels", present_},
                         {"source_size", {sizes_[0], sizes_[1]}},
                         {"target_size", {sizes_[2], sizes_[3]}},
                         {"source_joints", source_xy_},
                         {"result_joints", result_xy_},
                         {"camera", camera_},
                         {"placement", placement_},
                         {"run", run}};
  write_text_file("window.REENACT_DEBUG = " + data.dump() + ";\n", fs::path(part_) / "data.js");
  write_text_file(debug_viewer_html(), fs::path(part_) / "index.html");
  std::error_code ec;
  if (fs::exists(dir_)) fs::remove_all(dir_, ec);
  fs::rename(part_, dir_, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot rename '" + part_ + "' to '" + dir_ + "': " + ec.message());
  finished_ = true;
}

const char* debug_viewer_html() {
  return R"HTML(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>reenact debug</title>
<style>
  body { font: 14px sans-serif; margin: 12px; background: #f4f4f4; color: #222; }
  header { display: flex; gap: 12px; align-items: center; margin-bottom: 10px; }
  #slider { flex: 1; }
  #panels { display: flex; flex-wrap: wrap; gap: 8px; align-items: flex-start; }
  figure { margin: 0; background: #fff; padding: 4px; border: 1px solid #ccc; }
  figure img { display: block; max-width: none; }
  figcaption { font-size: 12px; color: #555; }
  #plots, #camera:not([hidden]) { display: flex; gap: 8px; margin-top: 10px; align-items: flex-start; }
  canvas { background: #fff; border: 1px solid #ccc; }
  pre { background: #fff; border: 1px solid #ccc; padding: 8px; max-height: 300px; overflow: auto; font-size: 12px; }
</style>
</head>
<body>
<header>
  <button id="play" type="button">play</button>
  <span>frame <b id="frame">0</b> / <span id="count">0</span></span>
  <input id="slider" type="range" min="0" value="0" step="1">
  <span id="dbeta"></span>
</header>
<div id="panels"></div>
<div id="plots">
  <canvas id="plot-result" width="520" height="220"></canvas>
  <canvas id="plot-source" width="520" height="220"></canvas>
  <canvas id="plot-floor" width="260" height="220" hidden></canvas>
</div>
<div id="camera" hidden>
  <figure><img id="plate" src="plate.png" alt="clean plate"><figcaption id="camera-caption">clean plate</figcaption></figure>
  <canvas id="plot-camera" width="520" height="220"></canvas>
</div>
<pre id="run"></pre>
<script src="data.js"></script>
<script>
(function () {
  "use strict";
  const D = window.REENACT_DEBUG;
  const N = D.frames;
  const slider = document.getElementById("slider");
  const panels = document.getElementById("panels");
  const imgs = {};
  let frame = 0, timer = null;
  const pad = (i) => String(i).padStart(5, "0");
  D.panels.forEach((p) => {
    const fig = document.createElement("figure");
    const img = document.createElement("img");
    img.id = "panel-" + p;
    img.alt = p;
    const cap = document.createElement("figcaption");
    cap.textContent = p;
    fig.appendChild(img);
    fig.appendChild(cap);
    panels.appendChild(fig);
    imgs[p] = img;
  });
  slider.max = String(Math.max(N - 1, 0));
  document.getElementById("count").textContent = String(N);
  document.getElementById("run").textContent = JSON.stringify(D.run, null, 2);
  // Trajectories of wrists and ankles (H36M-17: 3 R ankle, 6 L ankle, 13 L wrist, 16 R wrist).
  const JOINTS = [[3, "R ankle", "#d33"], [6, "L ankle", "#36c"], [16, "R wrist", "#e80"], [13, "L wrist", "#2a2"]];
  function plot(id, title, series, size) {
    const c = document.getElementById(id), g = c.getContext("2d");
    g.clearRect(0, 0, c.width, c.height);
    g.fillStyle = "#222";
    g.fillText(title + " (image y, top = 0)", 6, 12);
    const x = (t) => 30 + (c.width - 40) * (N > 1 ? t / (N - 1) : 0);
    const y = (v) => 20 + (c.height - 30) * Math.min(Math.max(v / size[1], 0), 1);
    JOINTS.forEach(([j, name, col], k) => {
      g.strokeStyle = col;
      g.beginPath();
      let down = false;
      series.forEach((pts, t) => {
        if (!pts) { down = false; return; }
        if (down) g.lineTo(x(t), y(pts[j][1])); else g.moveTo(x(t), y(pts[j][1]));
        down = true;
      });
      g.stroke();
      g.fillStyle = col;
      g.fillText(name, c.width - 60, 24 + 12 * k);
    });
    g.strokeStyle = "#000";
    g.beginPath();
    g.moveTo(x(frame), 16);
    g.lineTo(x(frame), c.height - 6);
    g.stroke();
  }
  // The target camera's fit per output frame: corner motion against the reference (left axis,
  // px) and the fit's residual (right axis, px); failed frames marked red.
  const C = D.camera;
  if (C && C.frames) {
    document.getElementById("camera").hidden = false;
    document.getElementById("camera-caption").textContent = "clean plate (" + C.compositing + "): " + C.summary;
  }
  function plotCamera() {
    if (!C || !C.frames) return;
    const c = document.getElementById("plot-camera"), g = c.getContext("2d");
    g.clearRect(0, 0, c.width, c.height);
    const F = C.frames, n = F.length;
    const maxShift = Math.max(1, ...F.map((f) => f.corner_shift_px)), maxRms = Math.max(0.5, ...F.map((f) => f.rms_px));
    const x = (t) => 30 + (c.width - 40) * (n > 1 ? t / (n - 1) : 0);
    const y = (v, m) => c.height - 10 - (c.height - 30) * Math.min(v / m, 1);
    g.fillStyle = "#222";
    g.fillText("camera: corner motion (0-" + maxShift.toFixed(1) + " px), fit rms (0-" + maxRms.toFixed(2) + " px)", 6, 12);
    [["corner_shift_px", maxShift, "#36c"], ["rms_px", maxRms, "#e80"]].forEach(([k, m, col]) => {
      g.strokeStyle = col;
      g.beginPath();
      F.forEach((f, t) => (t ? g.lineTo(x(t), y(f[k], m)) : g.moveTo(x(t), y(f[k], m))));
      g.stroke();
    });
    g.fillStyle = "#d00";
    F.forEach((f, t) => { if (!f.ok) g.fillRect(x(t) - 1, c.height - 8, 2, 6); });
    g.strokeStyle = "#000";
    g.beginPath();
    g.moveTo(x(frame), 16);
    g.lineTo(x(frame), c.height - 6);
    g.stroke();
  }
  // Top-down (x right, z down the page = towards the camera): the floor cells the camera sees
  // (green), the source's path (grey), the placed path (blue), the body now (black).
  const P = D.placement;
  function plotFloor() {
    if (!P || !P.placed_path || !P.placed_path.length) return;
    const c = document.getElementById("plot-floor"), g = c.getContext("2d");
    c.hidden = false;
    g.clearRect(0, 0, c.width, c.height);
    const all = P.region.concat(P.source_path, P.placed_path);
    const xs = all.map((p) => p[0]), zs = all.map((p) => p[1]);
    const x0 = Math.min(...xs) - 0.3, x1 = Math.max(...xs) + 0.3, z0 = Math.min(...zs) - 0.3, z1 = Math.max(...zs) + 0.3;
    const k = Math.min((c.width - 12) / (x1 - x0), (c.height - 24) / (z1 - z0));
    const X = (v) => 6 + (v - x0) * k, Z = (v) => 18 + (v - z0) * k;
    g.fillStyle = "#222";
    // The mode, the region kind (the camera's picture, or the footprint fallback) and the
    // smallest stride; why a fallback was taken on hover.
    const kind = P.region_kind ? ", " + P.region_kind : "";
    const stride = P.scale != null && P.scale < 1 ? ", stride x" + P.scale.toFixed(2) : "";
    g.fillText("floor from above (" + P.root + kind + stride + "): seen, source, placed", 6, 12);
    c.title = P.note || "";
    g.fillStyle = "rgba(60,180,60,0.35)";
    const cell = (P.region_cell_m || 0.25) * k;
    P.region.forEach((p) => g.fillRect(X(p[0]) - cell / 2, Z(p[1]) - cell / 2, cell, cell));
    [[P.source_path, "#999"], [P.placed_path, "#36c"]].forEach(([path, col]) => {
      g.strokeStyle = col;
      g.beginPath();
      path.forEach((p, t) => (t ? g.lineTo(X(p[0]), Z(p[1])) : g.moveTo(X(p[0]), Z(p[1]))));
      g.stroke();
    });
    const now = P.placed_path[Math.min(Math.round(frame * (P.placed_path.length - 1) / Math.max(N - 1, 1)), P.placed_path.length - 1)];
    g.fillStyle = "#000";
    g.beginPath();
    g.arc(X(now[0]), Z(now[1]), 3, 0, 2 * Math.PI);
    g.fill();
  }
  function show(i) {
    frame = Math.min(Math.max(i, 0), Math.max(N - 1, 0));
    slider.value = String(frame);
    document.getElementById("frame").textContent = String(frame);
    D.panels.forEach((p) => { imgs[p].src = "frames/" + pad(frame) + "_" + p + ".png"; });
    const w = (D.run.windows || []).find((w) => frame >= w.first_output_frame && frame < w.end_output_frame);
    document.getElementById("dbeta").textContent = !w ? "" : "window " + w.index + (w.d_beta == null ? "" : ", d_beta " + w.d_beta.toFixed(3));
    plot("plot-result", "re-enacted", D.result_joints, D.target_size);
    plot("plot-source", "source", D.source_joints, D.source_size);
    plotCamera();
    plotFloor();
  }
  function toggle() {
    if (timer) { clearInterval(timer); timer = null; document.getElementById("play").textContent = "play"; return; }
    document.getElementById("play").textContent = "pause";
    timer = setInterval(() => show(frame + 1 < N ? frame + 1 : 0), 1000 / (D.run.fps || 25));
  }
  slider.addEventListener("input", () => show(parseInt(slider.value, 10)));
  document.getElementById("play").addEventListener("click", toggle);
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight") show(frame + 1);
    else if (e.key === "ArrowLeft") show(frame - 1);
    else if (e.key === "Home") show(0);
    else if (e.key === "End") show(N - 1);
    else if (e.key === " ") toggle();
    else return;
    e.preventDefault();
  });
  show(0);
})();
</script>
</body>
</html>
)HTML";
}

}  // namespace reenact::pipeline
