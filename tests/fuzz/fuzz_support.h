// Shared by the libFuzzer targets (tests/fuzz/README.md): the input bytes as a file (the readers
// take paths, as the CLI gives them), and the rule every target follows — a reader may reject
// input only with reenact::Error (a message for the user); any other exception, a crash, a leak or
// undefined behaviour is a finding.
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "io/core/error.h"

namespace reenact::fuzz {

// One file per process and name, rewritten for each input (in /dev/shm when there is one).
inline std::string as_file(const uint8_t* data, size_t size, const std::string& name) {
  static const std::string dir = [] {
    FILE* probe = std::fopen("/dev/shm/.reenact_fuzz_probe", "w");
    if (probe) std::fclose(probe), std::remove("/dev/shm/.reenact_fuzz_probe");
    return std::string(probe ? "/dev/shm" : "/tmp");
  }();
  const std::string path = dir + "/reenact_fuzz_" + std::to_string(getpid()) + "_" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

// A file under its own name in a folder of this process (for inputs whose files name each other,
// as a TF.js model JSON names its weights file).
inline std::string as_named_file(const uint8_t* data, size_t size, const std::string& name) {
  const std::string probe = as_file(nullptr, 0, ".probe");
  std::remove(probe.c_str());
  const std::string dir = probe.substr(0, probe.rfind('/')) + "/reenact_fuzz_" + std::to_string(getpid()) + "_dir";
  ::mkdir(dir.c_str(), 0700);
  const std::string path = dir + "/" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

// Inputs made of two files: FIRST <kSeparator> SECOND (the seeds are built that way); without the
// separator the whole input is the first file and the second is empty.
inline constexpr std::string_view kSeparator = "\n#--reenact-fuzz-next-file--#\n";
inline std::pair<std::string_view, std::string_view> split(const uint8_t* data, size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  const size_t at = all.find(kSeparator);
  if (at == std::string_view::npos) return {all, {}};
  return {all.substr(0, at), all.substr(at + kSeparator.size())};
}

template <typename F>
void expect_only_errors(F&& f) {
  try {
    f();
  } catch (const reenact::Error&) {
  }
}

// Each target is a function run_<name>(data, size); the libFuzzer entry point calls it, and the
// regression replay (tests/io/fuzz_regression_test.cpp, built with REENACT_FUZZ_REPLAY) calls it on
// every committed finding.
void run_bvh(const uint8_t*, size_t);
void run_asf_amc(const uint8_t*, size_t);
void run_deepmimic(const uint8_t*, size_t);
void run_npy(const uint8_t*, size_t);
void run_npz(const uint8_t*, size_t);
void run_pickle(const uint8_t*, size_t);
void run_dataset_yaml(const uint8_t*, size_t);
void run_tfjs_model(const uint8_t*, size_t);
void run_config_yaml(const uint8_t*, size_t);
void run_batch_csv(const uint8_t*, size_t);
void run_model_file(const uint8_t*, size_t);
// The model-file target's templates load unedited (else it would fuzz only the first check).
bool model_file_templates_load();

}  // namespace reenact::fuzz

#ifdef REENACT_FUZZ_REPLAY
#define REENACT_FUZZ_ENTRY(fn)
#else
#define REENACT_FUZZ_ENTRY(fn)                                                  \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {    \
    reenact::fuzz::fn(data, size);                                             \
    return 0;                                                                  \
  }
#endif
