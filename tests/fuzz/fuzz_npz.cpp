// A .npz archive (zip of .npy, io/npz.h) and the pose sequences read from one (io/mocap/motion_file.h
// reads a .npz motion through the same path).
#include "io/npz.h"
#include "io/core/pose_sequence.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_npz(const uint8_t* data, size_t size) {
  const std::string path = as_file(data, size, "input.npz");
  expect_only_errors([&] {
    const reenact::io::NpzArchive npz = reenact::io::NpzArchive::read(path);
    for (const auto& entry : npz.arrays()) expect_only_errors([&] { (void)entry.second.to_doubles(); });
    (void)reenact::from_npz(npz);
  });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_npz)
