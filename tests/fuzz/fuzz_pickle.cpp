// The safe pickle reader (io/mocap/detail/pickle.h), as the Human3.6M .npz loader feeds it.
#include "io/mocap/detail/pickle.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_pickle(const uint8_t* data, size_t size) {
  expect_only_errors([&] { (void)reenact::io::detail::parse_pickle(data, size, "input.pkl"); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_pickle)
