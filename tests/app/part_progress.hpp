#pragma once
// What a running sweep has done, seen from outside, for the signal tests: the blocks marked done
// in its OUT.part (read as raw bytes of /checkpoint/block_done, located once through HDF5), and
// whether a process still catches a signal (its handler has not yet run and reset it). The
// tests send their signals when these say the sweep is where the test wants it, not after a
// fixed delay, so a fast or a slow machine (a sanitizer build) reaches the same moment.
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>

#include "drivepop/analysis/io/h5.hpp"
#include "kill_torture.hpp"

namespace drivepop::test {

// Where the flags of `part` are, once it exists and opens (HDF5 file locking is off for this
// process: the running sweep holds the file open for writing); nothing while it does not.
inline std::optional<std::pair<std::uint64_t, std::uint64_t>> done_flags_extent(
    const std::string& part) {
  if (!std::filesystem::exists(part)) return std::nullopt;
  ::setenv("HDF5_USE_FILE_LOCKING", "FALSE", 1);
  try {
    const auto f = analysis::h5::File::open(part);
    const auto [offset, size] = f.root().open_dataset("checkpoint/block_done").raw_extent();
    if (size == 0) return std::nullopt;
    return std::make_pair(static_cast<std::uint64_t>(offset),
                          static_cast<std::uint64_t>(offset + size));
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// Waits until the sweep `pid` writing `part` has at least `more` blocks marked done beyond those
// done when the flags were first seen (at least `more` in all if `absolute`), at most `limit`.
// Returns the count reached, or -1 if the process ended first (its wait status in *status)
// or the limit passed (*status = -1).
inline int wait_for_blocks(pid_t pid, const std::string& part, int more, int* status,
                           bool absolute = false,
                           std::chrono::seconds limit = std::chrono::seconds(300)) {
  using clock = std::chrono::steady_clock;
  const auto give_up = clock::now() + limit;
  std::optional<std::pair<std::uint64_t, std::uint64_t>> flags;
  int target = -1;
  for (;;) {
    if (::waitpid(pid, status, WNOHANG) == pid) return -1;
    if (clock::now() >= give_up) {
      *status = -1;
      return -1;
    }
    if (!flags) flags = done_flags_extent(part);
    if (flags) {
      const int done = torture_detail::flags_set(part, *flags);
      if (target < 0) target = absolute ? more : done + more;
      if (done >= target) return done;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

// Whether process `pid` has a handler installed for `sig` (/proc/<pid>/status, SigCgt).
inline bool catches(pid_t pid, int sig) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("SigCgt:", 0) == 0) {
      const std::uint64_t mask = std::stoull(line.substr(7), nullptr, 16);
      return (mask >> (sig - 1)) & 1u;
    }
  return false;
}

// Waits until `pid` catches `sig` (wanted = true) or no longer does (false), at most `limit`.
inline bool wait_until_catches(pid_t pid, int sig, bool wanted,
                               std::chrono::seconds limit = std::chrono::seconds(60)) {
  const auto give_up = std::chrono::steady_clock::now() + limit;
  while (catches(pid, sig) != wanted) {
    if (std::chrono::steady_clock::now() >= give_up) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

// The CPU seconds (user + system, all threads) process `pid` has used, from /proc/PID/stat;
// -1 once it is gone.
inline double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return -1;
  std::istringstream rest(text.substr(close + 2));
  std::string field;
  for (int i = 3; i < 14; ++i) rest >> field;  // fields 3..13: state .. cmajflt
  unsigned long long utime = 0, stime = 0;
  rest >> utime >> stime;
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

}  // namespace drivepop::test
