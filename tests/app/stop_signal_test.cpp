// Ctrl-C and SIGTERM in a command that writes its output in one go (every command but sweep,
// app/stop_signal.hpp): the process exits 130 or 143 (README "Exit status"), not killed by the
// signal, and leaves no OUT.part, even a stale one from an earlier run. The signal is sent once
// the child catches it and has spent CPU time on the simulation (its registration of OUT.part
// comes before any work), not after a fixed delay.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "part_progress.hpp"

namespace fs = std::filesystem;

namespace {

struct Stopped {
  int status = 0;
  std::string err;
};

// Runs `drivepop simulate --config <long study> --out dir/r.h5` with a stale dir/r.h5.part in
// place, sends `sig` once the simulation runs, and returns how the process ended.
Stopped simulate_and_stop(const fs::path& dir, int sig) {
  std::ofstream(dir / "long.toml") << "[simulation]\nduration_s = 10000000.0\n";
  std::ofstream(dir / "r.h5.part") << "a stale temporary of an earlier run\n";
  const std::string cfg = (dir / "long.toml").string(), out = (dir / "r.h5").string(),
                    err = (dir / "err.txt").string();
  const pid_t pid = fork();
  if (pid == 0) {
    ::freopen(err.c_str(), "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(DRIVEPOP_BINARY, DRIVEPOP_BINARY, "simulate", "--config", cfg.c_str(), "--out",
            out.c_str(), "--threads", "1", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  Stopped r;
  const bool caught = drivepop::test::wait_until_catches(pid, sig, true);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (caught && drivepop::test::cpu_seconds(pid) < 0.3 &&
         std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ::kill(pid, caught ? sig : SIGKILL);
  ::waitpid(pid, &r.status, 0);
  std::ifstream in(err);
  r.err.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}

class StopSignal : public ::testing::TestWithParam<int> {};

TEST_P(StopSignal, SimulateExitsWithTheSignalsStatusAndLeavesNoPart) {
  const int sig = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("drivepop_stop_signal_" + std::to_string(sig) +
                                                    "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const Stopped r = simulate_and_stop(dir, sig);
  ASSERT_TRUE(WIFEXITED(r.status)) << "ended by signal " << WTERMSIG(r.status) << ": " << r.err;
  EXPECT_EQ(WEXITSTATUS(r.status), sig == SIGTERM ? 143 : 130) << r.err;
  EXPECT_EQ(r.err, std::string(sig == SIGTERM ? "drivepop: terminated" : "drivepop: interrupted") +
                       "; no incomplete output is left\n");
  EXPECT_FALSE(fs::exists(dir / "r.h5"));
  EXPECT_FALSE(fs::exists(dir / "r.h5.part")) << "the stale temporary is left";
  fs::remove_all(dir);
}

std::string signal_name(const ::testing::TestParamInfo<int>& p) {
  return p.param == SIGTERM ? "Sigterm" : "Sigint";
}

INSTANTIATE_TEST_SUITE_P(Signals, StopSignal, ::testing::Values(SIGINT, SIGTERM), signal_name);

}  // namespace
