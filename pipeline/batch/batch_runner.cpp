#include "pipeline/batch/batch_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "io/atomic_file.h"
#include "io/core/error.h"
#include "io/file_lock.h"
#include "pipeline/process/interrupt.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int parse_int(const std::string& s, const std::string& what) {
  size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size()) throw Error(ErrorCode::kUsage, what + " '" + s + "' is not an integer");
  return v;
}

std::string self_executable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error(ErrorCode::kInternal, "cannot find this program's own path (/proc/self/exe)");
  return p.string();
}

// One status line, appended under an exclusive lock (several array tasks may share the file).
void append_status(const std::string& path, const nlohmann::json& line) {
  const std::string text = line.dump() + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(ErrorCode::kOutput, "cannot append to '" + path + "'");
  ::flock(fd, LOCK_EX);
  const ssize_t n = ::write(fd, text.data(), text.size());
  ::flock(fd, LOCK_UN);
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size())) throw Error(ErrorCode::kOutput, "cannot append to '" + path + "'");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message a failed job printed last ("reenact: error: ..."), else a line naming the exit code.
std::string failure_message(const std::string& log, int exit_code) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (line.rfind("reenact: ", 0) == 0) last = line.substr(9);
  if (last.rfind("error: ", 0) == 0) last = last.substr(7);
  if (!last.empty()) return last;
  if (exit_code > 128) return "killed by signal " + std::to_string(exit_code - 128);
  return "exit code " + std::to_string(exit_code);
}

// How a finished transfer/sample job got its appearance model, from the summary it wrote
// (REENACT_RUN_REPORT): "fitted", "cached" or "waited"; "" when it fitted none or wrote nothing.
std::string appearance_fit_of(const std::string& report) {
  std::ifstream in(report);
  if (!in) return "";
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.at("appearance").value("fit", "");
  } catch (const std::exception&) {
    return "";
  }
}

struct Running {
  const BatchJob* job;
  std::string hash;
  Clock::time_point start;
};

// Starts `argv` with stdout and stderr into `log`; the child dies with the batch (PR_SET_PDEATHSIG),
// so a `kill -9` of the batch leaves no job running on (the rerun redoes the unfinished ones).
pid_t spawn(const std::vector<std::string>& argv, const std::string& log, const std::string& report, bool passive_wait) {
  std::vector<char*> c_argv;
  for (const std::string& a : argv) c_argv.push_back(const_cast<char*>(a.c_str()));
  c_argv.push_back(nullptr);
  // The child's environment, made before fork (setenv after it is not async-signal-safe): this one's,
  // plus where transfer and sample write their summary, and — when several jobs share the cores —
  // OpenMP threads that wait passively instead of spinning against each other (unless set already).
  std::vector<std::string> env_text;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "REENACT_RUN_REPORT=", 19) != 0) env_text.emplace_back(*e);
  env_text.push_back("REENACT_RUN_REPORT=" + report);
  if (passive_wait && !std::getenv("OMP_WAIT_POLICY")) env_text.emplace_back("OMP_WAIT_POLICY=passive");
  std::vector<char*> c_env;
  for (std::string& e : env_text) c_env.push_back(e.data());
  c_env.push_back(nullptr);
  const pid_t parent = getpid();
  // The child inherits the batch's interrupt handler until execv: a SIGTERM in that window would set a
  // flag that execv then forgets, and the job would run to its end. So the stop signals are held back
  // across fork, and the child takes the default action before it lets them in.
  sigset_t stop_signals, before;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigprocmask(SIG_BLOCK, &stop_signals, &before);
  const pid_t pid = fork();
  if (pid != 0) sigprocmask(SIG_SETMASK, &before, nullptr);
  if (pid < 0) throw Error(ErrorCode::kInternal, "fork failed");
  if (pid == 0) {
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    sigprocmask(SIG_SETMASK, &before, nullptr);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(137);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) _exit(7);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    ::close(fd);
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) dup2(null, STDIN_FILENO);
    execve(c_argv[0], c_argv.data(), c_env.data());
    _exit(127);
  }
  return pid;
}

}  // namespace

Shard parse_shard(const std::string& text) {
  const size_t slash = text.find('/');
  if (slash == std::string::npos) throw Error(ErrorCode::kUsage, "--shard '" + text + "': use I/N, e.g. 0/4");
  Shard s{parse_int(text.substr(0, slash), "shard index"), parse_int(text.substr(slash + 1), "shard count")};
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    throw Error(ErrorCode::kUsage, "--shard '" + text + "': need 0 <= I < N");
  return s;
}

std::optional<Shard> shard_from_slurm_env() {
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (!id || !count) return std::nullopt;
  const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
  const int task = parse_int(id, "SLURM_ARRAY_TASK_ID");
  const int first = min ? parse_int(min, "SLURM_ARRAY_TASK_MIN") : 0;
  Shard s{task - first, parse_int(count, "SLURM_ARRAY_TASK_COUNT")};
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    throw Error(ErrorCode::kUsage, "Slurm array task " + std::string(id) + " of " + count +
                                       " (first " + std::to_string(first) +
                                       ") is no shard: use a contiguous --array (e.g. 0-3), or give --shard I/N");
  return s;
}

std::vector<BatchJob> select_shard(const std::vector<BatchJob>& jobs, const Shard& shard) {
  std::vector<BatchJob> out;
  for (size_t k = 0; k < jobs.size(); ++k)
    if (static_cast<int>(k % shard.count) == shard.index) out.push_back(jobs[k]);
  return out;
}

BatchSummary run_batch(const std::vector<BatchJob>& jobs, const BatchRunOptions& options,
                       const std::function<void(int, int)>& on_progress) {
  const fs::path out(options.out_dir);
  const fs::path logs = out / "logs", marks = out / ".batch";
  std::error_code ec;
  fs::create_directories(logs, ec);
  fs::create_directories(marks, ec);
  if (!fs::is_directory(logs) || !fs::is_directory(marks))
    throw Error(ErrorCode::kOutput, "cannot create '" + logs.string() + "' and '" + marks.string() + "'");
  const std::string status = (out / "status.jsonl").string();
  const std::string exe = options.executable.empty() ? self_executable() : options.executable;
  const int parallel = std::max(1, options.parallel);
  const int total_threads = options.threads > 0 ? options.threads
                                                : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = std::max(1, total_threads / parallel);

  BatchSummary summary;
  summary.selected = static_cast<int>(jobs.size());
  int finished = 0;
  auto record = [&](const BatchJob& job, const std::string& state, int code, const std::string& message, double seconds,
                    const std::string& fit = "") {
    nlohmann::json line = {{"job", job.id}, {"row", job.row}, {"shard", options.shard.text()}, {"state", state},
                           {"exit_code", code}, {"message", message}, {"seconds", seconds}, {"output", job.output},
                           {"log", (logs / (job.id + ".log")).string()}};
    if (!fit.empty()) line["appearance_fit"] = fit;  // fitted | cached | waited (another job fitted it meanwhile)
    append_status(status, line);
    ++finished;
    if (on_progress) on_progress(finished, summary.selected);
  };

  std::map<pid_t, Running> running;
  std::vector<size_t> pending(jobs.size());
  for (size_t k = 0; k < jobs.size(); ++k) pending[k] = k;
  // Appearance fits in flight: a job that would fit the same person as a running one waits for it,
  // while jobs of other people start; when only such jobs are left they start anyway (each tracks
  // its source, then waits on the fit's lock and reuses the model).
  std::map<std::string, int> fitting;  // fit key -> running jobs of it, until one of them has finished
  std::set<std::string> fitted;
  auto next_job = [&]() -> std::optional<size_t> {
    if (pending.empty()) return std::nullopt;
    for (size_t p = 0; p < pending.size(); ++p) {
      const BatchJob& j = jobs[pending[p]];
      if (j.fit_key.empty() || fitted.count(j.fit_key) || !fitting.count(j.fit_key)) {
        const size_t k = pending[p];
        pending.erase(pending.begin() + static_cast<std::ptrdiff_t>(p));
        return k;
      }
    }
    const size_t k = pending.front();
    pending.erase(pending.begin());
    return k;
  };
  bool stopping = false;
  while (!pending.empty() || !running.empty()) {
    if (interrupted() && !stopping) {
      stopping = true;
      summary.interrupted = true;
      for (const auto& [pid, r] : running) kill(pid, SIGTERM);  // a job writes nothing half-done on SIGTERM
    }
    // Start jobs while there is room.
    while (!stopping && !pending.empty() && static_cast<int>(running.size()) < parallel) {
      const BatchJob& job = jobs[*next_job()];
      const std::string log = (logs / (job.id + ".log")).string();
      if (!job.error.empty()) {
        std::ofstream(log) << "reenact: error: row " << job.row << ": " << job.error << "\n";
        spdlog::warn("job {} (row {}) failed: {}", job.id, job.row, job.error);
        record(job, "failed", static_cast<int>(ErrorCode::kInput), job.error, 0);
        ++summary.failed;
        continue;
      }
      const std::string hash = settings_hash(job);
      const fs::path mark = marks / (job.id + ".done");
      if (fs::exists(job.output) && fs::exists(mark) && read_text(mark.string()) == hash) {
        record(job, "skipped", 0, "output exists with the same settings", 0);
        ++summary.skipped;
        continue;
      }
      fs::remove(mark, ec);
      fs::remove_all(job.output + ".part", ec);  // left by a batch killed mid-job (the video writer's)
      io::remove_stale_parts(job.output, 0);      // and those of the atomic writers (npz outputs)
      fs::create_directories(fs::path(job.output).parent_path(), ec);
      std::vector<std::string> argv = {exe, "--threads", std::to_string(threads), "--log-level", options.log_level};
      argv.insert(argv.end(), job.args.begin(), job.args.end());
      spdlog::debug("job {}: {}", job.id, [&] {
        std::string s;
        for (const auto& a : argv) s += a + " ";
        return s;
      }());
      const std::string report = (marks / (job.id + ".report.json")).string();
      fs::remove(report, ec);
      running[spawn(argv, log, report, parallel > 1)] = {&job, hash, Clock::now()};
      if (!job.fit_key.empty() && !fitted.count(job.fit_key)) ++fitting[job.fit_key];
    }
    if (running.empty()) break;
    int wstatus = 0;
    const pid_t pid = waitpid(-1, &wstatus, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const Running r = it->second;
    running.erase(it);
    if (!r.job->fit_key.empty() && fitting.count(r.job->fit_key)) {  // its fit is done (or failed: the next one fits)
      fitting.erase(r.job->fit_key);
      if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) fitted.insert(r.job->fit_key);
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - r.start).count();
    const int code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
    const std::string log = (logs / (r.job->id + ".log")).string();
    if (code == 0 && fs::exists(r.job->output)) {
      io::write_atomically((marks / (r.job->id + ".done")).string(),
                           [&](const std::string& part) { std::ofstream(part) << r.hash; });
      record(*r.job, "done", 0, "", seconds, appearance_fit_of((marks / (r.job->id + ".report.json")).string()));
      ++summary.done;
    } else if (code == static_cast<int>(ErrorCode::kInterrupted) || code == static_cast<int>(ErrorCode::kTerminated) ||
               (stopping && code > 128)) {
      record(*r.job, "interrupted", code, "stopped by the batch's interruption", seconds);
    } else {
      const std::string message = code == 0 ? "exited 0 without writing '" + r.job->output + "'" : failure_message(log, code);
      spdlog::warn("job {} (row {}) failed after {:.1f} s: {} (log: {})", r.job->id, r.job->row, seconds, message, log);
      record(*r.job, "failed", code == 0 ? static_cast<int>(ErrorCode::kInternal) : code, message, seconds);
      ++summary.failed;
    }
  }
  return summary;
}

}  // namespace reenact::pipeline
