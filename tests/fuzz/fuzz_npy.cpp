// One .npy entry (io/npz.h parse_npy), then every element conversion of what it parsed.
#include <vector>

#include "io/npz.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_npy(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  expect_only_errors([&] {
    const reenact::io::NpyArray a = reenact::io::parse_npy(bytes, "input.npy");
    expect_only_errors([&] { (void)a.to_doubles(); });
    expect_only_errors([&] { (void)a.to_ints(); });
    (void)reenact::io::serialize_npy(a);
  });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_npy)
