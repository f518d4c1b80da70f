// DRIVEPOP_SIMD_PATH: it forces the batched kernel's path for any command, is refused with one
// line naming the variable, its value and the rule (bad input, status 1) before any work, and
// the path is the results file's `simd_path`; the default study swept on the generic path and
// on the widest one gives the same bits (one arithmetic); `drivepop bench --path` runs each.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/stepper.hpp"

#include "run_binary.hpp"
#include "same_bits.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

class SimdPathCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_simd_path_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    unsetenv("DRIVEPOP_SIMD_PATH");
    fs::remove_all(dir_);
  }
  // Runs drivepop with DRIVEPOP_SIMD_PATH = value (the child inherits this process's environment).
  static Result run_with(const char* value, const std::string& args) {
    setenv("DRIVEPOP_SIMD_PATH", value, 1);
    Result r = run(args);
    unsetenv("DRIVEPOP_SIMD_PATH");
    return r;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

const char* widest() {
  return drivepop::engine::to_string(drivepop::engine::BatchedKernel::best_path());
}

}  // namespace

TEST_F(SimdPathCli, UnknownOrUnavailablePathIsRefusedWithOneLineBeforeAnyWork) {
  for (const char* bad : {"sse2", "AVX512", "native"}) {
    const Result r = run_with(bad, "sweep -q --n 5 --duration 5 --out " + path("x.h5"));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("drivepop: error: DRIVEPOP_SIMD_PATH = \"" + std::string(bad) +
                         "\" violates: one of generic, avx2, avx512"),
              std::string::npos)
        << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_FALSE(fs::exists(path("x.h5")));
    EXPECT_FALSE(fs::exists(path("x.h5.part")));
  }
  if (!drivepop::engine::BatchedKernel::avx512_available()) {
    const Result r = run_with("avx512", "bench --runs 4 --duration 1");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("DRIVEPOP_SIMD_PATH = \"avx512\" violates: a path this build and CPU"),
              std::string::npos)
        << r.out;
  }
}

TEST_F(SimdPathCli, DefaultStudyHasTheSameBitsOnTheGenericAndTheWidestPath) {
  const std::string args = " sweep -q --n 30 --duration 30 --threads 2 --out ";
  const Result g = run_with("generic", args + path("generic.h5"));
  ASSERT_EQ(g.status, 0) << g.out;
  const Result w = run_with(widest(), args + path("widest.h5"));
  ASSERT_EQ(w.status, 0) << w.out;
  const Result a = run_with("", args + path("auto.h5"));  // empty: the widest
  ASSERT_EQ(a.status, 0) << a.out;
  drivepop::test::expect_same_bits(path("generic.h5"), path("widest.h5"));
  drivepop::test::expect_same_bits(path("generic.h5"), path("auto.h5"));
  const auto simd_path = [&](const std::string& f) {
    return drivepop::analysis::ResultsReader(path(f)).file().root().string_attribute("simd_path");
  };
  EXPECT_EQ(simd_path("generic.h5"), "generic");
  EXPECT_EQ(simd_path("widest.h5"), widest());
  EXPECT_EQ(simd_path("auto.h5"), widest());
}

TEST_F(SimdPathCli, BenchRunsEveryPathItIsGiven) {
  std::vector<drivepop::engine::KernelPath> ps = {drivepop::engine::KernelPath::kGeneric};
  if (drivepop::engine::BatchedKernel::avx2_available())
    ps.push_back(drivepop::engine::KernelPath::kAvx2);
  if (drivepop::engine::BatchedKernel::avx512_available())
    ps.push_back(drivepop::engine::KernelPath::kAvx512);
  for (auto p : ps) {
    const std::string name = drivepop::engine::to_string(p);
    const Result r = run("bench --runs 16 --duration 2 --path " + name);
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("batched-" + name + " kernel"), std::string::npos) << r.out;
    // --path wins over the variable; --path auto takes it.
    const Result v = run_with(name.c_str(), "bench --runs 16 --duration 2");
    EXPECT_NE(v.out.find("batched-" + name + " kernel"), std::string::npos) << v.out;
  }
  const Result forced =
      run_with("generic", "bench --runs 16 --duration 2 --path " + std::string(widest()));
  EXPECT_NE(forced.out.find(std::string("batched-") + widest() + " kernel"), std::string::npos)
      << forced.out;
}
