// drivepop bench: closed-loop driver-steps per second of the engine (all threads).
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/config/config.hpp"
#include "drivepop/engine/course.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::app {

namespace {

struct BenchOptions {
  int runs = 400;
  double duration_s = 310.0;
  int threads = 0;
  std::string kernel = "batched";
  std::string path = "auto";
  std::string precision = engine::to_string(analysis::study_simulation_defaults().precision);
  std::string course = "straight";
};

// --course: the road from the window's start on (the warm-up is straight), fixed parameters:
// straight (no course: today's loop), constant_radius (a 5000 ft radius to the left over
// 25000 ft, past a 300 s window at 80.67 ft/s), clothoid_curve (200 ft lead-in, 400 ft entry
// clothoid, 3000 ft radius to the left over 1500 ft, 400 ft exit, 200 ft run-out), iso3888_1
// (the double lane change, 6 ft vehicle width, 3.5 m offset to the left).
std::shared_ptr<const engine::Course> bench_course(const std::string& kind) {
  if (kind == "constant_radius")
    return std::make_shared<const engine::Course>(
        engine::constant_radius_course(0.0, 5000.0, 25000.0, 0.0));
  if (kind == "clothoid_curve")
    return std::make_shared<const engine::Course>(
        engine::clothoid_curve_course(200.0, 400.0, 3000.0, 1500.0, 400.0, 200.0));
  if (kind == "iso3888_1")
    return std::make_shared<const engine::Course>(engine::iso3888_1_course());
  return nullptr;
}

// The runs' options: the chosen precision, 10 s of the duration as warm-up.
engine::SimulationOptions bench_simulation(const BenchOptions& o) {
  engine::SimulationOptions so;
  so.precision = engine::parse_precision(o.precision);
  if (o.kernel == "scalar" && so.precision != engine::Precision::kDouble)
    throw std::invalid_argument("--precision = \"" + o.precision +
                                "\" violates: the scalar kernel runs double state only");
  so.warmup_s = 10.0;
  so.duration_s = o.duration_s - so.warmup_s;
  if (so.duration_s <= 0) so.duration_s = o.duration_s, so.warmup_s = 0.0;
  return so;
}

// All (driver, replicate) runs in one batch, as the sweep hands them to its kernel: Table 4's
// drivers cycled, after the size pre-flight.
struct BenchBatch {
  std::vector<engine::Driver> drivers;
  std::vector<engine::RunKey> keys;
};

BenchBatch bench_batch(std::size_t runs) {
  check_size("--runs = " + std::to_string(runs),
             static_cast<double>(runs) *
                 static_cast<double>(sizeof(engine::Driver) + sizeof(engine::RunKey) +
                                     sizeof(engine::RunMeasures)),
             0.0, "");
  const auto drivers = population::carson1975_phase2_drivers();
  BenchBatch b{std::vector<engine::Driver>(runs), std::vector<engine::RunKey>(runs)};
  for (std::size_t j = 0; j < runs; ++j) {
    b.drivers[j] = drivers[j % drivers.size()];
    b.keys[j] = engine::RunKey{1, 0, j % drivers.size(), j / drivers.size()};
  }
  return b;
}

// --path: auto is DRIVEPOP_SIMD_PATH's path if it is set, else the widest this CPU has.
engine::KernelPath bench_path(const std::string& path) {
  for (engine::KernelPath p :
       {engine::KernelPath::kGeneric, engine::KernelPath::kAvx2, engine::KernelPath::kAvx512})
    if (path == engine::to_string(p)) {
      if (!engine::BatchedKernel::available(p))
        throw std::invalid_argument("--path = \"" + path +
                                    "\" violates: a path this build and CPU support (the widest "
                                    "here: " +
                                    engine::to_string(engine::BatchedKernel::best_path()) + ")");
      return p;
    }
  return engine::kernel_path_from_environment();
}

void run_bench(BenchOptions& o, bool precision_given) {
  if (o.kernel == "scalar" && !precision_given) o.precision = "double";
  const auto gc = thread_limit(o.threads);
  const engine::SimulationOptions so = bench_simulation(o);
  const std::size_t runs = static_cast<std::size_t>(o.runs);
  const BenchBatch batch = bench_batch(runs);
  const engine::ScalarKernel scalar;
  const engine::BatchedKernel batched(bench_path(o.path));
  const engine::Kernel& kernel =
      o.kernel == "scalar" ? static_cast<const engine::Kernel&>(scalar) : batched;
  const engine::Vehicle vehicle = engine::thesis_vehicle();
  engine::Environment env;
  env.course = bench_course(o.course);
  std::vector<engine::RunMeasures> out(runs);
  // A course's measures per segment and gates, as a sweep computes them.
  std::vector<engine::SegmentMeasures> segments(env.course ? runs * env.course->segments().size()
                                                           : 0);
  std::vector<engine::GateMeasures> gates(env.course && !env.course->cone_lanes().empty() ? runs
                                                                                          : 0);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();  // process CPU time, all threads
  kernel.run({vehicle, env, so, batch.drivers, batch.keys}, out, {segments, gates});
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const std::int64_t steps = static_cast<std::int64_t>(runs) * engine::steps_per_run(so);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // A diverged run stops early: its steps were not all taken, so the rate would be inflated.
  std::size_t diverged = 0;
  for (const auto& m : out) diverged += m.diverged ? 1 : 0;
  std::printf(
      "drivepop bench: %lld driver-steps in %.3f s = %.3e driver-steps/s (cpu %.3f s; %s "
      "kernel, %s, %s threads%s%s; %zu of %zu runs diverged%s)\n",
      static_cast<long long>(steps), s, static_cast<double>(steps) / s, cpu, kernel.name(),
      o.precision.c_str(), o.threads > 0 ? std::to_string(o.threads).c_str() : "all",
      env.course ? ", course " : "", env.course ? o.course.c_str() : "", diverged, runs,
      diverged ? ": the rate is overstated" : "");
}

}  // namespace

void add_bench(CLI::App& root) {
  auto* sub = root.add_subcommand(
      "bench",
      "Throughput of the closed-loop engine in driver-steps/s (Table 4 drivers, "
      "thesis vehicle, noise gust)");
  auto o = std::make_shared<BenchOptions>();
  sub->add_option("--runs", o->runs, "Runs (drivers x replicates)")->check(positive());
  sub->add_option("--duration", o->duration_s, "Simulated seconds per run (10 s of it warm-up)")
      ->check(positive());
  sub->add_option("--threads", o->threads, "Worker threads (0: all cores)")->check(non_negative());
  sub->add_option("--kernel", o->kernel, "Kernel: batched (the default kernel) or scalar")
      ->check(CLI::IsMember({"batched", "scalar"}));
  sub->add_option("--path", o->path,
                  "Instruction set of the batched kernel: auto (DRIVEPOP_SIMD_PATH if set, else "
                  "the widest the CPU has: AVX-512, AVX2+FMA, generic), avx512, avx2 or generic; "
                  "every path gives the same bits")
      ->check(CLI::IsMember({"auto", "avx512", "avx2", "generic"}));
  auto* precision =
      sub->add_option("--precision", o->precision,
                      "State precision of the batched kernel (simulation.precision, whose default "
                      "it takes): double or float (float state, double sums; the scalar kernel "
                      "is double only and runs double unless told otherwise)")
          ->check(CLI::IsMember({"double", "float"}))
          ->capture_default_str();
  sub->add_option("--course", o->course,
                  "Road from the window's start on: straight (the default), constant_radius "
                  "(R 5000 ft left, 25000 ft), clothoid_curve (400 ft clothoids into and out of "
                  "R 3000 ft left, 1500 ft), iso3888_1 (the double lane change, 6 ft car)")
      ->check(CLI::IsMember({"straight", "constant_radius", "clothoid_curve", "iso3888_1"}))
      ->capture_default_str();
  sub->callback([o, precision] { run_bench(*o, precision->count() > 0); });
}

}  // namespace drivepop::app
