#include "io/atomic_file.h"

#include <sys/resource.h>
#include <sys/statvfs.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "io/core/error.h"
#include "io/file_lock.h"

namespace reenact::io {

void write_atomically(const std::string& path, const std::function<void(const std::string& part)>& write) {
  const std::string part = unique_part_path(path);  // unique to this writer: others may write `path` too
  try {
    write(part);
    std::filesystem::rename(part, path);
  } catch (const std::exception& e) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    const std::string room = out_of_space(path);
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': " + e.what() +
                                        (room.empty() ? " (is the folder writable?)" : "; " + room));
  }
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  write_atomically(path, [&](const std::string& part) {
    std::FILE* f = std::fopen(part.c_str(), "wb");
    if (!f) throw std::runtime_error(std::string("cannot create the file: ") + std::strerror(errno));
    const size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
    const int write_errno = errno;
    const bool closed = std::fclose(f) == 0;
    if (written != bytes.size() || !closed)
      throw std::runtime_error(std::string("write failed: ") + std::strerror(written != bytes.size() ? write_errno : errno));
  });
}

std::string out_of_space(const std::string& path) {
  rlimit limit{};
  if (getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
    return "the disk is full for this process: the file size limit (ulimit -f) is " + std::to_string(limit.rlim_cur) +
           " bytes";
  std::filesystem::path folder = std::filesystem::path(path).parent_path();
  if (folder.empty()) folder = ".";
  struct statvfs fs {};
  if (statvfs(folder.c_str(), &fs) == 0) {
    const unsigned long long free_bytes = static_cast<unsigned long long>(fs.f_bavail) * fs.f_frsize;
    if (free_bytes < (1ull << 20))
      return "the disk is full (" + std::to_string(free_bytes / 1024) + " kB free on the file system of '" +
             folder.string() + "'); free some space and run it again";
  }
  return "";
}

}  // namespace reenact::io
