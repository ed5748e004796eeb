// The job list of `reenact batch` (pipeline/batch/batch_jobs.h): CSV with quoting, header,
// columns, per-row checks. Built from batch_jobs.cpp alone (it needs only reenact_io).
#include "pipeline/batch/batch_jobs.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {

void run_batch_csv(const uint8_t* data, size_t size) {
  const std::string path = as_file(data, size, "jobs.csv");
  expect_only_errors([&] { (void)reenact::pipeline::read_batch_csv(path, "/tmp/reenact_fuzz_batch_out"); });
}

}  // namespace reenact::fuzz

REENACT_FUZZ_ENTRY(run_batch_csv)
