// SIGTERM honoured within a second in the stages around the blocks (README "Exit status"):
// while a new OUT.part.new is laid out (its datasets filled) nothing complete-looking is left;
// while a resume verifies the finished blocks' checksums the OUT.part is left byte for byte;
// while the finish computes /stability the OUT.part is left whole for --resume.
// The test-only drivepop's DRIVEPOP_TEST_IO_DELAY_US (testing_seams.cpp) slows every dataset write
// and every verified block, so each stage lasts seconds however fast the machine; the signals
// follow the sweep's state (the file it creates, the file it holds open), not the clock.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "drivepop/analysis/sweep/writer.hpp"
#include "part_progress.hpp"

namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string slurp_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Starts `drivepop sweep cfg --out out --threads 2 --block-drivers 50 [extra]` with stderr to
// err_path, every block checkpointed and, when delay_us > 0, DRIVEPOP_TEST_IO_DELAY_US set.
pid_t start_sweep(const std::string& cfg, const std::string& out, const std::string& err_path,
                  long delay_us, const char* extra = nullptr) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  if (delay_us > 0) ::setenv("DRIVEPOP_TEST_IO_DELAY_US", std::to_string(delay_us).c_str(), 1);
  ::setenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK", "1", 1);
  ::freopen(err_path.c_str(), "w", stderr);
  ::freopen("/dev/null", "w", stdout);
  ::execl(DRIVEPOP_TESTING_BINARY, DRIVEPOP_TESTING_BINARY, "sweep", cfg.c_str(), "--out",
          out.c_str(), "--threads", "2", "--block-drivers", "50", extra,
          static_cast<char*>(nullptr));
  ::_exit(127);
}

// Waits (at most 120 s) until ready() holds while `pid` runs; false if it ended or never did.
bool wait_until(pid_t pid, const std::function<bool()>& ready) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  while (!ready()) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    if (std::chrono::steady_clock::now() >= give_up) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return true;
}

// Whether process `pid` holds `path` open.
bool holds_open(pid_t pid, const fs::path& path) {
  std::error_code ec;
  const fs::path target = fs::weakly_canonical(path, ec);
  for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code e2;
    if (fs::read_symlink(e.path(), e2) == target) return true;
  }
  return false;
}

// SIGTERM to pid; its wait status, and the seconds from the signal to its end in *seconds.
int terminate(pid_t pid, double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return status;
}

constexpr const char* kStopStudy =
    "[population]\nn = 400\n[simulation]\nduration_s = 5.0\nwarmup_s = 1.0\n"
    "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.0]\n";

}  // namespace

TEST(StopStage, SigtermWhileLayingOutThePartLeavesNothing) {
  const fs::path dir = fresh_dir("drivepop_stop_layout");
  std::ofstream(dir / "c.toml") << kStopStudy;
  const std::string out = (dir / "r.h5").string();
  // 0.2 s after every dataset write: the layout (the drivers, the variants, every dataset of
  // /runs and /checkpoint created and filled) lasts several seconds.
  const pid_t pid = start_sweep((dir / "c.toml").string(), out, (dir / "err").string(), 200000);
  ASSERT_GE(pid, 0);
  const bool laying_out = wait_until(
      pid, [&] { return fs::exists(out + ".part.new") && drivepop::test::catches(pid, SIGTERM); });
  if (!laying_out) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the sweep never started its layout: " << slurp_text(dir / "err");
  }
  double seconds = 0.0;
  const int status = terminate(pid, &seconds);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 143) << slurp_text(dir / "err");
  EXPECT_LT(seconds, 1.0);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".part")) << "a stop while laying out left a .part";
  EXPECT_FALSE(fs::exists(out + ".part.new"));
  const std::string err = slurp_text(dir / "err");
  EXPECT_NE(err.find("interrupted while"), std::string::npos) << err;
  EXPECT_NE(err.find("r.h5.part.new"), std::string::npos) << err;
  EXPECT_NE(err.find("no .part is left"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(StopStage, SigtermWhileVerifyingAResumeLeavesThePartAsItWas) {
  const fs::path dir = fresh_dir("drivepop_stop_verify");
  std::ofstream(dir / "c.toml") << kStopStudy;
  const std::string cfg = (dir / "c.toml").string(), out = (dir / "r.h5").string();
  const std::string part = out + ".part";
  // An interrupted sweep with finished blocks: stopped once 4 blocks are marked done.
  const pid_t first = start_sweep(cfg, out, (dir / "err1").string(), 20000);
  ASSERT_GE(first, 0);
  int st = 0;
  const int done = drivepop::test::wait_for_blocks(first, part, 4, &st, true);
  if (done < 0) {
    ::kill(first, SIGKILL);
    ::waitpid(first, nullptr, 0);
    FAIL() << "the first sweep ended (status " << st << ") before 4 blocks were done";
  }
  double seconds = 0.0;
  ASSERT_EQ(WEXITSTATUS(terminate(first, &seconds)), 143) << slurp_text(dir / "err1");
  ASSERT_TRUE(fs::exists(part));
  const std::string before = slurp_text(part);

  // The resume: 0.5 s after every verified block, at least 2 s of verification.
  const pid_t pid = start_sweep(cfg, out, (dir / "err2").string(), 500000, "--resume");
  ASSERT_GE(pid, 0);
  const bool verifying = wait_until(pid, [&] { return holds_open(pid, part); });
  if (!verifying) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the resume never opened the .part: " << slurp_text(dir / "err2");
  }
  const int status = terminate(pid, &seconds);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 143) << slurp_text(dir / "err2");
  EXPECT_LT(seconds, 1.0);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(slurp_text(part), before) << "a stop while verifying changed the .part";
  EXPECT_NE(slurp_text(dir / "err2").find("interrupted while verifying"), std::string::npos)
      << slurp_text(dir / "err2");
  fs::remove_all(dir);
}

TEST(StopStage, SigtermWhileTheFinishComputesStabilityKeepsThePartWhole) {
  const fs::path dir = fresh_dir("drivepop_stop_finish");
  // 2 x 12000 pairs of 0.2 s runs: the runs take about a second, /stability (about 200 us of
  // CPU a pair) several, computed in the finish after the finishing copy appears.
  std::ofstream(dir / "c.toml") << "[population]\nn = 12000\n[simulation]\nduration_s = 0.2\n"
                                   "warmup_s = 0.0\n[[sweep.axis]]\nparameter = "
                                   "\"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.0]\n";
  const std::string out = (dir / "r.h5").string();
  const fs::path finishing = drivepop::analysis::finishing_path(out);
  const pid_t pid =
      start_sweep((dir / "c.toml").string(), out, (dir / "err").string(), 0, "--stability");
  ASSERT_GE(pid, 0);
  // Once the finishing copy appears, the copy and /summary take well under 1 s of CPU and
  // /stability several: 1 s of the process's CPU later it is computing /stability.
  bool in_stability = wait_until(pid, [&] { return fs::exists(finishing); });
  const double cpu_at_finish = in_stability ? drivepop::test::cpu_seconds(pid) : 0.0;
  in_stability =
      in_stability && wait_until(pid, [&] {
        return drivepop::test::cpu_seconds(pid) >= cpu_at_finish + 1.0 && fs::exists(finishing);
      });
  if (!in_stability) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the sweep's finish ended before its /stability was under way: "
           << slurp_text(dir / "err");
  }
  double seconds = 0.0;
  const int status = terminate(pid, &seconds);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 143) << slurp_text(dir / "err");
  EXPECT_LT(seconds, 1.0);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(finishing));
  EXPECT_TRUE(fs::exists(out + ".part"));
  EXPECT_NE(slurp_text(dir / "err").find("--resume continues it"), std::string::npos)
      << slurp_text(dir / "err");
  fs::remove_all(dir);
}
