// ASF skeleton + AMC motion (io/mocap/asf_amc.h): input = ASF <separator> AMC (fuzz_support.h).
#include "io/mocap/asf_amc.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_asf_amc(const uint8_t* data, size_t size) {
  const auto [asf, amc] = split(data, size);
  const std::string a = as_file(reinterpret_cast<const uint8_t*>(asf.data()), asf.size(), "input.asf");
  const std::string m = as_file(reinterpret_cast<const uint8_t*>(amc.data()), amc.size(), "input.amc");
  expect_only_errors([&] { (void)reenact::io::read_asf_amc(a, m); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_asf_amc)
