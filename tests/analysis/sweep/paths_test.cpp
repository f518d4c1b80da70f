// The sweep on every instruction-set path of the batched kernel (one arithmetic,
// docs/performance.md): the default study, cut to 40 drivers of 60 s, gives the same bits in
// every dataset of /runs, /summary, /checkpoint and /adaptation on the generic, AVX2 and AVX-512
// paths, with double and float state, on one thread and on two; a sweep started on one path and
// resumed on another equals the uninterrupted one; the file records the process's path.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <unistd.h>

#include "../../app/same_bits.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"
#include "drivepop/engine/stepper.hpp"

namespace fs = std::filesystem;
using namespace drivepop;

namespace {

std::string temp_path(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_paths_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p.string();
}

analysis::Config cut_default_study(engine::Precision precision) {
  analysis::Config c = analysis::study::default_config();
  c.population.n = 40;
  c.simulation.duration_s = 60.0;
  c.simulation.precision = precision;
  return c;
}

std::vector<engine::KernelPath> paths() {
  std::vector<engine::KernelPath> p{engine::KernelPath::kGeneric};
  if (engine::BatchedKernel::avx2_available()) p.push_back(engine::KernelPath::kAvx2);
  if (engine::BatchedKernel::avx512_available()) p.push_back(engine::KernelPath::kAvx512);
  return p;
}

analysis::SweepReport sweep_on(const analysis::Config& cfg,
                               const std::vector<engine::Driver>& drivers,
                               const engine::Kernel& kernel, int threads, const std::string& out) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                         static_cast<std::size_t>(threads));
  analysis::SweepOptions o;
  o.kernel = &kernel;
  o.block_drivers = 10;
  return analysis::run_sweep(cfg, drivers, out, o);
}

}  // namespace

TEST(SweepPaths, DefaultStudyHasTheSameBitsOnEveryPathAndThreadCount) {
  const std::vector<engine::KernelPath> ps = paths();
  if (ps.size() < 2) GTEST_SKIP() << "only the generic path on this CPU";
  for (engine::Precision prec : {engine::Precision::kFloat, engine::Precision::kDouble}) {
    SCOPED_TRACE(engine::to_string(prec));
    const analysis::Config cfg = cut_default_study(prec);
    const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
    const std::string ref = temp_path("generic_1.h5");
    const analysis::SweepReport r =
        sweep_on(cfg, drivers, engine::BatchedKernel(engine::KernelPath::kGeneric), 1, ref);
    ASSERT_TRUE(r.complete);
    ASSERT_EQ(r.variants, 25u);
    // Not a trivial study: some runs diverge, some do not.
    std::size_t diverged = 0;
    for (const auto& s : r.summaries) diverged += s.diverged;
    EXPECT_GT(diverged, 0u);
    EXPECT_LT(diverged, r.runs_total);
    for (engine::KernelPath path : ps)
      for (int threads : {1, 2}) {
        const engine::BatchedKernel k(path);
        SCOPED_TRACE(std::string(k.name()) + ", threads " + std::to_string(threads));
        const std::string out = temp_path(std::string(engine::to_string(path)) + ".h5");
        ASSERT_TRUE(sweep_on(cfg, drivers, k, threads, out).complete);
        test::expect_same_bits(ref, out);
        fs::remove(out);
      }
    fs::remove(ref);
  }
}

// Under one arithmetic a resume on another path cannot differ, so it is allowed: started on the
// generic path, stopped after three blocks, resumed on the widest, it equals the uninterrupted
// generic sweep bit for bit. The file's simd_path is the path of the process that created it.
TEST(SweepPaths, ResumeOnAnotherPathEqualsTheUninterruptedSweep) {
  const std::vector<engine::KernelPath> ps = paths();
  const analysis::Config cfg = cut_default_study(engine::Precision::kFloat);
  const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
  const engine::BatchedKernel generic(engine::KernelPath::kGeneric), widest(ps.back());
  const std::string ref = temp_path("uninterrupted.h5"), p = temp_path("resumed.h5");
  ASSERT_TRUE(sweep_on(cfg, drivers, generic, 2, ref).complete);
  analysis::SweepOptions o;
  o.kernel = &generic;
  o.block_drivers = 10;
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 3; };
  ASSERT_FALSE(analysis::run_sweep(cfg, drivers, p, o).complete);
  o.kernel = &widest;
  o.resume = true;
  o.cancelled = nullptr;
  const analysis::SweepReport rep = analysis::run_sweep(cfg, drivers, p, o);
  ASSERT_TRUE(rep.complete);
  EXPECT_GT(rep.runs_resumed, 0u);
  EXPECT_LT(rep.runs_resumed, rep.runs_total);
  test::expect_same_bits(ref, p);
  const analysis::ResultsReader rd(p);
  EXPECT_EQ(rd.file().root().string_attribute("simd_path"),
            engine::to_string(engine::default_kernel_path()));
  fs::remove_all(fs::path(p).parent_path());
}
