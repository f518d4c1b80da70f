// A sweep SIGKILLed 20 to 45 times, at moments spread over its creation, its run and its finish,
// many of them inside an HDF5 write or flush (tests/app/kill_torture.hpp), resumed after each kill:
// no kill leaves a .part that cannot be resumed or whose HDF5 metadata changed, and the final
// /runs, /summary and per-block counts are bit for bit those of the uninterrupted sweep.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "drivepop/analysis/io/results.hpp"
#include "kill_torture.hpp"
#include "run_binary.hpp"
#include "same_bits.hpp"

namespace fs = std::filesystem;
using drivepop::test::expect_same_bits;

TEST(SweepTorture, KilledAtManyMomentsItResumesToTheSameBits) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_sweep_torture_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // 60 drivers x 3 speeds of 11 s, blocks of 2 drivers: 90 blocks, each written, flushed and
  // checkpointed on its own; adaptation on, so /adaptation is written block by block too.
  std::ofstream(dir / "c.toml") << "seed = 5\n[simulation]\nwarmup_s = 1.0\nduration_s = 10.0\n"
                                   "[population]\nn = 60\nadaptation = \"crossover\"\n"
                                   "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
                                   "values = [50.0, 90.0, 130.0]\n";
  const std::string cfg = (dir / "c.toml").string(), ref = (dir / "ref.h5").string();
  const std::string out = (dir / "k.h5").string();
  const auto r = drivepop::test::run("sweep -q " + cfg + " --block-drivers 2 --out " + ref);
  ASSERT_EQ(r.status, 0) << r.out;
  std::string target = out;
  const drivepop::test::Launch launch = [&](bool resume) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      ::setenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK", "1", 1);
      ::setenv("DRIVEPOP_TEST_IO_DELAY_US", "1000", 1);
      ::freopen("/dev/null", "w", stdout);
      ::freopen("/dev/null", "w", stderr);
      std::vector<const char*> argv = {
          DRIVEPOP_TESTING_BINARY, "sweep",           "-q", cfg.c_str(), "--out",
          target.c_str(),          "--block-drivers", "2"};
      if (resume) argv.push_back("--resume");
      argv.push_back(nullptr);
      ::execv(DRIVEPOP_TESTING_BINARY, const_cast<char* const*>(argv.data()));
      ::_exit(127);
    }
    ::setpgid(pid, pid);  // also here: a kill may come before the child ran at all
    return pid;
  };
  // The kill moments are fractions of an uninterrupted session with the hooks (T, about 2.5 s
  // here; longer under sanitizers): the hooks alone must not change the bits either.
  target = (dir / "timed.h5").string();
  const auto t0 = std::chrono::steady_clock::now();
  int st = 0;
  ::waitpid(launch(false), &st, 0);
  const double T = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  expect_same_bits(target, ref);
  target = out;
  // About 30 kills: 3 early ones (starting, sampling the population), 3 as soon as the file
  // being created appears, then through the run each 0 to 6 ms after 2 to 6 more blocks are
  // marked done (so that every session advances, whatever the machine's load) while more than
  // 4 blocks are left, then 6 inside the finish (0 to 40 ms after the last block's flag or
  // after the finishing copy appears: summary, copy, labels, flush, rename). The IO delay (1 ms a
  // write or flush) puts most kill moments inside the write path.
  const std::string creating = drivepop::analysis::creating_path(out);
  const std::string finishing = drivepop::analysis::finishing_path(out);
  int in_finish = 0;
  const drivepop::test::NextKill next = [&, T](const drivepop::test::TortureOutcome& o) {
    using drivepop::test::KillAt;
    const int k = o.kills;
    if (k < 3) return KillAt{T * (0.008 + 0.006 * k), "", 0};
    if (k < 6 && o.blocks < 0) return KillAt{0.003 * (k - 3), creating, 0};
    // No .part yet: time it, later each time, so that a slow layout (seen under ASan and TSan:
    // every kill at 0.1 T landed in it and the run was never reached) is passed.
    if (o.blocks < 0 && k < 12) return KillAt{T * (0.1 + 0.15 * (k - 6)), "", 0};
    if (k < 45 && !o.all_done && o.blocks - o.blocks_done_last > 4)
      return KillAt{0.002 * (k % 4), "", 2 + (k * 7) % 5};
    // The finish: timed from the last block's flag while blocks are left, else from the copy.
    const double offsets[] = {0.0, 0.003, 0.008, 0.015, 0.025, 0.040};
    if (in_finish >= 6) return KillAt{};
    const double d = offsets[in_finish++];
    return o.all_done ? KillAt{d, finishing, 0} : KillAt{d, "", 0, true};
  };
  const auto t = drivepop::test::kill_torture(launch, out, next);
  std::printf(
      "T %.2f s, kills %d: before any file %d, creating %d, running %d, finishing %d; blocks done "
      "%d..%d\n",
      T, t.kills, t.before_any_file, t.while_creating, t.while_running, t.while_finishing,
      t.blocks_done_min, t.blocks_done_max);
  ASSERT_EQ(t.last_status, 0);
  EXPECT_GE(t.kills, 20);
  EXPECT_GE(t.while_running, 10);
  EXPECT_GE(t.before_any_file + t.while_creating, 1);  // the start was hit
  // A kill inside the finish (summary, copy, rename) is attempted but not guaranteed: on a quiet
  // machine the finish can end before the kill lands (measured: 1 run in 2 missed it).
  // The count is printed above; making it certain needs a pause hook inside the finish.
  if (t.while_finishing == 0) std::printf("no kill landed inside the finish this time\n");
  EXPECT_FALSE(fs::exists(drivepop::analysis::part_path(out)));
  expect_same_bits(out, ref);
  fs::remove_all(dir);
}
