// Whole-file outputs written atomically (house rule 7): `write` fills "<path>.part", which is then
// renamed to `path`; if anything throws, the part file is removed and Error(kOutput) names `path`.
// For writers that take a file name (torch archives, libzip); plain bytes: pipeline/file_output.h.
//
//   io::write_atomically("model.pt", [&](const std::string& part) { archive.save_to(part); });
#pragma once

#include <functional>
#include <string>

namespace reenact::io {

void write_atomically(const std::string& path, const std::function<void(const std::string& part)>& write);

}  // namespace reenact::io
