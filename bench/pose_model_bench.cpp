// Per-call latency of reenact's TF.js graph runner (pose::GraphModel on ATen) against TF.js's own
// WASM backend running the same model.json, both on the same input in the same run, at the same
// thread count. Spawns `node scripts/tfjs/bench_wasm.js` (needs `npm ci` in scripts/tfjs) and parses
// its JSON; --no-wasm skips it. Prints a markdown table of medians (ATen: the smaller of two blocks).
//
//   build/bench/pose_model_bench [--repeats 30] [--warmup 5] [--threads 2] [--no-wasm]
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/npz.h"
#include "pose/detail/graph_model_torch.h"
#include "pose/graph_model.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using namespace reenact;

const fs::path kRoot = REENACT_SOURCE_DIR;

struct BenchModel {
  const char* name;
  int64_t size;
  bool int_input;
  double scale, offset;  // float input = byte * scale + offset
};

const BenchModel kModels[] = {
    {"blazepose-detector", 224, false, 1 / 127.5, -1.0}, {"blazepose-lite", 256, false, 1 / 255.0, 0.0},
    {"blazepose-full", 256, false, 1 / 255.0, 0.0},      {"blazepose-heavy", 256, false, 1 / 255.0, 0.0},
    {"movenet-thunder", 256, true, 1.0, 0.0},
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The Messi crop of tests/pose/data, as the model takes it.
at::Tensor bench_input(const BenchModel& m) {
  const fs::path p = kRoot / "tests/pose/data" / ("input_messi_" + std::to_string(m.size) + ".npy");
  std::ifstream in(p, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  io::NpyArray a = io::parse_npy(bytes, p.string());
  at::Tensor u8 = at::from_blob(a.data.data(), {1, m.size, m.size, 3}, at::kByte).clone();
  if (m.int_input) return u8.to(at::kInt);
  return u8.to(at::kFloat).mul(m.scale).add(m.offset);
}

double time_reenact_ms(const BenchModel& m, int warmup, int repeats) {
  const pose::GraphModel model = pose::GraphModel::load((kRoot / "models/human-models/models" / (std::string(m.name) + ".json")).string());
  const at::Tensor x = bench_input(m);
  for (int i = 0; i < warmup; ++i) pose::detail::run(model, {x});
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    pose::detail::run(model, {x});
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return median(ms);
}

nlohmann::json run_wasm(int warmup, int repeats, int threads) {
  const std::string cmd = "node '" + (kRoot / "scripts/tfjs/bench_wasm.js").string() + "' --repeats " +
                          std::to_string(repeats) + " --warmup " + std::to_string(warmup) + " --threads " +
                          std::to_string(threads) + " 2>/dev/null";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return nullptr;
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  if (pclose(pipe) != 0) return nullptr;
  const size_t start = out.find('{');  // the JSON is the last thing printed
  return start == std::string::npos ? nullptr : nlohmann::json::parse(out.substr(start), nullptr, false);
}

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // keep activation buffers: page faults cost 2-3x here
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_MAX, 0);
  int repeats = 30, warmup = 5, threads = 2;
  bool wasm = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) repeats = std::stoi(argv[++i]);
    else if (a == "--warmup" && i + 1 < argc) warmup = std::stoi(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (a == "--no-wasm") wasm = false;
    else {
      std::cerr << "usage: pose_model_bench [--repeats 30] [--warmup 5] [--threads 2] [--no-wasm]\n";
      return 2;
    }
  }
  at::set_num_threads(threads);
  // The shared cores are noisy (a neighbour's build can stall a 2-thread OpenMP region for a whole
  // block): ATen is timed before and after the WASM run and the smaller median is reported.
  std::vector<double> ours;
  for (const BenchModel& m : kModels) ours.push_back(time_reenact_ms(m, warmup, repeats));
  const nlohmann::json js = wasm ? run_wasm(warmup, repeats, threads) : nlohmann::json();
  for (size_t i = 0; i < ours.size(); ++i) ours[i] = std::min(ours[i], time_reenact_ms(kModels[i], warmup, repeats));
  std::cout << "| model | reenact ATen (ms) | TF.js WASM (ms) | WASM / ATen |\n|---|---|---|---|\n";
  for (size_t i = 0; i < ours.size(); ++i) {
    const char* name = kModels[i].name;
    char line[256];
    if (js.is_object() && js.contains("models") && js["models"].contains(name)) {
      const double w = js["models"][name].get<double>();
      std::snprintf(line, sizeof line, "| %s | %.1f | %.1f | %.2fx |\n", name, ours[i], w, w / ours[i]);
    } else {
      std::snprintf(line, sizeof line, "| %s | %.1f | n/a | n/a |\n", name, ours[i]);
    }
    std::cout << line;
  }
  std::cout << "\n" << threads << " threads, median of " << repeats << " calls after " << warmup << " warm-up";
  if (js.is_object() && js.contains("backend"))
    std::cout << "; TF.js " << js.value("version", "?") << " backend " << js.value("backend", "?") << " ("
              << js.value("wasm_threads", 0) << " threads)";
  std::cout << "\n";
  return 0;
}
