// DeepMimic motion + character JSON (io/mocap/deepmimic.h): input = MOTION <separator> CHARACTER.
#include "io/mocap/deepmimic.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_deepmimic(const uint8_t* data, size_t size) {
  const auto [motion, character] = split(data, size);
  const std::string m = as_file(reinterpret_cast<const uint8_t*>(motion.data()), motion.size(), "motion.txt");
  const std::string c =
      as_file(reinterpret_cast<const uint8_t*>(character.data()), character.size(), "character.txt");
  expect_only_errors([&] { (void)reenact::io::read_deepmimic(m, c); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_deepmimic)
