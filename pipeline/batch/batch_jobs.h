// The jobs of `reenact batch`: a CSV file, one job per row, turned into reenact command lines.
//
// Format (header row required; column order free; a cell may be "quoted", "" inside quotes is a quote):
//   id          required, unique: letters, digits, '.', '_', '-' (names the log and status entry)
//   command     required: transfer | sample | pose | appearance render
//   output      the output file, relative to OUTDIR (default: <id>.mp4, or <id>.npz for pose)
//   source      transfer: the source video or motion file
//   target      transfer, sample: the target video
//   video       pose: the video
//   poses       appearance render: the pose file
//   appearance  appearance render: VIDEO[:FRAME] whose appearance
//   model       appearance render: the appearance model; pose: the landmark model (lite, full, heavy)
//   at, fps, seed, appearance_model, behavior_model, fit_appearance
//               the options of the same name (transfer / sample)
//   options     any further options, split at spaces ("--crf 20 --side-by-side")
// Input paths are relative to the CSV's folder unless absolute. Unknown columns are an error for
// the whole file (a typo would silently drop an option); a row that misses what its command needs
// is an error for that job only.
//
//   std::vector<BatchJob> jobs = read_batch_csv("jobs.csv", "out/");
#pragma once

#include <string>
#include <vector>

namespace reenact::pipeline {

struct BatchJob {
  int row = 0;                      // 1-based data row (the header is row 0)
  std::string id;
  std::string command;              // as written in the CSV
  std::vector<std::string> args;    // the reenact command line after the global options, -o included
  std::string output;               // absolute output path
  std::vector<std::string> inputs;  // files whose content the settings hash covers
  std::string error;                // non-empty: the row cannot run (the job fails with this message)
  // Jobs with the same non-empty key fit the same appearance model (a transfer or sample onto one
  // target without --appearance-model): the batch lets one of them fit it before the others start.
  std::string fit_key;
};

// Error(kInput) for an unreadable file, a missing header, unknown or repeated columns, or a
// repeated id; per-row problems go to BatchJob::error.
std::vector<BatchJob> read_batch_csv(const std::string& csv_path, const std::string& out_dir);

// Hash of everything that decides a job's output: its command line and the content of its inputs.
std::string settings_hash(const BatchJob& job);

// Splits one CSV record set (RFC 4180: quotes, "" escapes, newlines inside quotes). Exposed for tests.
std::vector<std::vector<std::string>> parse_csv(const std::string& text);

}  // namespace reenact::pipeline
