// `mpirun -np R drivepop sweep` (a -DDRIVEPOP_MPI=ON build, scripts/test-mpi.sh): every rank
// writes its blocks' hyperslabs of the one file collectively; /runs, /summary and the
// per-block counts (and /stability, written by rank 0 at the finish) are bit for bit those of the
// serial sweep for 2 and 3 ranks and any thread count; a distributed sweep killed mid-way resumes
// (with other rank counts too) to the same bits, also when killed again and again, inside its
// writes and flushes, its creation and its finish (the kill torture of tests/app/kill_torture.hpp
// with 2 ranks). In the default (serial) build these tests are skipped: there is no MPI to test.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"

#include "kill_torture.hpp"
#include "part_progress.hpp"
#include "run_binary.hpp"
#include "same_bits.hpp"
#include "stability_bits.hpp"

namespace fs = std::filesystem;
using drivepop::test::expect_same_bits;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

#ifdef DRIVEPOP_MPI
constexpr bool kMpiBuild = true;
#else
constexpr bool kMpiBuild = false;
#endif

// OpenMPI refuses to run as root unless told; --oversubscribe: more ranks than cores here.
// A shell command prefix; `exec` makes mpirun the shell's own process.
std::string mpirun(int ranks) {
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader "
         "exec mpirun --oversubscribe -np " +
         std::to_string(ranks) + " ";
}

Result run_mpi(int ranks, const std::string& args) {
  const std::string cmd = mpirun(ranks) + DRIVEPOP_BINARY + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  // A rank or mpirun killed by a signal is 128 + signal and flagged, never a clean exit.
  return drivepop::test::decode_wait_status(pclose(p), std::move(out));
}

// Whether a process of this machine has `needle` in its command line (the ranks of a killed
// mpirun can outlive it for a moment: they must be gone before the resume).
bool process_with(const std::string& needle) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline", std::ios::binary);
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos && std::stoi(name) != ::getpid()) return true;
  }
  return false;
}

// SIGKILLs every process of this machine with `needle` in its command line (the ranks of a
// sweep writing that file: OpenMPI starts them in process groups of their own).
void kill_all_with(const std::string& needle) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline", std::ios::binary);
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos && std::stoi(name) != ::getpid())
      ::kill(std::stoi(name), SIGKILL);
  }
}

std::vector<std::uint64_t> block_checksums(const std::string& file) {
  const drivepop::analysis::h5::File f = drivepop::analysis::h5::File::open(file);
  return f.root().open_dataset("checkpoint/block_fnv1a64").read<std::uint64_t>().data;
}

class SweepMpi : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!kMpiBuild) GTEST_SKIP() << "a build without -DDRIVEPOP_MPI=ON";
    dir_ = fs::temp_directory_path() /
           ("drivepop_sweep_mpi_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // 120 drivers x 4 variants x 2 replicates of 20 s, blocks of 7 drivers (72 blocks: the
    // ranks get unequal numbers of blocks); adaptation on, so /adaptation is written too.
    std::ofstream(dir_ / "c.toml")
        << "seed = 11\n[simulation]\nwarmup_s = 2.0\nduration_s = 20.0\nreplicates = 2\n"
           "[population]\nn = 120\nadaptation = \"crossover\"\n[[sweep.axis]]\n"
           "parameter = \"vehicle.speed_ft_per_s\"\nvalues = [50.0, 80.0, 110.0, 140.0]\n";
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string path(const std::string& n) { return (dir_ / n).string(); }
  std::string args(const std::string& out, const std::string& extra = "") {
    return "sweep -q --stability " + path("c.toml") + " --block-drivers 7 --out " + path(out) +
           " " + extra;
  }
  fs::path dir_;
};

}  // namespace

TEST_F(SweepMpi, RanksWriteTheSameBitsAsTheSerialSweep) {
  Result r = run(args("serial.h5", "--threads 2"));
  ASSERT_EQ(r.status, 0) << r.out;
  for (const auto& [ranks, threads] : {std::pair{2, 1}, {2, 2}, {3, 1}}) {
    const std::string out = "np" + std::to_string(ranks) + "t" + std::to_string(threads) + ".h5";
    r = run_mpi(ranks, args(out, "--threads " + std::to_string(threads)));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("stable % [95% CI]"), std::string::npos) << r.out;  // rank 0 prints
    expect_same_bits(path(out), path("serial.h5"));
    // Each rank wrote its own blocks' checksums: the serial ones, and `check` finds them intact.
    EXPECT_EQ(block_checksums(path(out)), block_checksums(path("serial.h5")));
    const Result c = run("check " + path(out));
    EXPECT_EQ(c.status, 0) << c.out;
    // /stability is written at the finish by the writing rank alone, the serial bits.
    drivepop::test::expect_same_stability(path(out), path("serial.h5"));
  }
}

// On a course (ISO 3888-1): the measures per segment and the gates, written by each rank for its
// own blocks, are the serial sweep's bits (same_bits enumerates every /runs and /summary dataset).
TEST_F(SweepMpi, RanksWriteTheSameBitsOnACourse) {
  std::ofstream(path("course.toml"))
      << "seed = 3\n[simulation]\nwarmup_s = 2.0\nduration_s = 8.0\nreplicates = 2\n"
         "[course]\nkind = \"iso3888_1\"\n[population]\nn = 30\n[[sweep.axis]]\n"
         "parameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.0]\n";
  const std::string common = "sweep -q " + path("course.toml") + " --block-drivers 7 --out ";
  Result r = run(common + path("serial.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_mpi(2, common + path("np2.h5") + " --threads 1");
  ASSERT_EQ(r.status, 0) << r.out;
  const drivepop::analysis::ResultsReader rd(path("np2.h5"));
  ASSERT_TRUE(rd.file().root().open_group("runs").exists("segment_sdlp"));
  ASSERT_TRUE(rd.file().root().open_group("runs").exists("cones_hit"));
  expect_same_bits(path("np2.h5"), path("serial.h5"));
  const Result c = run("check " + path("np2.h5"));
  EXPECT_EQ(c.status, 0) << c.out;
}

// A course per variant: over a radius (the courses share their segment names: the per-segment
// datasets, each rank's blocks of each variant's course) and over a list of courses (no segment
// axis: the whole-run measures), two ranks write the serial sweep's bits.
TEST_F(SweepMpi, RanksWriteTheSameBitsOnACourseAxis) {
  const std::string common =
      "seed = 5\n[simulation]\nwarmup_s = 2.0\nduration_s = 12.0\n"
      "[population]\nn = 24\n[course]\nlead_in_ft = 50.0\n"
      "arc_length_ft = 400.0\n";
  std::ofstream(path("radius.toml"))
      << common << "kind = \"constant_radius\"\n[[sweep.axis]]\nparameter = \"course.radius_ft\"\n"
      << "values = [-700.0, 900.0, 3000.0]\n";
  std::ofstream(path("kinds.toml"))
      << common << "radius_ft = 900.0\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
      << "values = [\"straight\", \"constant_radius\", \"iso3888_1\"]\n";
  for (const std::string name : {"radius", "kinds"}) {
    const std::string run_args = "sweep -q " + path(name + ".toml") + " --block-drivers 5 --out ";
    Result r = run(run_args + path(name + "_serial.h5"));
    ASSERT_EQ(r.status, 0) << r.out;
    r = run_mpi(2, run_args + path(name + "_np2.h5") + " --threads 1");
    ASSERT_EQ(r.status, 0) << r.out;
    const drivepop::analysis::ResultsReader rd(path(name + "_np2.h5"));
    EXPECT_EQ(rd.file().root().open_group("runs").exists("segment_sdlp"), name == "radius");
    EXPECT_TRUE(rd.file().root().open_group("course").is_group("variant_1")) << name;
    expect_same_bits(path(name + "_np2.h5"), path(name + "_serial.h5"));
    const Result c = run("check " + path(name + "_np2.h5"));
    EXPECT_EQ(c.status, 0) << c.out;
  }
}

TEST_F(SweepMpi, KilledDistributedSweepResumesToTheSameBits) {
  // 4000 s runs (3.8e8 steps): seconds even for the batched kernel on both cores, several times
  // longer than the kill point (at 1000 s the sweep finished first on a quiet machine).
  ASSERT_EQ(run(args("serial.h5", "--duration 4000")).status, 0);
  const std::string out = path("k.h5"), part = out + ".part";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setpgid(0, 0);  // mpirun and its ranks in their own group, killed together
    ::freopen("/dev/null", "w", stdout);
    ::freopen("/dev/null", "w", stderr);
    const std::string cmd = mpirun(2) + DRIVEPOP_BINARY + " " + args("k.h5", "--duration 4000");
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Killed once the file marks a block done (read from outside, not timed).
  int st = 0;
  const int at = drivepop::test::wait_for_blocks(pid, part, 1, &st, true);
  kill_all_with(out);  // the ranks (in groups of their own), then mpirun's group
  ::kill(-pid, SIGKILL);
  if (at >= 0) ::waitpid(pid, &st, 0);
  ASSERT_GE(at, 1) << "the sweep ended (status " << st << ") before a block was marked done";
  const auto t1 = std::chrono::steady_clock::now();
  while (process_with(out) && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_FALSE(process_with(out)) << "ranks of the killed sweep still run";
  ASSERT_TRUE(fs::exists(part)) << "the sweep finished before it was killed";
  ASSERT_FALSE(fs::exists(out));
  {  // partial progress: some blocks done, not all
    const auto f = drivepop::analysis::h5::File::open(part);
    const auto marks = drivepop::analysis::Checkpoint::open(f).read_done();
    const auto done = std::count(marks.begin(), marks.end(), std::uint8_t{1});
    EXPECT_GE(done, 1);
    EXPECT_LT(done, static_cast<std::ptrdiff_t>(marks.size()));
  }
  // What the killed ranks left checks intact (the resume verifies it too, on rank 0).
  const Result c = run("check " + part);
  EXPECT_EQ(c.status, 0) << c.out;
  // Resume with 3 ranks: the blocks not done are split anew.
  const Result r = run_mpi(3, args("k.h5", "--duration 4000 --resume"));
  ASSERT_EQ(r.status, 0) << r.out;
  expect_same_bits(out, path("serial.h5"));
  drivepop::test::expect_same_stability(out, path("serial.h5"));
}

// The kill schedule follows the file, not the clock: a kill as the file being created appears,
// one as soon as the .part appears (which tells where its block flags are), then kills each a
// few blocks further on while more than 8 blocks are left, then 2 inside the finish. Each kill in
// the run must leave partial progress behind (some blocks done, not all).
TEST_F(SweepMpi, KilledAtManyMomentsTwoRanksResumeToTheSameBits) {
  // 60 drivers x 3 speeds, blocks of 4 drivers (45 blocks, 23 collective rounds), a checkpoint
  // after every round and 1 ms inside every write and flush (the test-only hooks).
  std::ofstream(dir_ / "t.toml") << "seed = 5\n[simulation]\nwarmup_s = 1.0\nduration_s = 10.0\n"
                                    "[population]\nn = 60\nadaptation = \"crossover\"\n"
                                    "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
                                    "values = [50.0, 90.0, 130.0]\n";
  const std::string common = "sweep -q " + path("t.toml") + " --block-drivers 4 --threads 1 --out ";
  ASSERT_EQ(run(common + path("serial.h5")).status, 0);
  const std::string out = path("k.h5");
  std::string target = path("timed.h5");
  const drivepop::test::Launch launch = [&](bool resume) {
    const pid_t pid = fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      ::freopen("/dev/null", "w", stdout);
      ::freopen("/dev/null", "w", stderr);
      const std::string cmd =
          "DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK=1 DRIVEPOP_TEST_IO_DELAY_US=1000 " + mpirun(2) +
          "-x DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK -x DRIVEPOP_TEST_IO_DELAY_US " +
          DRIVEPOP_TESTING_BINARY + " " + common + target + (resume ? " --resume" : "");
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::setpgid(pid, pid);
    return pid;
  };
  const auto gone = [&] {
    const auto t1 = std::chrono::steady_clock::now();
    while (process_with(out) && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(30))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_FALSE(process_with(out)) << "ranks of a killed sweep still run";
  };
  const auto t0 = std::chrono::steady_clock::now();
  int st = 0;
  ::waitpid(launch(false), &st, 0);
  const double T = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  expect_same_bits(target, path("serial.h5"));
  target = out;
  int in_finish = 0;
  const std::string part = drivepop::analysis::part_path(out);
  const drivepop::test::NextKill next = [&](const drivepop::test::TortureOutcome& o) {
    using drivepop::test::KillAt;
    const int k = o.kills;
    if (k == 0) return KillAt{0.0, drivepop::analysis::creating_path(out), 0};
    if (o.blocks < 0 && k < 6) return KillAt{0.0, part, 0};  // as the .part appears
    if (k < 14 && !o.all_done && o.blocks - o.blocks_done_last > 8)
      return KillAt{0.002 * (k % 3), "", 1 + (k % 3)};
    if (in_finish >= 2) return KillAt{};
    const double d = 0.005 * in_finish++;
    return o.all_done ? KillAt{d, drivepop::analysis::finishing_path(out), 0}
                      : KillAt{d, "", 0, true};
  };
  // The ranks first (they would finish blocks after mpirun is gone), then mpirun's group.
  const auto kill_session = [&](pid_t pid) {
    kill_all_with(out);
    ::kill(-pid, SIGKILL);
  };
  const auto t = drivepop::test::kill_torture(launch, out, next, gone, kill_session);
  std::printf("T %.2f s, kills %d: before any file %d, creating %d, running %d, finishing %d\n", T,
              t.kills, t.before_any_file, t.while_creating, t.while_running, t.while_finishing);
  ASSERT_EQ(t.last_status, 0);
  // Measured: 16 kills, 13 of them in the run (on a quiet machine and under load alike, since
  // each kill waits for the file's progress, not for the clock).
  EXPECT_GE(t.kills, 10);
  EXPECT_GE(t.while_running, 8);
  // Partial progress: some kill left blocks done, and none of those in the run left all done.
  EXPECT_GT(t.blocks_done_max, 0);
  EXPECT_GE(t.blocks, 0);
  expect_same_bits(out, path("serial.h5"));
}

namespace {

// The pids of the drivepop ranks (not mpirun) whose command line has `needle`.
std::vector<pid_t> ranks_with(const std::string& needle) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline", std::ios::binary);
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmd.rfind(DRIVEPOP_TESTING_BINARY + std::string(1, '\0'), 0) == 0 &&
        cmd.find(needle) != std::string::npos)
      out.push_back(std::stoi(name));
  }
  return out;
}

}  // namespace

// A stop while rank 0 finishes the file (the other ranks wait for it) is honoured within a
// second, as in a serial sweep: the .part is left whole with every block done and --resume
// finishes it. SIGTERM goes to every rank, as srun and a batch system's time limit send it; the
// moment follows the file (the finishing copy has appeared), not the clock.
TEST_F(SweepMpi, SigtermWhileFinishingIsHonouredWithinASecond) {
  // 40 drivers, one vehicle, blocks of 10: a short run; 0.1 s inside every write (the test-only
  // hook) makes the finish's writes into the copy last seconds.
  std::ofstream(dir_ / "f.toml") << "seed = 3\n[simulation]\nwarmup_s = 1.0\nduration_s = 4.0\n"
                                    "[population]\nn = 40\n";
  const std::string common =
      "sweep -q " + path("f.toml") + " --block-drivers 10 --threads 1 --out ";
  ASSERT_EQ(run(common + path("serial.h5")).status, 0);
  const std::string out = path("f.h5"), err = path("f.err");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setpgid(0, 0);
    ::freopen(err.c_str(), "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    const std::string cmd = "DRIVEPOP_TEST_IO_DELAY_US=100000 " + mpirun(2) +
                            "-x DRIVEPOP_TEST_IO_DELAY_US " + DRIVEPOP_TESTING_BINARY + " " +
                            common + out;
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const std::string finishing = drivepop::analysis::finishing_path(out);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  int st = 0;
  bool ended = false;
  while (!fs::exists(finishing) && !ended && std::chrono::steady_clock::now() < give_up) {
    ended = ::waitpid(pid, &st, WNOHANG) == pid;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  const std::vector<pid_t> ranks = ranks_with(out);
  if (ended || ranks.size() != 2) {
    kill_all_with(out);
    ::kill(-pid, SIGKILL);
    if (!ended) ::waitpid(pid, &st, 0);
    FAIL() << "the finish was not reached with 2 ranks running (" << ranks.size()
           << " ranks, status " << st << ")";
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (const pid_t r : ranks) ::kill(r, SIGTERM);
  // The ranks' own exit (mpirun's teardown after them is OpenMPI's, not the sweep's).
  while (!ranks_with(out).empty() &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ::waitpid(pid, &st, 0);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_LT(seconds, 1.0) << "the ranks took " << seconds << " s to stop: " << text;
  ASSERT_TRUE(WIFEXITED(st)) << "mpirun ended by signal " << WTERMSIG(st) << ": " << text;
  EXPECT_EQ(WEXITSTATUS(st), 143) << text;  // rank 0's status, passed on by mpirun
  EXPECT_NE(text.find("--resume continues it"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out));
  ASSERT_TRUE(fs::exists(drivepop::analysis::part_path(out)));
  {  // every block done: only the finish is left
    const auto f = drivepop::analysis::h5::File::open(drivepop::analysis::part_path(out));
    const auto marks = drivepop::analysis::Checkpoint::open(f).read_done();
    EXPECT_EQ(std::count(marks.begin(), marks.end(), std::uint8_t{1}),
              static_cast<std::ptrdiff_t>(marks.size()));
  }
  const Result r = run_mpi(2, common + out + " --resume");
  ASSERT_EQ(r.status, 0) << r.out;
  expect_same_bits(out, path("serial.h5"));
}
