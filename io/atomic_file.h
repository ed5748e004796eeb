// Whole-file outputs written atomically (house rule 7): `write` fills a part file of its own
// ("<path>.<pid>-<random>.part", io/file_lock.h), which is then renamed to `path`, so processes
// writing the same file (a shared cache) never rename one another's parts; if anything throws, the part file is removed and Error(kOutput) names `path`.
// For writers that take a file name (torch archives, libzip); plain bytes: pipeline/process/file_output.h.
//
//   io::write_atomically("model.pt", [&](const std::string& part) { archive.save_to(part); });
#pragma once

#include <functional>
#include <string>

namespace reenact::io {

void write_atomically(const std::string& path, const std::function<void(const std::string& part)>& write);

// `bytes` into `path` the same way, every write checked (Error(kOutput) with out_of_space's reason).
// For torch archives: serialise them to memory first — libtorch's file writer aborts the process
// (an exception from a destructor) when a write fails, e.g. on a full disk.
void write_file_atomically(const std::string& path, const std::string& bytes);

// Why a write to `path` may have failed for want of room, for the error message: "the disk is
// full (N kB free on its file system)" when under 1 MB is left, "the disk is full for this process:
// the file size limit (ulimit -f) is N bytes" when one is set; "" otherwise. Writers append it.
std::string out_of_space(const std::string& path);

}  // namespace reenact::io
