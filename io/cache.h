// The per-user cache of computed results (pose tracks, clean plates, fitted appearance models) and
// the content hashes its entries are keyed by.
//
// Folder: $XDG_CACHE_HOME/reenact/<sub>/ (else ~/.cache/reenact/<sub>/, else the temp folder).
// Keys hash the input's bytes, not its name or time, so a renamed or copied video hits its entry
// and an edited one misses it.
//
//   const std::string key = io::text_hash(io::file_hash("walk.mp4") + "|settings");
//   const std::filesystem::path entry = io::cache_dir("tracks") / (key + ".npz");
#pragma once

#include <filesystem>
#include <string>

namespace reenact::io {

// The cache folder of `sub` (created on demand). Part files writers left more than a day ago are
// removed on the way. Error(kOutput) naming the folder when it cannot be created.
std::filesystem::path cache_dir(const std::string& sub);

// FNV-1a 64 of a file's bytes (Error(kInput) if unreadable), and of a string, as 16 hex digits.
std::string file_hash(const std::string& path);
std::string text_hash(const std::string& text);

}  // namespace reenact::io
