#include "io/cache.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include "io/core/error.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

uint64_t fnv1a(const char* data, size_t n, uint64_t h = 1469598103934665603ull) {
  for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 1099511628211ull;
  return h;
}

std::string hex(uint64_t h) {
  char s[17];
  std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(h));
  return s;
}

}  // namespace

fs::path cache_dir(const std::string& sub) {
  fs::path base;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    base = x;
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    base = fs::path(home) / ".cache";
  } else {
    base = fs::temp_directory_path();
  }
  const fs::path dir = base / "reenact" / sub;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kOutput, "cannot create the cache folder '" + dir.string() + "': " + ec.message() +
                                              " (set XDG_CACHE_HOME, or use --no-cache)");
  // Part files of writers killed long ago (an entry's own are removed under its lock when it is next
  // used): a day is far beyond any write, so no live writer's part is touched.
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t n = name.size();  // "….part", or libzip's temporary "….part.XXXXXX"
    if ((n > 5 && name.compare(n - 5, 5, ".part") == 0) || (n > 12 && name[n - 7] == '.' && name.compare(n - 12, 5, ".part") == 0)) {
      std::error_code e2;
      const auto age = fs::file_time_type::clock::now() - fs::last_write_time(it->path(), e2);
      if (!e2 && age > std::chrono::hours(24)) fs::remove(it->path(), e2);
    }
  }
  return dir;
}

std::string file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, "cannot read '" + path + "'");
  std::vector<char> buf(1 << 20);
  uint64_t h = 1469598103934665603ull;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = fnv1a(buf.data(), static_cast<size_t>(in.gcount()), h);
  }
  return hex(h);
}

std::string text_hash(const std::string& text) { return hex(fnv1a(text.data(), text.size())); }

}  // namespace reenact::io
