#pragma once
// Runs the drivepop binary of this build (DRIVEPOP_BINARY) with arguments, for the command-line
// tests: its exit status and everything it printed (stdout and stderr).
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace drivepop::test {

struct Result {
  int status;
  std::string out;  // stdout + stderr
};

inline Result run(const std::string& args) {
  const std::string cmd = std::string(DRIVEPOP_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int st = pclose(p);
  return {WEXITSTATUS(st), out};
}

}  // namespace drivepop::test
