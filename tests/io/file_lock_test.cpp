// io::FileLock between real processes (fork): the second waits while the first holds the lock,
// is told who holds it, and gets it when the first lets go — also when the first is killed with -9
// (the kernel drops a dead holder's flock). Part-file names are unique per writer, and
// remove_stale_parts removes a path's part files by age, nothing else.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "io/core/error.h"
#include "io/file_lock.h"
#include "tests/support/test_support.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// A child that takes the lock, says so through `flag` (a file), then holds it for `hold_ms` (or
// until killed) and exits 0.
pid_t holder(const std::string& lock, const std::string& flag, int hold_ms) {
  const pid_t pid = fork();
  if (pid == 0) {  // the child must never return into GoogleTest
    try {
      FileLock l(lock, "test holder");
      std::ofstream(flag) << "locked";
      std::this_thread::sleep_for(std::chrono::milliseconds(hold_ms));
    } catch (...) {
      _exit(1);
    }
    _exit(0);
  }
  return pid;
}

void wait_for_file(const std::string& path) {
  const auto t0 = Clock::now();
  while (!fs::exists(path) && Clock::now() - t0 < std::chrono::seconds(10))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(path));
}

TEST(FileLock, ASecondProcessWaitsAndIsToldWhoHoldsIt) {
  test::TempDir tmp;
  const std::string lock = tmp.file("entry.lock"), flag = tmp.file("flag");
  const pid_t pid = holder(lock, flag, 600);
  wait_for_file(flag);
  std::string seen;
  int calls = 0;
  const auto t0 = Clock::now();
  {
    FileLock mine(lock, "test waiter", [&](const std::string& h, double) { seen = h, ++calls; });
    const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_TRUE(mine.waited());
    EXPECT_GT(waited, 0.3);
    EXPECT_GT(calls, 0);
    EXPECT_NE(seen.find("pid " + std::to_string(pid) + " on "), std::string::npos) << seen;
    EXPECT_NE(seen.find("test holder"), std::string::npos) << seen;
    EXPECT_EQ(mine.holder_seen(), seen);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // Nobody holds it now: no wait.
  FileLock again(lock, "");
  EXPECT_FALSE(again.waited());
}

TEST(FileLock, AHolderKilledWithSigkillFreesTheLock) {
  test::TempDir tmp;
  const std::string lock = tmp.file("entry.lock"), flag = tmp.file("flag");
  const pid_t pid = holder(lock, flag, 60000);
  wait_for_file(flag);
  std::thread killer([pid] {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    kill(pid, SIGKILL);
  });
  const auto t0 = Clock::now();
  FileLock mine(lock, "after the kill", [](const std::string&, double s) {
    if (s > 10) throw std::runtime_error("the killed holder's lock was never freed");
  });
  killer.join();
  EXPECT_TRUE(mine.waited());
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 5.0);
  waitpid(pid, nullptr, 0);
}

TEST(FileLock, AWaiterThatThrowsGivesUp) {
  test::TempDir tmp;
  const std::string lock = tmp.file("entry.lock"), flag = tmp.file("flag");
  const pid_t pid = holder(lock, flag, 60000);
  wait_for_file(flag);
  EXPECT_THROW(FileLock(lock, "", [](const std::string&, double) { throw std::runtime_error("interrupted"); }),
               std::runtime_error);
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

TEST(FileLock, PartNamesAreUniqueAndStalePartsGoByAge) {
  test::TempDir tmp;
  const std::string entry = tmp.file("k.npz");
  std::set<std::string> names;
  for (int i = 0; i < 100; ++i) names.insert(unique_part_path(entry));
  EXPECT_EQ(names.size(), 100u);
  const std::string one = *names.begin();
  EXPECT_EQ(fs::path(one).parent_path(), fs::path(entry).parent_path());
  EXPECT_EQ(one.rfind(entry + "." + std::to_string(getpid()) + "-", 0), 0u) << one;
  EXPECT_EQ(fs::path(one).extension(), ".part");

  // The entry's parts (old-style, writer-unique, its checkpoint's, libzip's temporary) and what must stay:
  // the entry, its lock, another entry's part, and the part of an output named "<entry>.mp4".
  for (const std::string& f : {entry + ".part", entry + ".1-aa.part", entry + ".ckpt.2-bb.part",
                               entry + ".3-cc.part.Xy12Z9", entry, entry + ".lock", tmp.file("other.npz.3-cc.part"),
                               entry + ".mp4.part", entry + ".mp4.4-dd.part"})
    std::ofstream(f) << "x";
  EXPECT_EQ(remove_stale_parts(entry, 3600), 0);  // all are new
  const auto old = fs::file_time_type::clock::now() - std::chrono::hours(2);
  fs::last_write_time(entry + ".1-aa.part", old);
  EXPECT_EQ(remove_stale_parts(entry, 3600), 1);
  EXPECT_FALSE(fs::exists(entry + ".1-aa.part"));
  EXPECT_EQ(remove_stale_parts(entry, 0), 3);  // the rest of the entry's parts
  for (const std::string& f : {entry + ".part", entry + ".ckpt.2-bb.part", entry + ".3-cc.part.Xy12Z9"})
    EXPECT_FALSE(fs::exists(f)) << f;
  for (const std::string& f : {entry, entry + ".lock", tmp.file("other.npz.3-cc.part"), entry + ".mp4.part",
                               entry + ".mp4.4-dd.part"})
    EXPECT_TRUE(fs::exists(f)) << f;
}

TEST(FileLock, AnUncreatableLockFileIsAnOutputErrorNamingIt) {
  try {
    FileLock l("/nonexistent-folder/x.lock", "");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kOutput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent-folder/x.lock"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::io
