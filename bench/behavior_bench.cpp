// The behavior model's cost on the CPU, against the same model written in PyTorch
// (scripts/bench/behavior_step.py, run with /usr/bin/python3: Debian's python3-torch on the same
// libtorch), both in the same run at the same thread count:
//   1. one training iteration of configs/behavior/paper.yaml (latent 1024, batch 64, 51-frame
//      windows, ψ 1024-512-256 with 5 inner Adam steps, γ_C term, KL, Adam, dual step):
//      reenact's detail::train_step against the Python mirror; the parameter counts of both;
//   2. behavior::transfer of one 50-frame window of real mocap (CMU 02_01 at 25 Hz, target 02_02),
//      and its network part alone (encode + decode of one window under NoGradGuard), for
//      paper.yaml and cpu.yaml, at 1 and 2 threads, with PyTorch's encode + decode for reference.
// Both processes use reenact's heap settings (mallopt here; MALLOC_*_ env for Python). The sides
// alternate for --rounds rounds; each side reports its best round's median (the shared cores are
// noisy), every round's medians are printed too.
//
//   build/bench/behavior_bench [--repeats 10] [--warmup 3] [--rounds 2] [--threads 2]
//                              [--infer-repeats 30] [--no-python] [--no-train] [--no-transfer]
#include <ATen/Parallel.h>
#include <malloc.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "behavior/behavior_model.h"
#include "behavior/detail/train_step.h"
#include "behavior/reenactment.h"
#include "io/core/motion.h"
#include "io/mocap/motion_file.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using namespace reenact;
using behavior::BehaviorModel;

const fs::path kRoot = REENACT_SOURCE_DIR;

struct Settings {
  int repeats = 10, warmup = 3, rounds = 2, threads = 2, infer_repeats = 30;
  bool python = true, train = true, transfer = true;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <typename F>
double median_ms(F&& fn, int warmup, int repeats) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    fn();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return median(ms);
}

BehaviorModel make_model(const std::string& config) {
  torch::manual_seed(0);
  const behavior::BehaviorOptions o = behavior::read_behavior_options((kRoot / config).string());
  const int d = o.network.pose_dim;
  return BehaviorModel::create(o, CanonicalOptions{}, 25.0, std::vector<float>(d, 0.0f), std::vector<float>(d, 1.0f),
                               "");
}

int64_t count(const std::vector<torch::Tensor>& params) {
  int64_t n = 0;
  for (const auto& p : params) n += p.numel();
  return n;
}

template <typename T>
std::string join(const std::vector<T>& v) {
  std::ostringstream s;
  for (size_t i = 0; i < v.size(); ++i) s << (i ? "," : "") << v[i];
  return s.str();
}

// Runs the PyTorch mirror with the model's sizes and objective; its JSON, or null.
nlohmann::json run_python(const behavior::BehaviorOptions& o, const Settings& s, bool train, bool infer) {
  std::ostringstream cmd;
  cmd.precision(17);
  const behavior::ObjectiveOptions& ob = o.objective;
  cmd << "MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0 /usr/bin/python3 '"
      << (kRoot / "scripts/bench/behavior_step.py").string() << "' --pose-dim " << o.network.pose_dim << " --latent "
      << o.network.latent_dim << " --seq-len " << o.network.seq_len << " --posture-hidden "
      << join(o.network.posture_hidden) << " --embed " << o.network.posture_frame_embed << " --batch "
      << o.training.batch << " --posture-steps " << ob.posture_steps << " --lr " << o.training.lr
      << " --posture-lr " << ob.posture_lr << " --rec-weight " << ob.rec_weight << " --gamma-c " << ob.gamma_c
      << " --clamps " << join(ob.posture_clamps) << " --dual-lr " << ob.dual_lr << " --budget "
      << ob.info_budget_nats << " --threads " << s.threads << " --warmup " << s.warmup << " --repeats "
      << (train ? s.repeats : 0) << " --infer-repeats " << s.infer_repeats << " --infer-latents '"
      << (infer ? "1024,256" : "") << "' --infer-threads 1,2 2>/dev/null";
  FILE* pipe = popen(cmd.str().c_str(), "r");
  if (!pipe) return nullptr;
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  if (pclose(pipe) != 0) return nullptr;
  const size_t start = out.rfind("\n{") == std::string::npos ? out.find('{') : out.rfind("\n{") + 1;
  return start == std::string::npos ? nullptr : nlohmann::json::parse(out.substr(start), nullptr, false);
}

double json_ms(const nlohmann::json& j, const std::vector<std::string>& path) {
  const nlohmann::json* p = &j;
  for (const std::string& k : path) {
    if (!p->is_object() || !p->contains(k)) return 0.0;
    p = &(*p)[k];
  }
  return p->is_number() ? p->get<double>() : 0.0;
}

std::string ms_cell(double ms) {
  char b[32];
  std::snprintf(b, sizeof b, ms > 0 ? "%.1f" : "n/a", ms);
  return b;
}
std::string ratio_cell(double ours, double theirs) {
  char b[32];
  std::snprintf(b, sizeof b, ours > 0 && theirs > 0 ? "%.2fx" : "n/a", ours / theirs);
  return b;
}

void bench_train(const Settings& s) {
  BehaviorModel m = make_model("configs/behavior/paper.yaml");
  const behavior::BehaviorOptions& o = m.options;
  behavior::detail::Optimizers opt{
      torch::optim::Adam(m.net->parameters(), torch::optim::AdamOptions(o.training.lr)),
      torch::optim::Adam(m.posture->parameters(), torch::optim::AdamOptions(o.objective.posture_lr))};
  m.net->train();
  m.posture->train();
  const torch::Tensor x = torch::randn({o.training.batch, o.network.seq_len + 1, o.network.pose_dim});
  std::vector<double> ours, theirs;
  nlohmann::json py;
  for (int r = 0; r < s.rounds; ++r) {
    ours.push_back(median_ms([&] { behavior::detail::train_step(m, opt, x, false); }, s.warmup, s.repeats));
    if (!s.python) continue;
    const nlohmann::json j = run_python(o, s, true, false);
    if (j.is_object()) py = j;
    theirs.push_back(json_ms(j, {"train_ms"}));
  }
  const double a = *std::min_element(ours.begin(), ours.end());
  std::vector<double> valid;
  for (double t : theirs)
    if (t > 0) valid.push_back(t);
  const double b = valid.empty() ? 0.0 : *std::min_element(valid.begin(), valid.end());
  const int64_t net = count(m.net->parameters()), psi = count(m.posture->parameters());
  std::cout << "| paper.yaml, batch " << o.training.batch << " | reenact | PyTorch | reenact / PyTorch |\n"
            << "|---|---|---|---|\n"
            << "| one training iteration (ms) | " << ms_cell(a) << " | " << ms_cell(b) << " | " << ratio_cell(a, b)
            << " |\n";
  for (int r = 0; r < s.rounds; ++r)
    std::cout << "| round " << r + 1 << " median (ms) | " << ms_cell(ours[r]) << " | "
              << ms_cell(r < static_cast<int>(theirs.size()) ? theirs[r] : 0.0) << " | "
              << ratio_cell(ours[r], r < static_cast<int>(theirs.size()) ? theirs[r] : 0.0) << " |\n";
  std::cout << "| parameters: cVAE / posture model | " << net << " / " << psi << " | "
            << (py.is_object() ? std::to_string(py.value("params_net", int64_t{0})) + " / " +
                                     std::to_string(py.value("params_posture", int64_t{0}))
                               : std::string("n/a"))
            << " | " << (py.is_object() && py.value("params_net", int64_t{0}) == net &&
                                 py.value("params_posture", int64_t{0}) == psi
                             ? "equal"
                             : "-")
            << " |\n\n"
            << s.threads << " threads, median of " << s.repeats << " iterations after " << s.warmup
            << " warm-up, best of " << s.rounds << " alternating rounds; PyTorch "
            << (py.is_object() ? py.value("torch", std::string("?")) : std::string("n/a"))
            << " (/usr/bin/python3) with MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0\n\n";
}

PoseSequence first_frames(const PoseSequence& seq, int64_t n) {
  PoseSequence out(seq.skeleton, seq.fps, std::min(n, seq.frames));
  for (int64_t t = 0; t < out.frames; ++t)
    for (int j = 0; j < seq.joints(); ++j) out.set(t, j, seq.at(t, j));
  out.source = seq.source;
  return out;
}

PoseSequence mocap_25hz(const fs::path& data, const std::string& clip) {
  const fs::path p = data / "cmu_mocap/asf_amc" / clip.substr(0, 2) / (clip + ".amc");
  return resample(io::to_h36m(io::read_motion_file(p.string(), {}).front()), 25.0);
}

void bench_transfer(const Settings& s) {
  const char* env = std::getenv("REENACT_TEST_DATA");
  const fs::path data = env && *env ? fs::path(env) : fs::path(REENACT_DEFAULT_TEST_DATA);
  const PoseSequence source = first_frames(mocap_25hz(data, "02_01"), 51);
  const PoseSequence target = mocap_25hz(data, "02_02");
  struct Row {
    std::string config;
    int latent, threads;
    double transfer, net, py;
  };
  std::vector<Row> rows;
  nlohmann::json py;
  for (int r = 0; r < s.rounds; ++r) {
    size_t k = 0;
    for (const char* config : {"configs/behavior/paper.yaml", "configs/behavior/cpu.yaml"}) {
      BehaviorModel m = make_model(config);
      m.eval();
      const int L = m.seq_len();
      const torch::Tensor w = torch::randn({1, L, m.pose_dim()});
      for (int threads : {1, 2}) {
        at::set_num_threads(threads);
        const double tr = median_ms([&] { behavior::transfer(m, source, target, 0); }, 5, s.infer_repeats);
        const double net = median_ms(
            [&] {
              torch::NoGradGuard no_grad;
              auto [mu, logstd] = m.net->encode(w);
              m.net->decode(mu, w.select(1, 0), L);
            },
            5, s.infer_repeats);
        if (r == 0) rows.push_back({fs::path(config).filename().string(), m.latent_dim(), threads, tr, net, 0.0});
        rows[k].transfer = std::min(rows[k].transfer, tr), rows[k].net = std::min(rows[k].net, net);
        ++k;
      }
    }
    at::set_num_threads(s.threads);
    if (!s.python) continue;
    const nlohmann::json j = run_python(make_model("configs/behavior/paper.yaml").options, s, false, true);
    for (Row& row : rows) {
      const double t = json_ms(j, {"infer_ms", std::to_string(row.latent), std::to_string(row.threads)});
      if (t > 0) row.py = row.py > 0 ? std::min(row.py, t) : t;
    }
  }
  std::cout << "| config (latent) | threads | transfer() (ms) | encode + decode (ms) | PyTorch encode + decode (ms) "
               "| reenact / PyTorch |\n|---|---|---|---|---|---|\n";
  for (const Row& r : rows)
    std::cout << "| " << r.config << " (" << r.latent << ") | " << r.threads << " | " << ms_cell(r.transfer) << " | "
              << ms_cell(r.net) << " | " << ms_cell(r.py) << " | " << ratio_cell(r.net, r.py) << " |\n";
  std::cout << "\nsource: CMU 02_01 at 25 Hz, first " << source.frames << " frames (one 50-frame window); "
            << "target: 02_02 frame 0; untrained weights; median of " << s.infer_repeats << " calls after 5 warm-up, best of "
            << s.rounds << " rounds\n";
}

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // reenact's process settings (pipeline/process_settings.cpp)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_MAX, 0);
  Settings s;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) s.repeats = std::stoi(argv[++i]);
    else if (a == "--warmup" && i + 1 < argc) s.warmup = std::stoi(argv[++i]);
    else if (a == "--rounds" && i + 1 < argc) s.rounds = std::max(1, std::stoi(argv[++i]));
    else if (a == "--threads" && i + 1 < argc) s.threads = std::stoi(argv[++i]);
    else if (a == "--infer-repeats" && i + 1 < argc) s.infer_repeats = std::stoi(argv[++i]);
    else if (a == "--no-python") s.python = false;
    else if (a == "--no-train") s.train = false;
    else if (a == "--no-transfer") s.transfer = false;
    else {
      std::cerr << "usage: behavior_bench [--repeats 10] [--warmup 3] [--rounds 2] [--threads 2] [--infer-repeats 30] "
                   "[--no-python] [--no-train] [--no-transfer]\n";
      return 2;
    }
  }
  spdlog::set_level(spdlog::level::warn);  // transfer() logs the frame it leaves over
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {  // the shared cores: say how busy they were
    char load[64] = {};
    if (std::fgets(load, sizeof load, f)) std::cout << "load average at start: " << std::string(load, 14) << "\n\n";
    std::fclose(f);
  }
  at::set_num_threads(s.threads);
  if (s.train) bench_train(s);
  if (s.transfer) bench_transfer(s);
  return 0;
}
