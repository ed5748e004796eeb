// The stage configs (configs/pose, configs/behavior, configs/appearance): YAML, every field
// validated on load. The first byte picks the reader (seeds carry the right one).
#include "appearance/appearance_options.h"
#include "behavior/behavior_options.h"
#include "pose/pose_config.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_config_yaml(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const std::string path = as_file(data + 1, size - 1, "config.yaml");
  expect_only_errors([&] {
    switch (data[0] % 3) {
      case 0: (void)reenact::pose::read_pose_config(path); break;
      case 1: (void)reenact::behavior::read_behavior_options(path); break;
      default: (void)reenact::appearance::read_appearance_options(path); break;
    }
  });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_config_yaml)
