// Closed-loop driver-steps per second of the reference (scalar) kernel.
#include <benchmark/benchmark.h>

#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

static void BM_SimulateRun(benchmark::State& state) {
  Driver d{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};  // Table 4, subject 1
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 90.0;
  const ClosedLoop loop(thesis_vehicle(), d, Environment{}, so);
  std::uint64_t rep = 0;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_run(loop, RunKey{1, 0, 0, rep++}));
  state.SetItemsProcessed(state.iterations() * steps_per_run(so));
}
BENCHMARK(BM_SimulateRun)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
