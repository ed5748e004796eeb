#include "io/atomic_file.h"

#include <filesystem>
#include <stdexcept>

#include "io/error.h"

namespace reenact::io {

void write_atomically(const std::string& path, const std::function<void(const std::string& part)>& write) {
  const std::string part = path + ".part";
  try {
    write(part);
    std::filesystem::rename(part, path);
  } catch (const std::exception& e) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': " + e.what() + " (is the folder writable?)");
  }
}

}  // namespace reenact::io
