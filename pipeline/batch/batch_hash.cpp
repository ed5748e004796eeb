// settings_hash (pipeline/batch/batch_jobs.h), apart from the CSV reader so that the reader needs
// only reenact_io (tests/fuzz/fuzz_batch_csv.cpp builds it alone).
#include <filesystem>

#include "pipeline/batch/batch_jobs.h"
#include "io/cache.h"

namespace reenact::pipeline {

std::string settings_hash(const BatchJob& job) {
  std::string text = "reenact-batch-1";
  for (const std::string& a : job.args) text += '\0' + a;
  for (const std::string& f : job.inputs)
    text += '\0' + (std::filesystem::is_regular_file(f) ? io::file_hash(f) : std::string("missing"));
  return io::text_hash(text);
}

}  // namespace reenact::pipeline
