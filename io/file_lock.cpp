#include "io/file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <thread>

#include "io/core/error.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

std::string read_all(int fd) {
  std::string text;
  char buf[512];
  ssize_t n = 0;
  if (::lseek(fd, 0, SEEK_SET) < 0) return text;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) text.append(buf, static_cast<size_t>(n));
  while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
  return text;
}

std::string describe_self(const std::string& purpose) {
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  const std::time_t now = std::time(nullptr);
  char when[64] = {0};
  std::tm tm{};
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", gmtime_r(&now, &tm));
  return "pid " + std::to_string(::getpid()) + " on " + host + " since " + when + (purpose.empty() ? "" : ": " + purpose);
}

}  // namespace

FileLock::FileLock(const std::string& path, const std::string& purpose,
                   const std::function<void(const std::string&, double)>& waiting) {
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(ErrorCode::kOutput, "cannot create the lock file '" + path + "': " + std::strerror(errno) +
                                        " (set XDG_CACHE_HOME to a writable folder, or use --no-cache)");
  const auto t0 = std::chrono::steady_clock::now();
  while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    if (errno != EWOULDBLOCK) {
      const std::string why = std::strerror(errno);
      ::close(fd_);
      throw Error(ErrorCode::kOutput, "cannot lock '" + path + "': " + why +
                                          " (a file system without flock? put XDG_CACHE_HOME on one that has it)");
    }
    const std::string holder = read_all(fd_);
    if (!holder.empty()) holder_seen_ = holder;
    waited_s_ = std::max(1e-6, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (waiting) {
      try {
        waiting(holder_seen_, waited_s_);
      } catch (...) {
        ::close(fd_);
        throw;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  // Say who holds it, for the processes that will wait on it.
  const std::string me = describe_self(purpose) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::lseek(fd_, 0, SEEK_SET) == 0) {
    const ssize_t ignored = ::write(fd_, me.data(), me.size());
    (void)ignored;
  }
}

FileLock::~FileLock() {
  if (fd_ < 0) return;
  if (::ftruncate(fd_, 0) != 0) { /* nothing to say: the lock goes with the descriptor */ }
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

std::string unique_part_path(const std::string& path) {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  char tag[32];
  std::snprintf(tag, sizeof tag, "%08x", static_cast<unsigned>(rng()));
  return path + "." + std::to_string(::getpid()) + "-" + tag + ".part";
}

bool is_part_name(const std::string& rest) {
  // "part" | "<pid>-<hex>.part", optionally after "ckpt." (the entry's checkpoint), optionally with
  // libzip's own temporary suffix ".XXXXXX" (left when a writer dies inside zip_close).
  std::string r = rest;
  if (r.size() >= 11 && r[r.size() - 7] == '.' && r.compare(r.size() - 11, 4, "part") == 0) r.resize(r.size() - 7);
  if (r.rfind("ckpt.", 0) == 0) r = r.substr(5);
  if (r == "part") return true;
  const size_t dash = r.find('-');
  if (dash == 0 || dash == std::string::npos || r.size() < dash + 7 || r.compare(r.size() - 5, 5, ".part") != 0)
    return false;
  const std::string pid = r.substr(0, dash), tag = r.substr(dash + 1, r.size() - 5 - dash - 1);
  return !tag.empty() && std::all_of(pid.begin(), pid.end(), [](unsigned char c) { return std::isdigit(c); }) &&
         std::all_of(tag.begin(), tag.end(), [](unsigned char c) { return std::isxdigit(c); });
}

int remove_stale_parts(const std::string& path, double min_age_s) {
  const fs::path p(path);
  const fs::path folder = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  const std::string stem = p.filename().string() + ".";
  std::error_code ec;
  int removed = 0;
  const auto now = fs::file_time_type::clock::now();
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= stem.size() || name.compare(0, stem.size(), stem) != 0 || !is_part_name(name.substr(stem.size())))
      continue;
    std::error_code e2;
    if (!fs::is_regular_file(it->path(), e2)) continue;
    const auto written = fs::last_write_time(it->path(), e2);
    if (e2) continue;
    if (min_age_s > 0 && std::chrono::duration<double>(now - written).count() < min_age_s) continue;
    if (fs::remove(it->path(), e2)) ++removed;
  }
  return removed;
}

}  // namespace reenact::io
