#pragma once
// Runs the drivepop binary of this build (DRIVEPOP_BINARY) with arguments, for the command-line
// tests: its exit status and everything it printed (stdout and stderr). A binary killed by a
// signal (a crash, a sanitizer abort) is reported as status 128 + signal with `signalled` set,
// never as a clean exit.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace drivepop::test {

struct Result {
  int status;
  std::string out;  // stdout + stderr
  bool signalled = false;
};

// Decodes a wait status: the exit code, or 128 + signal (flagged) when killed by a signal.
inline Result decode_wait_status(int st, std::string out) {
  if (st == -1) return {-1, std::move(out), false};
  if (WIFSIGNALED(st)) return {128 + WTERMSIG(st), std::move(out), true};
  if (WIFEXITED(st)) return {WEXITSTATUS(st), std::move(out), false};
  return {-1, std::move(out), false};
}

inline Result run(const std::string& args) {
  // exec: the shell is replaced by the binary, so a signal that kills it reaches pclose's status
  // (a shell in between would turn it into exit status 128 + n, indistinguishable from exit).
  const std::string cmd = "exec " + std::string(DRIVEPOP_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, "popen failed", false};
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  return decode_wait_status(pclose(p), std::move(out));
}

}  // namespace drivepop::test
