#include "pipeline/process/process_settings.h"

#include <ATen/Parallel.h>
#include <ATen/Version.h>
#include <dlfcn.h>
#include <malloc.h>
#include <spdlog/spdlog.h>

#include <opencv2/core/utility.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <string>
#include <thread>

namespace reenact::pipeline {

const char* loaded_blas() {
  // OpenBLAS exports openblas_get_config; Debian's reference BLAS does not.
  using ConfigFn = char* (*)();
  auto config = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"));
  if (config) return config();
  return "reference BLAS (slow: ~30x for GEMM; run scripts/setup.sh to select OpenBLAS-OpenMP)";
}

namespace {
bool g_threads_chosen = false;  // --threads given: keep it, whatever the load
}  // namespace

const char* select_cpu_kernels() {
  if (!std::getenv("ATEN_CPU_CAPABILITY")) {  // unset: ours to choose; set: the user's
#if defined(__x86_64__)
    __builtin_cpu_init();  // these checks include the OS saving the AVX-512 registers
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
      setenv("ATEN_CPU_CAPABILITY", "avx512", 0);
#endif
  }
  const char* chosen = std::getenv("ATEN_CPU_CAPABILITY");
  return chosen ? chosen : "libtorch's default";
}

std::string aten_cpu_kernels() {
  const std::string config = at::show_config();  // has "CPU capability usage: AVX512"
  const std::string key = "CPU capability usage: ";
  const size_t at = config.find(key);
  if (at == std::string::npos) return "unknown";
  const size_t begin = at + key.size();
  return config.substr(begin, config.find('\n', begin) - begin);
}

int apply_process_settings(int threads) {
  g_threads_chosen = threads > 0;
  select_cpu_kernels();
  // 32 MB: tensors and frames below that come from the heap and are reused, not re-faulted.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // And the bigger ones too: a 256² conv-net step's activations are above any threshold and were
  // page-faulted in afresh every step (bench/appearance_bench: 39 s -> 9.4 s per step, peak RSS +25 %).
  mallopt(M_MMAP_MAX, 0);
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);  // torch's default here is 1
  cv::setNumThreads(threads);
  const std::string blas = loaded_blas();
  if (blas.rfind("OpenBLAS", 0) == 0 && blas.find("USE_OPENMP") == std::string::npos)
    spdlog::warn("BLAS is {}: the pthread build oversubscribes with torch's OpenMP pool; run scripts/setup.sh", blas);
  else if (blas.rfind("OpenBLAS", 0) != 0)
    spdlog::warn("BLAS: {}", blas);
  spdlog::debug("threads: {} (torch, OpenCV); BLAS: {}; ATen kernels: {}", threads, blas, aten_cpu_kernels());
  return threads;
}

void fit_threads_to_load() {
  const int threads = at::get_num_threads();
  if (threads < 2) return;
  // Busy cores right now, from two /proc/stat samples 100 ms apart (the load average would count
  // our own previous run), less this process's own (a model loading on a thread of ours meanwhile).
  auto own = []() -> double {  // this process's user + system ticks, as /proc/stat counts them
    FILE* f = std::fopen("/proc/self/stat", "r");
    if (!f) return 0;
    char line[1024] = {};
    const size_t got = std::fread(line, 1, sizeof line - 1, f);
    std::fclose(f);
    const char* after = std::strrchr(line, ')');  // the command name may hold spaces
    if (!got || !after) return 0;
    double utime = 0, stime = 0;
    // After the name: state, then 10 fields, then utime and stime (proc(5) fields 14 and 15).
    if (std::sscanf(after + 1, " %*c %*s %*s %*s %*s %*s %*s %*s %*s %*s %*s %lf %lf", &utime, &stime) != 2) return 0;
    return utime + stime;
  };
  auto sample = [&own](double& busy, double& total) {
    FILE* f = std::fopen("/proc/stat", "r");
    if (!f) return false;
    double v[8] = {};
    const int n = std::fscanf(f, "cpu %lf %lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]);
    std::fclose(f);
    if (n < 5) return false;
    total = 0;
    for (double x : v) total += x;
    busy = total - v[3] - v[4] - own();  // minus idle and iowait, and ours
    return true;
  };
  double b0, t0, b1, t1;
  if (!sample(b0, t0)) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  if (!sample(b1, t1) || t1 <= t0) return;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const double busy_cores = (b1 - b0) / (t1 - t0) * cores;
  if (busy_cores <= 0.7) return;
  const int free_cores = std::max(1, static_cast<int>(std::lround(cores - busy_cores)));
  if (g_threads_chosen) {
    spdlog::warn("other processes keep {:.1f} of {} cores busy: with {} threads torch may run many times slower; "
                 "use --threads {} or start with OMP_WAIT_POLICY=passive", busy_cores, cores, threads, free_cores);
  } else if (free_cores < threads) {
    at::set_num_threads(free_cores);
    cv::setNumThreads(free_cores);
    spdlog::info("other processes keep {:.1f} of {} cores busy: using {} thread{} (--threads overrides)", busy_cores,
                 cores, free_cores, free_cores == 1 ? "" : "s");
  }
}

}  // namespace reenact::pipeline
