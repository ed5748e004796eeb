// The appearance renderer's cost on the CPU, against the same network written in PyTorch
// (scripts/bench/appearance_step.py, run with /usr/bin/python3: Debian's python3-torch on the same
// libtorch), one after the other in the same run at the same thread count, per config:
//   1. one training step of the VUNet generator: encode(appearance, its stickman) -> sample ->
//      decode(target stickman) -> L1 of the composite over grey (as appearance/trainer.cpp forms
//      it) + BCE of alpha + 1e-3 KL, backward, Adam (lr 5e-4, betas 0.5/0.9); random inputs, batch
//      training.batch, train() mode. Not the trainer's whole step: no perceptual term (BlazePose's
//      graph has no PyTorch twin) and no keypoint regressor;
//   2. rendering: the decoder alone at batch 1 with the posterior mean (encoded once), eval() and
//      NoGradGuard, in frames per second;
//   3. the peak RSS after the training steps, the parameter count, and (from the Python side's
//      convolution hooks) GMAC per image.
// Each side measures each config in a process of its own, so the peak RSS is that config's: the
// reenact side re-runs this binary with --worker. Both use reenact's heap settings (its process
// settings here, MALLOC_*_ env for Python) and the same ATen kernels (ATEN_CPU_CAPABILITY, set by
// the process settings on AVX-512 CPUs unless given). The parameter count and every named
// parameter shape are compared with the mirror; a mismatch is flagged and the exit code is 1.
//
//   build/bench/appearance_bench [--configs configs/appearance/cpu.yaml,configs/appearance/paper.yaml,
//                                 configs/appearance/cpu.yaml@256] [--threads 2] [--repeats 5]
//                                [--warmup 1] [--render-repeats 20] [--batch N] [--rounds 1] [--no-python]
//                                [--profile-render DIR] [--profile-step DIR] [--pytorch-channels-last]
// A config entry is a YAML path (relative ones are tried against the source tree too), optionally
// with @R to override network.resolution.
#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <sys/resource.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "appearance/appearance_options.h"
#include "appearance/renderer.h"
#include "appearance/vunet.h"
#include "io/core/error.h"
#include "pipeline/process/process_settings.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
namespace F = torch::nn::functional;
using namespace reenact;

const fs::path kRoot = REENACT_SOURCE_DIR;
constexpr double kKlWeight = 1e-3;

struct Settings {
  std::vector<std::string> configs = {"configs/appearance/cpu.yaml", "configs/appearance/paper.yaml",
                                      "configs/appearance/cpu.yaml@256"};
  int threads = 2, repeats = 5, warmup = 1, render_repeats = 20, render_warmup = 3;
  int batch = 0;  // 0: training.batch of each config
  // --rounds N: each config measured N times per side, alternating reenact, PyTorch, reenact, ...;
  // the table takes each side's best time (this VM's timings drift by ±25 % within the hour, and a
  // drift lands on both sides of a round) and lists every round's step ratio below it.
  int rounds = 1;
  bool python = true;
  std::string worker;  // internal: measure this one config and print its JSON
  // --profile-render DIR: chrome traces of 3 more bf16 renders per side, DIR/{reenact,pytorch}_bf16_render.json
  // (the last config's; compared by scripts/bench/trace_ops.py). A worker gets its trace file's path.
  std::string profile;
  // --profile-step DIR: the same for one training step after the timed ones, DIR/{reenact,pytorch}_step.json.
  std::string profile_step;
  // --pytorch-channels-last: the PyTorch side steps on channels-last inputs too (reenact's layout
  // on AVX-512 CPUs), to tell the layout's share of a difference from reenact's own kernels.
  bool pytorch_channels_last = false;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <typename Fn>
std::vector<double> times_ms(Fn&& fn, int warmup, int repeats) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    fn();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return ms;
}

// "path[@resolution]" -> the config's options with the resolution and batch overrides applied.
appearance::AppearanceOptions load_options(const std::string& entry, int batch) {
  const size_t at = entry.rfind('@');
  fs::path path = entry.substr(0, at);
  if (path.is_relative() && !fs::exists(path)) path = kRoot / path;
  appearance::AppearanceOptions o = appearance::read_appearance_options(path.string());
  if (at != std::string::npos) o.network.resolution = std::stoi(entry.substr(at + 1));
  if (batch > 0) o.training.batch = batch;
  o.validate();
  // The PyTorch mirror (scripts/bench/appearance_step.py) has the official shape input only.
  if (o.network.warp_appearance)
    throw Error(ErrorCode::kConfig, "'" + path.string() + "': network.warp_appearance has no PyTorch mirror; "
                                    "bench a config without it");
  return o;
}

std::string param_shapes(const torch::nn::Module& net) {
  std::ostringstream s;
  bool first = true;
  for (const auto& p : net.named_parameters()) {
    s << (first ? "" : ";") << p.key() << ":";
    for (int64_t d = 0; d < p.value().dim(); ++d) s << (d ? "x" : "") << p.value().size(d);
    first = false;
  }
  return s.str();
}

// One config, in this process: the JSON the parent reads.
nlohmann::json measure(const Settings& s) {
  const appearance::AppearanceOptions o = load_options(s.worker, s.batch);
  torch::manual_seed(0);
  appearance::VUNet net(o);
  net->set_channels_last(appearance::channels_last_for_training(o.training));  // as the trainer
  const int64_t B = o.training.batch, R = o.network.resolution, cs = o.stickman.channels;
  const bool alpha = o.network.alpha;
  const torch::Tensor appearance = torch::rand({B, 3, R, R}) * 2 - 1, appearance_stickman = torch::rand({B, cs, R, R});
  const torch::Tensor target = torch::rand({B, 3, R, R}) * 2 - 1, target_stickman = torch::rand({B, cs, R, R});
  const torch::Tensor mask = (torch::rand({B, 1, R, R}) > 0.5).to(torch::kFloat);
  torch::optim::Adam opt(net->parameters(),
                         torch::optim::AdamOptions(5e-4).betas(std::make_tuple(0.5, 0.9)));
  net->train();
  double loss_value = 0;
  auto step = [&] {
    opt.zero_grad();
    const appearance::Posterior q = net->encode(appearance, appearance_stickman);
    const torch::Tensor out = net->decode(target_stickman, q.sample(true));  // [B, 3 (+1), R, R]
    const torch::Tensor rgb = (out.narrow(1, 0, 3) + 1) / 2;                // composite over grey, as trainer.cpp
    const torch::Tensor a = alpha ? torch::sigmoid(out.narrow(1, 3, 1)) : torch::ones_like(mask);
    const torch::Tensor pred = a * rgb + (1 - a) * 0.5, truth = mask * (target + 1) / 2 + (1 - mask) * 0.5;
    torch::Tensor loss = (pred - truth).abs().mean();
    if (alpha) loss = loss + F::binary_cross_entropy_with_logits(out.narrow(1, 3, 1), mask);
    if (!q.mean.empty()) loss = loss + kKlWeight * q.kl().mean();
    loss.backward();
    opt.step();
    loss_value = loss.item<double>();
  };
  const std::vector<double> train_ms = times_ms(step, s.warmup, s.repeats);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);  // ru_maxrss: KiB on Linux
  if (!s.profile_step.empty()) {
    torch::autograd::profiler::RecordProfile trace(s.profile_step);
    step();
  }

  net->eval();
  net->set_channels_last(false);  // the Renderer's float32 path is NCHW
  torch::NoGradGuard no_grad;
  const appearance::Posterior q = net->encode(appearance.narrow(0, 0, 1), appearance_stickman.narrow(0, 0, 1));
  const std::vector<torch::Tensor> z = q.sample(false);
  const torch::Tensor stickman = target_stickman.narrow(0, 0, 1);
  const std::vector<double> render_ms = times_ms([&] { net->decode(stickman, z); }, s.render_warmup, s.render_repeats);
  // The Renderer's bf16 path (appearance::decode_bf16), at batch 1 and, per frame, at its default batch 8.
  appearance::VUNet bf16 = appearance::bf16_copy(*net);
  const std::vector<double> bf16_ms =
      times_ms([&] { appearance::decode_bf16(*bf16, stickman, z); }, s.render_warmup, s.render_repeats);
  if (!s.profile.empty()) {  // after the timed renders, so that profiling costs none of them
    torch::autograd::profiler::RecordProfile trace(s.profile);
    for (int i = 0; i < 3; ++i) appearance::decode_bf16(*bf16, stickman, z);
  }
  const int64_t B8 = std::min<int64_t>(8, B);
  std::vector<torch::Tensor> z8;
  for (const torch::Tensor& t : z) z8.push_back(t.expand({B8, -1, -1, -1}));
  const torch::Tensor stickman8 = target_stickman.narrow(0, 0, B8);
  const int repeats8 = std::max(1, s.render_repeats / 4);
  std::vector<double> bf16_b8_ms =
      times_ms([&] { appearance::decode_bf16(*bf16, stickman8, z8); }, 1, repeats8);
  for (double& t : bf16_b8_ms) t /= static_cast<double>(B8);

  std::vector<int64_t> widths;
  for (int i = 0; i < o.network.scales(); ++i) widths.push_back(net->channels_at(i));
  int64_t params = 0;
  for (const torch::Tensor& p : net->parameters()) params += p.numel();
  using ConfigFn = char* (*)();
  auto blas = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"));
  return {{"resolution", R}, {"batch", B}, {"channels", widths}, {"params", params},
          {"param_shapes", param_shapes(*net)}, {"train_ms", median(train_ms)}, {"train_all_ms", train_ms},
          {"loss", loss_value}, {"peak_rss_mb", usage.ru_maxrss / 1024.0}, {"render_ms", median(render_ms)},
          {"render_bf16_ms", median(bf16_ms)}, {"render_bf16_b8_ms", median(bf16_b8_ms)}, {"render_b8_batch", B8},
          {"threads", at::get_num_threads()}, {"blas", blas ? blas() : "reference BLAS"},
          {"channels_last", appearance::channels_last_for_training(o.training)}};
}

// The last line of a command's stdout that parses as a JSON object, or null.
nlohmann::json run_json(const std::string& cmd) {
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return nullptr;
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  if (pclose(pipe) != 0) return nullptr;
  const size_t start = out.rfind("\n{") == std::string::npos ? out.find('{') : out.rfind("\n{") + 1;
  return start == std::string::npos ? nullptr : nlohmann::json::parse(out.substr(start), nullptr, false);
}

nlohmann::json run_worker(const std::string& entry, const Settings& s) {
  std::ostringstream cmd;
  cmd << "'" << fs::read_symlink("/proc/self/exe").string() << "' --worker '" << entry << "' --threads " << s.threads
      << " --repeats " << s.repeats << " --warmup " << s.warmup << " --render-repeats " << s.render_repeats
      << " --batch " << s.batch;
  if (!s.profile.empty()) cmd << " --profile-render '" << (fs::path(s.profile) / "reenact_bf16_render.json").string() << "'";
  if (!s.profile_step.empty()) cmd << " --profile-step '" << (fs::path(s.profile_step) / "reenact_step.json").string() << "'";
  return run_json(cmd.str());
}

nlohmann::json run_python(const std::string& entry, const Settings& s) {
  const appearance::AppearanceOptions o = load_options(entry, s.batch);
  const appearance::NetworkOptions& n = o.network;
  std::ostringstream cmd;
  cmd.precision(17);
  cmd << "MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0 /usr/bin/python3 '"
      << (kRoot / "scripts/bench/appearance_step.py").string() << "' --resolution " << n.resolution
      << " --min-resolution " << n.min_resolution << " --base-channels " << n.base_channels << " --max-channels "
      << n.max_channels << " --blocks-per-scale " << n.blocks_per_scale << " --latent-scales " << n.latent_scales
      << " --dropout " << n.dropout << " --appearance-branch " << int(n.appearance_branch) << " --alpha "
      << int(n.alpha) << " --stickman-channels " << o.stickman.channels << " --batch " << o.training.batch
      << " --lr 5e-4 --beta1 0.5 --beta2 0.9 --kl-weight " << kKlWeight << " --threads " << s.threads
      << " --warmup " << s.warmup << " --repeats " << s.repeats << " --render-warmup " << s.render_warmup
      << " --render-repeats " << s.render_repeats << " --channels-last " << int(s.pytorch_channels_last);
  if (!s.profile.empty()) cmd << " --profile-render '" << (fs::path(s.profile) / "pytorch_bf16_render.json").string() << "'";
  if (!s.profile_step.empty()) cmd << " --profile-step '" << (fs::path(s.profile_step) / "pytorch_step.json").string() << "'";
  return run_json(cmd.str());
}

double num(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : 0.0;
}

// Two measurements of one side merged: the shorter of each time, the larger peak RSS.
nlohmann::json best_of(const nlohmann::json& a, const nlohmann::json& b) {
  if (!a.is_object()) return b;
  if (!b.is_object()) return a;
  nlohmann::json out = a;
  for (const char* key : {"train_ms", "render_ms", "render_bf16_ms", "render_bf16_b8_ms"})
    if (num(b, key) > 0 && (num(a, key) <= 0 || num(b, key) < num(a, key))) out[key] = b[key];
  if (num(b, "peak_rss_mb") > num(a, "peak_rss_mb")) out["peak_rss_mb"] = b["peak_rss_mb"];
  return out;
}

std::string cell(const char* format, double v) {
  char b[48];
  std::snprintf(b, sizeof b, v > 0 ? format : "n/a", v);
  return b;
}

std::string label(const std::string& entry) {
  const size_t at = entry.rfind('@');
  const std::string name = fs::path(entry.substr(0, at)).filename().string();
  return at == std::string::npos ? name : name + " widths at " + entry.substr(at + 1) + "²";
}

// The table row of one config; false when the parameters differ from the mirror's.
bool print_row(const std::string& entry, const nlohmann::json& ours, const nlohmann::json& py) {
  const std::vector<int64_t> widths = ours.value("channels", std::vector<int64_t>{});
  const int64_t params = ours.value("params", int64_t{0});
  std::string params_cell = std::to_string(params);
  bool same = true;
  if (py.is_object()) {
    const int64_t theirs = py.value("params", int64_t{0});
    same = theirs == params && py.value("param_shapes", std::string()) == ours.value("param_shapes", std::string());
    params_cell += same ? " (= PyTorch)" : " **MISMATCH: PyTorch " + std::to_string(theirs) + "**";
  }
  const double a = num(ours, "train_ms") / 1e3, b = num(py, "train_ms") / 1e3;
  const double fps = num(ours, "render_ms") > 0 ? 1e3 / num(ours, "render_ms") : 0.0;
  const double py_fps = num(py, "render_ms") > 0 ? 1e3 / num(py, "render_ms") : 0.0;
  auto fps_of = [](const nlohmann::json& j, const char* key) { return num(j, key) > 0 ? 1e3 / num(j, key) : 0.0; };
  std::cout << "| " << label(entry) << " | " << ours.value("resolution", 0) << "² | "
            << (widths.empty() ? std::string("?") : std::to_string(widths.front()) + "-" + std::to_string(widths.back()) +
                                                        ", " + std::to_string(widths.size()) + " scales")
            << " | " << ours.value("batch", 0) << " | " << params_cell << " | " << cell("%.2f", a) << " | "
            << cell("%.2f", b) << " | " << (a > 0 && b > 0 ? cell("%.2fx", a / b) : "n/a") << " | "
            << cell("%.1f", fps) << " | " << cell("%.1f", py_fps) << " | " << cell("%.1f", fps_of(ours, "render_bf16_ms"))
            << " / " << cell("%.1f", fps_of(py, "render_bf16_ms")) << " | " << cell("%.1f", fps_of(ours, "render_bf16_b8_ms"))
            << " / " << cell("%.1f", fps_of(py, "render_bf16_b8_ms")) << " | " << cell("%.0f", num(ours, "peak_rss_mb"))
            << " / " << cell("%.0f", num(py, "peak_rss_mb")) << " | "
            << cell("%.2f", num(py, "gmac_render")) << " / " << cell("%.2f", num(py, "gmac_train_forward")) << " |\n";
  return same;
}

int run_all(const Settings& s) {
  for (const std::string& entry : s.configs) load_options(entry, s.batch);  // a bad config fails before any work
  if (!s.profile.empty()) fs::create_directories(s.profile);
  if (!s.profile_step.empty()) fs::create_directories(s.profile_step);
  std::vector<nlohmann::json> ours, theirs;
  std::vector<std::vector<double>> round_ratios(s.configs.size());
  for (size_t c = 0; c < s.configs.size(); ++c) {  // one after the other: never both sides at once
    const std::string& entry = s.configs[c];
    nlohmann::json best_ours, best_theirs;
    for (int r = 1; r <= s.rounds; ++r) {
      const std::string round = s.rounds > 1 ? " (round " + std::to_string(r) + "/" + std::to_string(s.rounds) + ")" : "";
      std::cerr << "appearance_bench: " << entry << ": reenact" << round << " ...\n";
      const nlohmann::json a = run_worker(entry, s);
      if (!a.is_object()) throw Error(ErrorCode::kInternal, "the reenact worker failed for " + entry);
      std::cerr << "appearance_bench: " << entry << ": PyTorch" << round << " ...\n";
      const nlohmann::json b = s.python ? run_python(entry, s) : nlohmann::json();
      if (s.python && !b.is_object())
        std::cerr << "appearance_bench: scripts/bench/appearance_step.py failed for " << entry << " (see above)\n";
      if (num(a, "train_ms") > 0 && num(b, "train_ms") > 0) round_ratios[c].push_back(num(a, "train_ms") / num(b, "train_ms"));
      best_ours = best_of(best_ours, a);
      best_theirs = best_of(best_theirs, b);
    }
    ours.push_back(best_ours);
    theirs.push_back(best_theirs);
  }
  std::cout << "| config | resolution | channels | batch | parameters | reenact step (s) | PyTorch step (s) "
               "| reenact / PyTorch | reenact render (fps) | PyTorch render (fps) | bf16 render reenact / PyTorch (fps) "
               "| bf16 render at batch 8 reenact / PyTorch (fps) | peak RSS reenact / PyTorch (MB) "
               "| GMAC per image: render / train forward |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  bool all_same = true;
  for (size_t i = 0; i < s.configs.size(); ++i) all_same = print_row(s.configs[i], ours[i], theirs[i]) && all_same;
  // Same seed, same initialisation order, same random draws: the two sides should reach (nearly) the
  // same loss, which checks the function and not only the shapes.
  if (s.rounds > 1) {
    std::cout << "\nstep reenact / PyTorch per round:";
    for (size_t i = 0; i < s.configs.size(); ++i) {
      std::cout << (i ? ";" : "") << " " << label(s.configs[i]);
      for (double r : round_ratios[i]) std::cout << " " << cell("%.2fx", r);
    }
    std::cout << "\n";
  }
  std::cout << "\nloss after the " << s.warmup + s.repeats << " steps, reenact / PyTorch:";
  for (size_t i = 0; i < s.configs.size(); ++i)
    std::cout << (i ? ";" : "") << " " << label(s.configs[i]) << " " << cell("%.6f", num(ours[i], "loss")) << " / "
              << cell("%.6f", num(theirs[i], "loss"));
  std::cout << "\n";
  std::string torch_version = "n/a";
  for (const nlohmann::json& j : theirs)
    if (j.is_object()) torch_version = j.value("torch", torch_version);
  std::cout << "\nstep: encode -> sample -> decode -> L1 of the composite over grey + alpha BCE + " << kKlWeight
            << " KL, backward, Adam; random inputs, train() mode. No perceptual term (BlazePose's graph cannot be "
               "run in PyTorch) and no keypoint regressor, so a real training step costs more. Render: decoder "
               "only, batch 1 (and 8 for bf16, per frame), posterior mean, eval(), no grad; bf16 = weights and "
               "activations in bf16, NHWC, as the Renderer on CPUs with native bf16 (this one: "
            << (appearance::cpu_has_native_bf16() ? "yes" : "no, emulated") << "). "
            << s.threads << " threads, "
            << (s.rounds > 1 ? "best of " + std::to_string(s.rounds) + " alternating rounds of a " : "")
            << "median of " << s.repeats << " steps after " << s.warmup << " warm-up and of "
            << s.render_repeats << " renders after " << s.render_warmup
            << " warm-up; each side and config in its own process, run one after the other; peak RSS = ru_maxrss "
               "after the steps. ATen kernels (both sides): "
            << reenact::pipeline::aten_cpu_kernels()
            << ". Step layout: reenact "
            << (ours.front().value("channels_last", false) ? "channels-last" : "NCHW")
            << " activations (training.memory_format: auto) and its fused ELU + dropout; PyTorch "
            << (s.pytorch_channels_last ? "channels-last" : "NCHW") << " inputs and F.dropout"
            << ". BLAS: " << ours.front().value("blas", std::string("?")) << "; PyTorch " << torch_version
            << " (/usr/bin/python3) with MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0. "
               "GMAC: convolutions only, from the PyTorch mirror's hooks.\n";
  if (!all_same)
    std::cout << "\n**PARAMETER MISMATCH**: reenact's VUNet and scripts/bench/appearance_step.py differ; the timings "
                 "do not compare the same network.\n";
  return all_same ? 0 : 1;
}

std::vector<std::string> split(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Settings s;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--configs" && has_value) s.configs = split(argv[++i]);
    else if (a == "--threads" && has_value) s.threads = std::max(1, std::stoi(argv[++i]));
    else if (a == "--repeats" && has_value) s.repeats = std::max(1, std::stoi(argv[++i]));
    else if (a == "--warmup" && has_value) s.warmup = std::max(0, std::stoi(argv[++i]));
    else if (a == "--render-repeats" && has_value) s.render_repeats = std::max(1, std::stoi(argv[++i]));
    else if (a == "--batch" && has_value) s.batch = std::stoi(argv[++i]);
    else if (a == "--rounds" && has_value) s.rounds = std::max(1, std::stoi(argv[++i]));
    else if (a == "--worker" && has_value) s.worker = argv[++i];
    else if (a == "--profile-render" && has_value) s.profile = argv[++i];
    else if (a == "--profile-step" && has_value) s.profile_step = argv[++i];
    else if (a == "--no-python") s.python = false;
    else if (a == "--pytorch-channels-last") s.pytorch_channels_last = true;
    else {
      std::cerr << "usage: appearance_bench [--configs a.yaml,b.yaml@256] [--threads 2] [--repeats 5] [--warmup 1] "
                   "[--render-repeats 20] [--batch N (default: training.batch)] [--rounds 1] [--no-python] "
                   "[--profile-render DIR] [--profile-step DIR] [--pytorch-channels-last]\n";
      return 2;
    }
  }
  if (s.configs.empty()) {
    std::cerr << "appearance_bench: --configs names no config\n";
    return 2;
  }
  try {
    // reenact's heap settings and ATen kernels (AVX-512 where the CPU has it); the Python side
    // inherits the kernel choice (ATEN_CPU_CAPABILITY), so both run the same kernels.
    reenact::pipeline::apply_process_settings(s.threads);
    if (!s.worker.empty()) {
      std::cout << measure(s).dump() << "\n";
      return 0;
    }
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {  // the shared cores: say how busy they were
      char load[64] = {};
      if (std::fgets(load, sizeof load, f)) std::cout << "load average at start: " << std::string(load, 14) << "\n\n";
      std::fclose(f);
    }
    return run_all(s);
  } catch (const Error& e) {
    std::cerr << "appearance_bench: " << e.what() << "\n";
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::cerr << "appearance_bench: " << e.what() << "\n";
    return static_cast<int>(ErrorCode::kInternal);
  }
}
