// Runs the jobs of `reenact batch`: this shard's rows, K at a time, each as its own reenact
// process (a crash or a bad input fails that job only), skipping those whose output exists with
// the same settings hash, so a rerun after a crash or `kill -9` finishes the rest and redoes nothing.
//
// In OUTDIR: the outputs (written atomically by the job itself), logs/<id>.log (the job's stderr
// and stdout, last attempt), .batch/<id>.done (the settings hash of the finished output) and
// status.jsonl (one line per job attempt: job, row, shard, state, exit_code, message, seconds,
// output, log; appended under a lock, so the tasks of a Slurm array can share one OUTDIR).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/batch/batch_jobs.h"

namespace reenact::pipeline {

struct Shard {
  int index = 0;  // this shard takes rows index, index + count, ... (0-based over the data rows)
  int count = 1;
  std::string text() const { return std::to_string(index) + "/" + std::to_string(count); }
};

// "I/N" with 0 <= I < N; Error(kUsage) otherwise.
Shard parse_shard(const std::string& text);
// From SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_MIN when set (an
// array --array=1-4 gives shards 0/4 .. 3/4); Error(kUsage) when they are inconsistent.
std::optional<Shard> shard_from_slurm_env();
std::vector<BatchJob> select_shard(const std::vector<BatchJob>& jobs, const Shard& shard);

struct BatchRunOptions {
  std::string out_dir;
  Shard shard;
  int parallel = 1;      // jobs at once
  int threads = 0;       // threads for all of them together (0 = all cores), split between them
  std::string log_level = "info";
  std::string executable;  // the reenact binary (default: this process's own)
};

struct BatchSummary {
  int selected = 0, done = 0, skipped = 0, failed = 0;
  bool interrupted = false;
};

// `on_progress(finished, total)` after every job.
BatchSummary run_batch(const std::vector<BatchJob>& jobs, const BatchRunOptions& options,
                       const std::function<void(int, int)>& on_progress = {});

}  // namespace reenact::pipeline
