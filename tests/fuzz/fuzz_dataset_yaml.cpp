// The motion dataset config (configs/motion/*.yaml, io/mocap/motion_dataset.h): YAML, then validation.
#include "io/mocap/motion_dataset.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_dataset_yaml(const uint8_t* data, size_t size) {
  const std::string path = as_file(data, size, "dataset.yaml");
  expect_only_errors([&] { (void)reenact::io::read_dataset_options(path); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_dataset_yaml)
