// Closed-loop driver-steps per second of the scalar reference kernel and the batched kernel
// (both instruction-set paths, double and float state), and (driver, variant) pairs per second of
// linear stability.
#include <benchmark/benchmark.h>

#include <vector>

#include <tbb/global_control.h>

#include "drivepop/engine/describing_function.hpp"
#include "drivepop/engine/margins.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

namespace {

const Driver kSubject1{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};  // Table 4, subject 1

SimulationOptions short_run() {
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 90.0;
  return so;
}

}  // namespace

// One run of the scalar kernel (10,000 steps), one thread.
static void BM_ScalarRun(benchmark::State& state) {
  const SimulationOptions so = short_run();
  const ClosedLoop loop(thesis_vehicle(), kSubject1, Environment{}, so);
  std::uint64_t rep = 0;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_run(loop, RunKey{1, 0, 0, rep++}));
  state.SetItemsProcessed(state.iterations() * steps_per_run(so));
}
BENCHMARK(BM_ScalarRun)->Unit(benchmark::kMillisecond);

// A batch of runs through a kernel on one thread: arg 0 = runs, arg 1 = steps per run
// (1: the step kernel's set-up cost dominates; 10,000: a whole run).
template <class K>
static void BM_KernelBatch(benchmark::State& state, K make,
                           Precision precision = Precision::kDouble, Environment env = {}) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
  const auto kernel = make();
  SimulationOptions so;
  so.precision = precision;
  so.warmup_s = 0.0;
  so.duration_s = static_cast<double>(state.range(1)) * so.dt_s;
  const std::size_t runs = static_cast<std::size_t>(state.range(0));
  std::vector<Driver> drivers(runs, kSubject1);
  std::vector<RunKey> keys(runs);
  for (std::size_t i = 0; i < runs; ++i) keys[i] = {1, 0, i, 0};
  std::vector<RunMeasures> out(runs);
  const Vehicle v = thesis_vehicle();
  for (auto _ : state) {
    kernel.run({v, env, so, drivers, keys}, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(runs) * steps_per_run(so));
}
BENCHMARK_CAPTURE(BM_KernelBatch, scalar, [] { return ScalarKernel(); })
    ->Args({16, 10000})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_KernelBatch, batched_generic,
                  [] { return BatchedKernel(KernelPath::kGeneric); })
    ->Args({16, 10000})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_KernelBatch, batched_auto, [] { return BatchedKernel(); })
    ->Args({16, 10000})
    ->Args({64, 100})
    ->Unit(benchmark::kMillisecond);
// Float state (simulation.precision = "float"): 16 AVX-512 / 8 AVX2 / 4 SSE2 lanes.
BENCHMARK_CAPTURE(
    BM_KernelBatch, batched_generic_float, [] { return BatchedKernel(KernelPath::kGeneric); },
    Precision::kFloat)
    ->Args({16, 10000})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(
    BM_KernelBatch, batched_auto_float, [] { return BatchedKernel(); }, Precision::kFloat)
    ->Args({16, 10000})
    ->Args({64, 100})
    ->Unit(benchmark::kMillisecond);
// Another gust (docs/science/model.md "Other noise gusts"): a band-pass spectrum (two gust states:
// the general step) and a first-order side slip (the thesis structure does not fit: TLC's lateral
// velocity reads the gust state).
static Environment gust_env(GustSpectrum s, GustEntry e) {
  Environment env;
  env.gust.spectrum = s;
  env.gust.entry = e;
  env.gust.ms = 0.04;
  env.gust.corner_rad_per_s = 1.0;
  return env;
}
BENCHMARK_CAPTURE(
    BM_KernelBatch, batched_auto_band_pass, [] { return BatchedKernel(); }, Precision::kDouble,
    gust_env(GustSpectrum::kBandPass, GustEntry::kSteering))
    ->Args({16, 10000})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(
    BM_KernelBatch, batched_auto_side_slip, [] { return BatchedKernel(); }, Precision::kDouble,
    gust_env(GustSpectrum::kFirstOrder, GustEntry::kSideSlip))
    ->Args({16, 10000})
    ->Unit(benchmark::kMillisecond);

// Linear stability of one (driver, variant) pair, as the sweep computes it per pair.
static void BM_LinearStability(benchmark::State& state) {
  const Vehicle v = thesis_vehicle();
  Driver d = kSubject1;
  for (auto _ : state) {
    d.k_y += 1e-9;
    benchmark::DoNotOptimize(linear_stability(v, d));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LinearStability);

// Margins of one pair on a variant's shared frequency response (drivepop stability, per pair).
static void BM_LoopMargins(benchmark::State& state) {
  const LoopResponse r(thesis_vehicle());
  Driver d = kSubject1;
  for (auto _ : state) {
    d.k_y += 1e-9;
    benchmark::DoNotOptimize(loop_margins(r, d.k_y, d.k_psi, d.tau, true));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LoopMargins)->Unit(benchmark::kMicrosecond);

// The limit-cycle search of one threshold driver (Table 4's model 1: one stable cycle).
static void BM_LimitCycles(benchmark::State& state) {
  const LoopResponse r(thesis_vehicle());
  Driver d;
  d.k_y = 0.54;
  d.k_psi = 1.13;
  d.y0 = 0.59;
  d.psi0 = 0.28;
  d.tau = 0.5;
  for (auto _ : state) {
    d.k_y += 1e-9;
    benchmark::DoNotOptimize(predict_limit_cycles(r, d));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LimitCycles)->Unit(benchmark::kMicrosecond);

// The multi-harmonic refinement (harmonics 1, 3, 5) of that cycle: Table 4's model 1 (arg 0,
// direct continuation) and model 7 (arg 1, the 1-3 stage needs the homotopy).
static void BM_RefineLimitCycle(benchmark::State& state) {
  const LoopResponse r(thesis_vehicle());
  Driver d;
  d.tau = 0.5;
  if (state.range(0) == 0) {
    d.k_y = 0.54, d.k_psi = 1.13, d.y0 = 0.59, d.psi0 = 0.28;
  } else {
    d.k_y = 0.63, d.k_psi = 1.29, d.y0 = 0.71, d.psi0 = 0.35;
  }
  const LimitCycle start = predict_limit_cycles(r, d).at(0);
  for (auto _ : state) benchmark::DoNotOptimize(refine_limit_cycle(r, d, start));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RefineLimitCycle)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
