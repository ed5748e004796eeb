// BVH (io/mocap/bvh.h): any rig, any channel layout; the reader also resolves the rig to H36M-17.
#include "io/mocap/bvh.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_bvh(const uint8_t* data, size_t size) {
  const std::string path = as_file(data, size, "input.bvh");
  expect_only_errors([&] { (void)reenact::io::read_bvh(path); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_bvh)
