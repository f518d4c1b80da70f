// Ctrl-C: the first SIGINT stops a sweep cleanly (exit 130, tests/app/sweep_cli_test.cpp); a
// second one ends the process at once (README "Exit status"): killed by SIGINT, well before the
// in-flight work could have finished.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "part_progress.hpp"

namespace fs = std::filesystem;

TEST(Interrupt, SecondCtrlCEndsAtOnce) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_interrupt_twice_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Blocks of 10000 drivers x 300 s (3e8 steps): each takes seconds even for the batched
  // kernel, so a clean stop after the first SIGINT (which waits for the blocks in flight) would
  // take far longer than the bound below. The signals follow the sweep's own state, not the
  // clock: the first once the .part exists (the first blocks are in flight) and the process
  // catches SIGINT, the second once its handler has run (it resets SIGINT to the default).
  std::ofstream(dir / "c.toml")
      << "[population]\nn = 20000\n[[sweep.axis]]\n"
         "parameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.0]\n";
  const std::string out = (dir / "r.h5").string(), cfg = (dir / "c.toml").string();
  const std::string part = out + ".part";  // the sweep writes OUT.part until it completes
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(DRIVEPOP_BINARY, DRIVEPOP_BINARY, "sweep", cfg.c_str(), "--out", out.c_str(),
            "--block-drivers", "10000", "--threads", "2", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(part) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (!fs::exists(part) || !drivepop::test::wait_until_catches(pid, SIGINT, true)) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the sweep never started its blocks";
  }
  ::kill(pid, SIGINT);
  ASSERT_TRUE(drivepop::test::wait_until_catches(pid, SIGINT, false)) << "the handler never ran";
  const auto t_second = std::chrono::steady_clock::now();
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_second).count();
  ASSERT_TRUE(WIFSIGNALED(status))
      << "exited with " << WEXITSTATUS(status) << " instead of being ended by the second SIGINT";
  EXPECT_EQ(WTERMSIG(status), SIGINT);
  EXPECT_LT(waited, 1.0);
  fs::remove_all(dir);
}
