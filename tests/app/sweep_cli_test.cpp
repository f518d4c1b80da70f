// `drivepop sweep`: a sweep's cells equal `drivepop simulate` of the same drivers and variant,
// --threads does not change a bit, Ctrl-C leaves a valid OUT.part marked incomplete with exit
// 130, a sweep SIGKILLed at several points and resumed equals an uninterrupted one, a resume of
// another sweep and a replacement of a complete file without --force are refused, the
// file's /stability is `drivepop stability`'s bit for bit (resumed too) and labelled,
// and bad sweep configurations are refused by key name with one line and no file.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

#include "part_progress.hpp"
#include "run_binary.hpp"
#include "same_bits.hpp"
#include "stability_bits.hpp"

namespace fs = std::filesystem;
using drivepop::analysis::ResultsReader;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

const char* kDrivers =
    "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n"
    "0.54,1.13,0.59,0.28,0.5,0.0552,0.1847\n"
    "0.56,1.30,0,0,0.5,0.0834,0.2990\n"
    "0.83,2.01,0.17,0.73,0.5,0.2855,0.2579\n";

class SweepCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_sweep_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "drivers.csv") << kDrivers;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::string path(const std::string& name) { return (dir_ / name).string(); }
  void expect_refused(const std::string& toml, const std::string& needle) {
    const std::string cfg = file("bad.toml", toml);
    const Result r = run("sweep -q " + cfg + " --out " + path("out.h5"));
    EXPECT_EQ(r.status, 1) << toml;
    EXPECT_NE(r.out.find(needle), std::string::npos) << "output: " << r.out;
    EXPECT_NE(r.out.find("bad.toml"), std::string::npos) << "output: " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "output: " << r.out;
    EXPECT_FALSE(fs::exists(path("out.h5")));
  }
  fs::path dir_;
};

const char* kShort =
    "seed = 5\n[simulation]\nwarmup_s = 5.0\nduration_s = 20.0\nreplicates = 2\n"
    "[population]\nsource = \"file\"\nfile = \"drivers.csv\"\n";

}  // namespace

TEST_F(SweepCli, OneVariantSweepEqualsSimulate) {
  // Without axes the sweep has one variant (index 0), the configuration itself: every cell must
  // be the bits `drivepop simulate` writes for the same drivers and configuration.
  const std::string cfg = file("c.toml", kShort);
  Result r = run("sweep -q " + cfg + " --out " + path("sweep.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = run("simulate --drivers " + path("drivers.csv") + " --config " + cfg + " --out " +
          path("sim.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto a = ResultsReader(path("sweep.h5")).runs();
  const auto b = ResultsReader(path("sim.h5")).runs();
  ASSERT_EQ(a.measures.size(), 6u);
  ASSERT_EQ(b.measures.size(), a.measures.size());
  for (std::size_t i = 0; i < a.measures.size(); ++i)
    EXPECT_TRUE(drivepop::engine::bitwise_equal(a.measures[i], b.measures[i])) << "cell " << i;
}

TEST_F(SweepCli, ThreadCountDoesNotChangeTheResults) {
  const std::string cfg = file("c.toml", std::string(kShort) +
                                             "[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
                                             "start = 0.0005\nstop = 0.003\ncount = 4\n");
  ASSERT_EQ(run("sweep -q " + cfg + " --threads 1 --out " + path("t1.h5")).status, 0);
  const Result r = run("sweep -q " + cfg + " --threads 2 --block-drivers 1 --out " + path("t2.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("stable % [95% CI]"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("Stable fraction"), std::string::npos) << r.out;  // a grid needs 2 axes
  ASSERT_EQ(ResultsReader(path("t1.h5")).runs().variants, 4u);
  // Another block size is another block plan: /checkpoint's shape differs, nothing else may.
  drivepop::test::expect_same_bits(path("t1.h5"), path("t2.h5"), {"runs", "summary", "adaptation"});
}

TEST_F(SweepCli, InterruptLeavesAValidIncompletePartFileAndExits130) {
  // 10000 drivers x 8 variants of 300 s (2.4e9 steps in 800 blocks; over 10 s on two cores),
  // two threads, a checkpoint after every block (the test-only hook): SIGINT once the file
  // marks 4 blocks done, so finished and unfinished blocks are both in it on any machine.
  file("c.toml",
       "[population]\nn = 10000\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
       "start = 40.0\nstop = 120.0\ncount = 8\n");
  const std::string out = path("int.h5"), part = out + ".part";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::setenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK", "1", 1);
    ::execl(DRIVEPOP_TESTING_BINARY, DRIVEPOP_TESTING_BINARY, "sweep", path("c.toml").c_str(),
            "--out", out.c_str(), "--block-drivers", "10", "--threads", "2",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int early = 0;
  if (drivepop::test::wait_for_blocks(pid, part, 4, &early, true) < 4) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the sweep ended (status " << early << ") before 4 blocks were marked done";
  }
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_FALSE(fs::exists(out));  // nothing complete-looking under the output name
  const ResultsReader rd(part);
  EXPECT_FALSE(rd.info().complete);
  EXPECT_FALSE(rd.has_summary());
  const auto runs = rd.runs();
  EXPECT_EQ(runs.variants, 8u);
  EXPECT_EQ(runs.drivers, 10000u);
  // Written cells are finished runs; unwritten ones keep the fill value samples = -1.
  EXPECT_GT(runs.measures.front().samples, 0);
  EXPECT_EQ(runs.measures.back().samples, -1);
}

namespace {

pid_t spawn_sweep(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    std::vector<char*> argv = {const_cast<char*>(DRIVEPOP_TESTING_BINARY),
                               const_cast<char*>("sweep")};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(DRIVEPOP_TESTING_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

// Once the sweep has marked `more` blocks done beyond those done when its .part was first seen,
// sends sig; returns the wait status, and in *done the blocks done at the signal (-1: the sweep
// ended first, or did not get there within the limit, and is killed).
int interrupt(pid_t pid, const std::string& part, int more, int sig, int* done) {
  int status = 0;
  *done = drivepop::test::wait_for_blocks(pid, part, more, &status);
  if (*done < 0) {
    if (status == -1) ::kill(pid, SIGKILL), ::waitpid(pid, &status, 0);
    return status;
  }
  ::kill(pid, sig);
  ::waitpid(pid, &status, 0);
  return status;
}

// The blocks marked done in a .part that no process writes.
int blocks_done(const std::string& part) {
  const auto f = drivepop::analysis::h5::File::open(part);
  const auto marks = drivepop::analysis::Checkpoint::open(f).read_done();
  return static_cast<int>(std::count(marks.begin(), marks.end(), std::uint8_t{1}));
}

}  // namespace

TEST_F(SweepCli, SweepKilledAtSeveralPointsAndResumedEqualsTheUninterruptedOne) {
  // 300 drivers x 6 variants x 3000 s (5.4e8 steps) in 180 blocks of 10 drivers, two threads, a
  // checkpoint after every block (the test-only hook): three sessions stopped by what the file
  // shows done, not by the clock, so each leaves partial progress on a fast machine and a slow
  // one alike.
  const std::string cfg =
      file("k.toml",
           "seed = 3\n[simulation]\nwarmup_s = 5.0\nduration_s = 2995.0\n[population]\nn = 300\n"
           "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nstart = 40.0\nstop = 120.0\n"
           "count = 6\n");
  const std::string ref = path("ref.h5"), out = path("k.h5"), part = out + ".part";
  ASSERT_EQ(run("sweep -q --stability " + cfg + " --out " + ref).status, 0);
  const std::vector<std::string> args = {
      cfg, "-q", "--stability", "--out", out, "--block-drivers", "10", "--threads", "2"};
  std::vector<std::string> resume = args;
  resume.push_back("--resume");
  ::setenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK", "1", 1);  // inherited by the sessions below
  // SIGKILL after 5 blocks, SIGKILL 40 blocks later, SIGTERM (clean stop, exit 143) 40 later.
  int at = 0;
  int st = interrupt(spawn_sweep(args), part, 5, SIGKILL, &at);
  ASSERT_TRUE(at >= 0 && WIFSIGNALED(st)) << "the first session ended before its kill";
  const int first = blocks_done(part);
  EXPECT_GE(first, 5);
  EXPECT_LT(first, 180);
  // A different seed or a fresh start are refused with one line; the .part stays.
  // README "Exit status": an --out that cannot be used with these flags is a bad command line.
  Result r = run("sweep -q " + cfg + " --out " + out + " --seed 4 --resume");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("seed: the file has 3, this sweep 4"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  r = run("sweep -q " + cfg + " --out " + out);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--resume continues it"), std::string::npos) << r.out;
  st = interrupt(spawn_sweep(resume), part, 40, SIGKILL, &at);
  ASSERT_TRUE(at >= 0 && WIFSIGNALED(st)) << "the second session ended before its kill";
  const int second = blocks_done(part);
  EXPECT_GE(second, first + 40);
  EXPECT_LT(second, 180);
  st = interrupt(spawn_sweep(resume), part, 40, SIGTERM, &at);
  ASSERT_TRUE(at >= 0 && WIFEXITED(st)) << "the third session was not stopped by its SIGTERM";
  EXPECT_EQ(WEXITSTATUS(st), 143);
  EXPECT_FALSE(fs::exists(out));
  const int third = blocks_done(part);
  EXPECT_GE(third, second + 40);
  EXPECT_LT(third, 180);
  ::unsetenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK");
  r = run("sweep -q --stability " + cfg + " --out " + out + " --resume");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_FALSE(fs::exists(part));
  // The reference ran with the default block size: its /checkpoint has another shape.
  drivepop::test::expect_same_bits(out, ref, {"runs", "summary", "adaptation"});
  drivepop::test::expect_same_stability(out, ref);  // computed at the finish of the resume
  // A complete file is not replaced without --force.
  r = run("sweep -q " + cfg + " --out " + out);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--force replaces it"), std::string::npos) << r.out;
}

TEST_F(SweepCli, SweepFileStabilityIsTheStabilityCommandsBitForBit) {
  // Two axes, drivers adapted to each variant (crossover): /stability of the sweep file must be
  // the bits `drivepop stability` writes for the same configuration, seed and drivers, whatever
  // the sweep's threads and blocks; its datasets carry the group's own scales.
  const std::string cfg =
      file("s.toml",
           "seed = 9\n[simulation]\nwarmup_s = 1.0\nduration_s = 5.0\n[population]\nn = 60\n"
           "adaptation = \"crossover\"\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
           "values = [50.0, 110.0]\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
           "values = [0.0006, 0.0012, 0.0024]\n");
  Result r =
      run("sweep -q " + cfg + " --stability --threads 2 --block-drivers 7 --out " + path("sw.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("/stability of 360 pairs"), std::string::npos) << r.out;
  r = run("stability " + cfg + " --threads 1 --out " + path("st.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  drivepop::test::expect_same_stability(path("sw.h5"), path("st.h5"));
  r = run("sweep -q " + cfg + " --out " + path("none.h5"));  // without --stability
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out.find("/stability"), std::string::npos) << r.out;
  EXPECT_FALSE(drivepop::analysis::h5::File::open(path("none.h5")).root().exists("stability"));
  namespace h5 = drivepop::analysis::h5;
  const h5::File f = h5::File::open(path("sw.h5"));
  EXPECT_EQ(f.root().attribute<std::int64_t>("complete"), 1);
  const h5::Group st = f.root().open_group("stability");
  const h5::Dataset gm = st.open_dataset("gain_margin_db");
  EXPECT_EQ(gm.dims(), (std::vector<hsize_t>{6, 60}));
  EXPECT_TRUE(gm.is_attached(st.open_dataset("variant"), 0));
  EXPECT_TRUE(gm.is_attached(st.open_dataset("driver"), 1));
  EXPECT_EQ(gm.units(), "dB");
  // The drivers are adapted: on the carson vehicle speed and gain_scale only scale the loop,
  // and the crossover rule undoes that scale (docs/guide/sweeps.md), so every variant has the
  // reference loop's margins and cycles (unadapted, the margins would move by 20 log10 4 dB).
  for (const char* name : {"gain_margin_db", "phase_margin_deg", "limit_cycle_amplitude_ft"}) {
    const auto x = st.read<double>(name).data;
    for (std::size_t i = 60; i < x.size(); ++i)
      if (std::isfinite(x[i % 60])) {
        EXPECT_NEAR(x[i], x[i % 60], 1e-9 * std::abs(x[i % 60])) << name;
      }
  }
  const auto lmr_runs = f.root().read<double>("runs/lin_max_real").data;  // (V, N, 1)
  const auto lmr = st.read<double>("lin_max_real").data;
  ASSERT_EQ(lmr_runs.size(), lmr.size());
  for (std::size_t i = 0; i < lmr.size(); ++i) EXPECT_EQ(lmr[i], lmr_runs[i]) << "pair " << i;
}

TEST_F(SweepCli, BadSweepConfigurationsAreRefusedByKeyName) {
  expect_refused("[[sweep.axis]]\nparameter = \"vehicle.speed_fps\"\nvalues = [1.0]\n",
                 "sweep.axis.parameter = \"vehicle.speed_fps\" violates: a numeric configuration "
                 "key or course.kind");
  expect_refused("[[sweep.axis]]\nparameter = \"vehicle.mass_kg\"\nvalues = [900.0]\n",
                 "sweep.axis 'vehicle.mass_kg' violates: not a parameter of vehicle.model");
  expect_refused("[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\nvalues = []\n",
                 "sweep.axis.values = (array) violates non-empty array");
  expect_refused(
      "[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\nstart = 1.0\n"
      "values = [1.0]\n",
      "give either 'values' or start/stop/count");
  expect_refused("[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nvalues = [80.0, 0.0]\n",
                 "sweep variant 1 (vehicle.speed_ft_per_s = 0)");
  expect_refused("[population]\nadaptation = \"learn\"\n", "population.adaptation = \"learn\"");
  expect_refused(
      "[sweep]\ncombine = \"zip\"\n[[sweep.axis]]\nparameter = \"vehicle.k1\"\n"
      "values = [1.0, 2.0]\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
      "values = [0.001]\n",
      "zipped axes need equal lengths");
}
