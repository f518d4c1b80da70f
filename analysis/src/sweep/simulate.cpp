#include "drivepop/analysis/sweep/simulate.hpp"

#include "drivepop/engine/parallel.hpp"

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/study/study.hpp"

namespace drivepop::analysis {

SimulationOutput simulate_drivers(const Config& cfg, const std::vector<engine::Driver>& drivers,
                                  bool keep_history, std::uint64_t variant) {
  validate(cfg);
  const engine::Vehicle vehicle = make_vehicle(cfg.vehicle);
  const engine::Environment environment = make_environment(cfg);
  SimulationOutput out;
  out.drivers = drivers.size();
  out.replicates = static_cast<std::size_t>(cfg.replicates);
  out.runs.resize(out.drivers * out.replicates);
  out.linear.resize(out.drivers);
  if (keep_history) out.histories.resize(out.drivers);
  // One immutable loop per driver; runs share it read-only.
  std::vector<std::optional<engine::ClosedLoop>> loops(out.drivers);
  engine::parallel_loop(std::size_t{0}, out.drivers, [&](std::size_t i) {
    loops[i].emplace(vehicle, drivers[i], environment, cfg.simulation);
    out.linear[i] = engine::linear_stability(vehicle, drivers[i]);
  });
  // The runs through the sweep's kernel (so a sweep cell equals this simulation bit for bit);
  // histories, when asked for, from the scalar reference stepper on the same streams, drawn as
  // the kernel draws them at the study's precision (it agrees with the batched kernel's run to
  // that precision's rounding, docs/performance.md).
  std::vector<engine::Driver> run_drivers(out.runs.size());
  std::vector<engine::RunKey> keys(out.runs.size());
  for (std::size_t j = 0; j < out.runs.size(); ++j) {
    const std::size_t i = j / out.replicates, r = j % out.replicates;
    run_drivers[j] = drivers[i];
    keys[j] = engine::RunKey{cfg.seed, variant, i, r};
  }
  if (environment.course) {
    out.segments.resize(out.runs.size() * environment.course->segments().size());
    if (!environment.course->cone_lanes().empty()) out.gates.resize(out.runs.size());
  }
  engine::default_kernel().run({vehicle, environment, cfg.simulation, run_drivers, keys}, out.runs,
                               {out.segments, out.gates});
  if (keep_history)
    engine::parallel_loop(std::size_t{0}, out.drivers, [&](std::size_t i) {
      engine::RunOptions ro;
      ro.history = &out.histories[i];
      engine::simulate_run(*loops[i], keys[i * out.replicates], ro);
    });
  return out;
}

void write_simulation(const std::string& path, const Config& cfg,
                      const std::vector<engine::Driver>& drivers, const SimulationOutput& out,
                      const std::string& command) {
  ResultsWriter w(path, study::results_header(cfg, command), ResultsWriter::Mode::atomic);
  w.write_drivers(drivers);
  Variants v;
  v.labels.push_back(std::string(to_string(cfg.vehicle.model)));
  for (const Param p : vehicle_params(cfg.vehicle.model))
    v.parameters.push_back({std::string(p.key()), {p.get(cfg)}, std::string(p.units())});
  w.write_variants(v);
  w.create_runs(1, out.drivers, out.replicates);
  std::vector<LinearStabilityRow> lin;
  for (const auto& s : out.linear) lin.push_back({s.max_real, s.damping, s.freq_rad_per_s});
  CourseRuns course;
  if (w.segment_count() > 0) course.segments = out.segments;
  if (w.has_gates()) course.gates = out.gates;
  w.write_runs(RunBlock{0, 0, out.drivers, 0, out.replicates}, out.runs, lin, nullptr, course);
  if (!out.histories.empty()) {
    h5::Group hist = w.file().root().create_group("history");
    hist.set_attribute("description",
                       "time histories of replicate 0 of each driver row, every step from t = 0 "
                       "(warm-up included)");
    for (std::size_t i = 0; i < out.histories.size(); ++i) {
      const engine::HistoryBuffer& h = out.histories[i];
      h5::Group g = hist.create_group(std::to_string(i));
      g.write("t", std::span<const double>(h.t), {}, "s");
      g.write("y", std::span<const double>(h.y), {}, "ft");
      g.write("psi", std::span<const double>(h.psi), {}, "deg");
      g.write("delta", std::span<const double>(h.delta), {}, "deg");
      g.write("delta_l", std::span<const double>(h.delta_l), {}, "deg");
      g.write("delta_h", std::span<const double>(h.delta_h), {}, "deg");
      g.write("y_m", std::span<const double>(h.y_m), {}, "ft");
      // The gust in its entry's unit (a deterministic gust enters at the steering, deg).
      const engine::GustSpec& gust = cfg.environment.gust;
      g.write("gust", std::span<const double>(h.gust), {},
              engine::unit(gust.kind == engine::GustKind::kNoise ? gust.entry
                                                                 : engine::GustEntry::kSteering));
    }
  }
  w.finish();
}

}  // namespace drivepop::analysis
