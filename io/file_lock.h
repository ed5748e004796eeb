// One writer per cache entry across processes, on one machine or on the cluster's shared home:
// an exclusive flock(2) on a lock file beside the entry. The kernel drops the lock when its holder
// exits, however it dies (kill -9 included), so a crashed fit never blocks the next one; on NFS,
// Linux turns flock into an NFS byte-range lock (NLM or NFSv4), which the server arbitrates
// between machines. The lock file itself stays (removing it would race a process about to lock it).
//
//   io::FileLock lock(cache / (key + ".lock"), [&](const std::string& holder, double waited_s) {
//     throw_if_interrupted();  // called about every 0.2 s while another process holds it
//   });
//   if (lock.waited()) { ... another process may have written the entry meanwhile: look again ... }
#pragma once

#include <functional>
#include <string>

namespace reenact::io {

class FileLock {
 public:
  // `waiting(holder, seconds)` runs while another process holds the lock: `holder` is what it wrote
  // into the file ("pid 123 on node7 since 2026-12-24 06:00:01 UTC: fit of 'anna.mp4'"). It may throw
  // to give up. Error(kOutput) when the lock file cannot be created.
  FileLock(const std::string& path, const std::string& purpose,
           const std::function<void(const std::string& holder, double seconds)>& waiting = {});
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

  bool waited() const { return waited_s_ > 0; }
  double waited_seconds() const { return waited_s_; }
  const std::string& holder_seen() const { return holder_seen_; }  // who held it while we waited ("" if nobody)

 private:
  int fd_ = -1;
  double waited_s_ = 0;
  std::string holder_seen_;
};

// A temporary name for writing `path` that no other writer uses: "<path>.<pid>-<random>.part", in
// the same folder (so the final rename is atomic).
std::string unique_part_path(const std::string& path);

// Removes the part files that writers of `path` left behind — "<path>.part", "<path>.<pid>-<hex>.part",
// the same after "<path>.ckpt.", and libzip's "<part>.XXXXXX" temporaries — when they are older
// than `min_age_s` (0: all — only safe while holding the entry's FileLock). Nothing else: not
// another path's parts ("<path>.mp4.part" of an output named "<path>.mp4"). Returns how many.
int remove_stale_parts(const std::string& path, double min_age_s);

// Whether `rest` (a file name after "<path>.") is one of the part names above.
bool is_part_name(const std::string& rest);

}  // namespace reenact::io
