#include "drivepop/analysis/io/atomic_file.hpp"

#include <filesystem>
#include <system_error>

namespace drivepop::analysis {

std::string part_path(const std::string& path) {
  return path + ".part";
}

void write_atomically(const std::string& path,
                      const std::function<void(const std::string& part)>& write) {
  const std::string part = part_path(path);
  try {
    write(part);
    std::filesystem::rename(part, path);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(part, ec);
    throw;
  }
}

}  // namespace drivepop::analysis
