#include "drivepop/analysis/sweep/block.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/stability.hpp"

namespace drivepop::analysis {

SweepContext make_context(const Config& cfg, const std::vector<study::Variant>& variants,
                          const std::vector<engine::Driver>& drivers,
                          const engine::Kernel* kernel) {
  SweepContext c;
  c.seed = cfg.seed;
  c.rule = study::parse_adaptation(cfg.population.adaptation);
  c.variants = &variants;
  c.drivers = &drivers;
  c.reference.emplace(make_vehicle(cfg.vehicle));
  for (const auto& v : variants) c.vehicles.push_back(v.vehicle);
  c.characteristic = study::reference_characteristics(c.rule, *c.reference, drivers);
  c.kernel = kernel ? kernel : &engine::default_kernel();
  return c;
}

namespace {

std::uint64_t steps_taken(const std::vector<engine::RunMeasures>& runs,
                          const engine::SimulationOptions& so) {
  const auto full = static_cast<std::uint64_t>(engine::steps_per_run(so));
  std::uint64_t steps = 0;
  for (const auto& m : runs)
    steps += m.diverged && std::isfinite(m.diverged_at_s)
                 ? std::min(full, static_cast<std::uint64_t>(std::ceil(m.diverged_at_s / so.dt_s)))
                 : full;
  return steps;
}

}  // namespace

BlockResult run_block(const SweepContext& ctx, const BlockSpan& span, std::size_t R) {
  BlockResult b;
  b.span = span;
  const std::size_t v = span.variant, nd = span.drivers();
  const study::Variant& var = (*ctx.variants)[v];
  b.runs.resize(nd * R);
  b.linear.resize(nd);
  b.gain_factor.resize(nd);
  b.adapted.resize(nd);
  std::vector<engine::Driver> run_drivers(nd * R);
  std::vector<engine::RunKey> keys(nd * R);
  engine::parallel_loop(std::size_t{0}, nd, [&](std::size_t j) {
    const std::size_t n = span.driver_begin + j;
    const study::Adapted a = study::adapt_driver(ctx.rule, *ctx.reference, ctx.vehicles[v],
                                                 (*ctx.drivers)[n], ctx.characteristic[n]);
    const engine::LinearStability s = engine::linear_stability(ctx.vehicles[v], a.driver);
    b.linear[j] = {s.max_real, s.damping, s.freq_rad_per_s};
    b.gain_factor[j] = a.gain_factor;
    b.adapted[j] = a.adapted ? 1 : 0;
    for (std::size_t r = 0; r < R; ++r) {
      run_drivers[j * R + r] = a.driver;
      keys[j * R + r] = {ctx.seed, v, n, r};
    }
  });
  if (const auto& course = var.environment.course) {
    b.segments.resize(b.runs.size() * course->segments().size());
    if (!course->cone_lanes().empty()) b.gates.resize(b.runs.size());
  }
  ctx.kernel->run({ctx.vehicles[v], var.environment, var.simulation, run_drivers, keys}, b.runs,
                  {b.segments, b.gates});
  b.counts = count_cells(b.runs, b.linear, b.adapted);
  b.steps = steps_taken(b.runs, var.simulation);
  return b;
}

}  // namespace drivepop::analysis
