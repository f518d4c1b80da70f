#pragma once
// The atomic-file rule of every file drivepop writes in one go: it is written as "<path>.part"
// and renamed to <path> when complete, so that nothing half-written is ever left under the
// output name (docs/guide/results-format.md, "The complete flag and atomic files").

#include <functional>
#include <string>

namespace drivepop::analysis {

// The name of the temporary file of an atomic write: path + ".part".
std::string part_path(const std::string& path);

// Calls write(part_path(path)), which must write and close the file, then renames the .part
// file to path (replacing an existing one). If write throws, the .part file is removed and the
// exception propagates: nothing half-written is left under either name.
void write_atomically(const std::string& path,
                      const std::function<void(const std::string& part)>& write);

}  // namespace drivepop::analysis
