// reenact::Error: the one exception type of reenact. Its ErrorCode is also the process exit code
// (table in README.md; codes are added, never renumbered). Messages name the file or field, say
// what was wrong and what to do.
//
//   throw Error(ErrorCode::kInput, "cannot open video 'a.mp4': no such file");
#pragma once

#include <stdexcept>
#include <string>

namespace reenact {

enum class ErrorCode : int {
  kUsage = 2,      // bad command line
  kInput = 3,      // input file missing, unreadable, corrupt or of the wrong kind
  kConfig = 4,     // invalid configuration value
  kModel = 5,      // model file missing or not the expected model
  kNoPerson = 6,   // no person found where one is needed
  kOutput = 7,     // output cannot be written
  kInterrupted = 130,  // stopped by SIGINT (Ctrl-C); nothing half-written is left
  kTerminated = 143,   // stopped by SIGTERM (kill, Slurm's scancel); nothing half-written is left
  kInternal = 70,  // a bug: an invariant of reenact itself failed
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const noexcept { return code_; }
  int exit_code() const noexcept { return static_cast<int>(code_); }

 private:
  ErrorCode code_;
};

// Short name of a code for logs and tests ("input", "output", ...).
const char* to_string(ErrorCode code);

}  // namespace reenact
