#include "io/data_dir.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

fs::path executable_folder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);  // Linux: the real file, links resolved
  return ec ? fs::current_path(ec) : exe.parent_path();
}

}  // namespace

std::string data_dir() {
  if (const char* env = std::getenv("REENACT_DATA_DIR"); env && *env) return env;
  const fs::path start = executable_folder();
  fs::path dir = start;
  for (int up = 0; up <= 3 && !dir.empty(); ++up, dir = dir.parent_path()) {
    std::error_code ec;
    const fs::path candidate = dir / "share" / "reenact";
    if (fs::is_directory(candidate / "models", ec)) return candidate.string();
    if (dir == dir.root_path()) break;
  }
  return (start.parent_path() / "share" / "reenact").lexically_normal().string();
}

std::string data_path(const std::string& relative) { return (fs::path(data_dir()) / relative).string(); }

}  // namespace reenact::io
