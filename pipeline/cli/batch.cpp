// `reenact batch JOBS.csv -o OUTDIR [--shard I/N] [--jobs K]`: many transfer, sample, pose and
// appearance render jobs from one CSV, resumable, shardable over a Slurm job array
// (scripts/slurm/batch.sbatch). The CSV format is in pipeline/batch/batch_jobs.h and the README.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "io/core/error.h"
#include "pipeline/batch/batch_runner.h"
#include "pipeline/cli/commands.h"
#include "pipeline/process/interrupt.h"
#include "pipeline/process/progress.h"

namespace reenact::pipeline {
namespace {

// Exit code when some jobs failed and the others finished (README: "Exit codes").
constexpr int kJobsFailedExitCode = 9;

struct BatchCliOptions {
  std::string csv, out, shard;
  int jobs = 1;
  bool json = false;
};

int run_batch_command(const BatchCliOptions& o, const GlobalOptions& global) {
  install_interrupt_handler();
  Shard shard;
  if (!o.shard.empty()) shard = parse_shard(o.shard);
  else if (auto slurm = shard_from_slurm_env()) shard = *slurm;
  const std::vector<BatchJob> all = read_batch_csv(o.csv, o.out);
  const std::vector<BatchJob> mine = select_shard(all, shard);
  spdlog::info("batch '{}': {} jobs, shard {} takes {}, {} at a time", o.csv, all.size(), shard.text(), mine.size(),
               o.jobs);
  BatchRunOptions run;
  run.out_dir = o.out;
  run.shard = shard;
  run.parallel = o.jobs;
  run.threads = global.threads;
  run.log_level = global.log_level;
  ProgressBar bar("batch", static_cast<int64_t>(mine.size()), progress_wanted(global.quiet) && !o.json);
  const BatchSummary s = run_batch(mine, run, [&](int done, int) { bar.update(done); });
  bar.finish();
  const std::string status = o.out + "/status.jsonl";
  if (o.json)
    std::cout << nlohmann::json{{"jobs", all.size()}, {"shard", shard.text()}, {"selected", s.selected},
                                {"done", s.done}, {"skipped", s.skipped}, {"failed", s.failed},
                                {"interrupted", s.interrupted}, {"status", status}}
                     .dump(2)
              << "\n";
  spdlog::info("batch shard {}: {} jobs: {} done, {} skipped (already done), {} failed{} — per job: {}", shard.text(),
               s.selected, s.done, s.skipped, s.failed, s.interrupted ? ", interrupted" : "", status);
  if (s.interrupted) throw_interrupted("run the batch again to finish the remaining jobs");
  return s.failed > 0 ? kJobsFailedExitCode : 0;
}

}  // namespace

void add_batch(CLI::App& app, const GlobalOptions& global, Run& run) {
  auto o = std::make_shared<BatchCliOptions>();
  CLI::App* b = app.add_subcommand("batch", "Run the transfer, sample, pose and appearance-render jobs of a CSV, "
                                            "resumably, optionally one shard of a Slurm array");
  b->add_option("jobs_csv", o->csv, "Job list: a CSV with a header row (columns: README 'Batch jobs')")
      ->required()
      ->check(CLI::ExistingFile);
  b->add_option("-o,--out", o->out, "Output folder: outputs, logs/, status.jsonl")->required();
  b->add_option("--shard", o->shard, "Run rows I, I+N, ... only (0-based); default: from SLURM_ARRAY_TASK_ID/COUNT/MIN, "
                                     "else all rows");
  b->add_option("--jobs", o->jobs, "Jobs at once on this machine (the threads are split between them)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  b->add_flag("--json", o->json, "Print the summary as JSON");
  b->footer("A job whose output exists with the same settings (command line and input contents) is skipped: after a\n"
            "crash, a kill or a failed job, run the same command again. Exit code 9 when some jobs failed.\n\n"
            "Example:\n  reenact batch jobs.csv -o renders/ --jobs 2\n"
            "  sbatch --array=0-3 scripts/slurm/batch.sbatch jobs.csv renders/");
  b->callback([o, &global, &run] { run = [o, &global] { return run_batch_command(*o, global); }; });
}

}  // namespace reenact::pipeline
