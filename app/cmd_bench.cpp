// drivepop bench: closed-loop driver-steps per second of the engine (all threads).
#include <chrono>
#include <cstdio>
#include <vector>

#include <tbb/parallel_for.h>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::app {

void add_bench(CLI::App& root) {
  auto* sub = root.add_subcommand(
      "bench",
      "Throughput of the closed-loop engine in driver-steps/s (Table 4 drivers, "
      "thesis vehicle, noise gust)");
  struct Opts {
    int runs = 400;
    double duration_s = 310.0;
    int threads = 0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("--runs", o->runs, "Runs (drivers x replicates)")->check(positive());
  sub->add_option("--duration", o->duration_s, "Simulated seconds per run (10 s of it warm-up)")
      ->check(positive());
  sub->add_option("--threads", o->threads, "Worker threads (0: all cores)")->check(non_negative());
  sub->callback([o] {
    const auto gc = thread_limit(o->threads);
    const auto drivers = population::carson1975_phase2_drivers();
    engine::SimulationOptions so;
    so.warmup_s = 10.0;
    so.duration_s = o->duration_s - so.warmup_s;
    if (so.duration_s <= 0) so.duration_s = o->duration_s, so.warmup_s = 0.0;
    std::vector<engine::ClosedLoop> loops;
    for (const auto& d : drivers)
      loops.emplace_back(engine::thesis_vehicle(), d, engine::Environment{}, so);
    // All (driver, replicate) runs in one parallel loop, as a sweep would run them.
    const std::size_t runs = static_cast<std::size_t>(o->runs);
    std::vector<engine::RunMeasures> out(runs);
    const auto t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(std::size_t{0}, runs, [&](std::size_t j) {
      const std::size_t d = j % loops.size();
      out[j] = engine::simulate_run(loops[d], engine::RunKey{1, 0, d, j / loops.size()});
    });
    const std::int64_t steps = static_cast<std::int64_t>(runs) * engine::steps_per_run(so);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // A diverged run stops early: its steps were not all taken, so the rate would be inflated.
    std::size_t diverged = 0;
    for (const auto& m : out) diverged += m.diverged ? 1 : 0;
    std::printf(
        "drivepop bench: %lld driver-steps in %.3f s = %.3e driver-steps/s (scalar kernel, %s "
        "threads; %zu of %zu runs diverged%s)\n",
        static_cast<long long>(steps), s, static_cast<double>(steps) / s,
        o->threads > 0 ? std::to_string(o->threads).c_str() : "all", diverged, runs,
        diverged ? ": the rate is overstated" : "");
  });
}

}  // namespace drivepop::app
