// /stability in a results file (docs/guide/results-format.md): labelled (V, N) arrays of the map
// and the boundary group.
#include <tuple>

#include "drivepop/analysis/io/labelled_array.hpp"
#include "drivepop/analysis/stability/stability.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

namespace drivepop::analysis::stability {

namespace {

// The columns of the limit cycles; before them the linear loop's and the margins' (the
// engine's catalogue of measures, engine::kLinearStabilityFields and engine::kMarginFields).
struct Column {
  std::string_view name, units, description;
  double PairStability::*field;
};

constexpr Column kCycleColumns[] = {
    {"limit_cycle_amplitude_ft", "ft",
     "lateral amplitude of the smallest stable predicted limit cycle (NaN: none)",
     &PairStability::limit_cycle_amplitude_ft},
    {"limit_cycle_amplitude_deg", "deg", "yaw amplitude of that cycle",
     &PairStability::limit_cycle_amplitude_deg},
    {"limit_cycle_freq_rad_per_s", "rad/s", "frequency of that cycle",
     &PairStability::limit_cycle_freq_rad_per_s},
    {"limit_cycle_refined_amplitude_ft", "ft",
     "lateral amplitude (fundamental) of that cycle by the harmonic balance with odd harmonics "
     "1, 3, 5 (NaN unless limit_cycle_refined_status = 1)",
     &PairStability::refined_amplitude_ft},
    {"limit_cycle_refined_amplitude_deg", "deg", "yaw amplitude (fundamental) of the refined cycle",
     &PairStability::refined_amplitude_deg},
    {"limit_cycle_refined_freq_rad_per_s", "rad/s", "frequency of the refined cycle",
     &PairStability::refined_freq_rad_per_s},
    {"unstable_cycle_amplitude_ft", "ft",
     "lateral amplitude of the smallest unstable predicted cycle: beyond it the oscillation "
     "grows (NaN: none)",
     &PairStability::unstable_cycle_amplitude_ft},
};

constexpr std::string_view kRefinedStatusDescription =
    "harmonic balance (odd harmonics 1, 3, 5) of the stable limit cycle: 0 none to refine (no "
    "stable first-harmonic cycle), 1 refined, 2 not converged, 3 rejected (converged beyond "
    "the guard: frequency or amplitude moved by more than a factor 1.5 from the first-harmonic "
    "cycle, or a higher harmonic of y above its fundamental), 4 no start (the first-harmonic "
    "cycle is the search grid's estimate, |1 + L_N| > 1e-3: the creep at the position gate)";

// --populations: each population's values (V, P, 3) and the interval over them (V, 3).
void write_populations(h5::Group& g, const Boundary& b, const std::string& units,
                       const h5::Dataset& variant_scale, const h5::Dataset& frac) {
  const hsize_t V = b.variants, P = b.populations, F = kBoundaryFractions.size();
  g.set_attribute("populations", static_cast<std::int64_t>(b.populations));
  g.set_attribute("population_scheme",
                  "combined: population p refits the population model to a bootstrap resample "
                  "of the subjects and samples the study's number of drivers from it; the "
                  "interval is the 2.5 and 97.5 % percentiles of the P populations' values");
  h5::Dataset pop = g.write_index_scale("population", b.populations,
                                        "population index (a refit to a bootstrap resample of the "
                                        "subjects)");
  std::string sources;
  for (const auto& s : b.population_sources) sources += (sources.empty() ? "" : "; ") + s;
  pop.set_attribute("sources", sources);
  write_array(g, "population_value", b.population_value, {V, P, F},
              {units,
               "value at which the fraction of population p's drivers is unstable (NaN: not "
               "reached in the range)",
               {&variant_scale, &pop, &frac}});
  for (const auto& [name, data, description] :
       {std::tuple{"population_ci_low", &b.population_ci_low,
                   "2.5 % percentile of population_value over the populations (model "
                   "uncertainty and driver sampling)"},
        std::tuple{"population_ci_high", &b.population_ci_high,
                   "97.5 % percentile of population_value over the populations (model "
                   "uncertainty and driver sampling)"}})
    write_array(g, name, *data, {V, F}, {units, description, {&variant_scale, &frac}});
}

void write_boundary(h5::Group& st, const Boundary& b, const h5::Dataset& variant_scale,
                    const h5::Dataset& driver_scale) {
  h5::Group g = st.create_group("boundary");
  g.set_attribute("parameter", b.options.parameter);
  g.set_attribute("units", numeric_key_units(b.options.parameter));
  g.set_attribute("low", b.options.low);
  g.set_attribute("high", b.options.high);
  g.set_attribute("bootstrap", static_cast<std::int64_t>(b.options.bootstrap));
  g.set_attribute("confidence", 0.95);
  const std::string units(numeric_key_units(b.options.parameter));
  const hsize_t V = b.variants, N = b.drivers, G = b.grid.size(), F = kBoundaryFractions.size();
  h5::Dataset grid =
      write_array(g, "grid", b.grid, {}, {units, "the scan's values of the boundary parameter"});
  grid.make_scale("grid");
  h5::Dataset frac = write_array(g, "fraction", std::span<const double>(kBoundaryFractions), {},
                                 {"1", "fractions of the drivers unstable"});
  frac.make_scale("fraction");
  auto put = [&](std::string_view name, const std::vector<double>& data,
                 const std::vector<hsize_t>& dims, std::string_view u, std::string_view description,
                 const h5::Dataset& axis1) {
    write_array(g, name, data, dims, {u, description, {&variant_scale, &axis1}});
  };
  put("critical", b.critical, {V, N}, units,
      "smallest value in [low, high] at which driver n's linear loop on variant v is unstable "
      "(low: unstable already at low; inf: stable over the range)",
      driver_scale);
  put("unstable_fraction", b.unstable_fraction, {V, G}, "1",
      "fraction of the drivers unstable at each grid value", grid);
  put("value", b.value, {V, F}, units,
      "value at which the fraction of drivers is unstable (NaN: not reached in the range)", frac);
  put("ci_low", b.ci_low, {V, F}, units, "2.5 % bootstrap percentile of value (over drivers)",
      frac);
  put("ci_high", b.ci_high, {V, F}, units, "97.5 % bootstrap percentile of value (over drivers)",
      frac);
  if (b.populations > 0) write_populations(g, b, units, variant_scale, frac);
}

// The (V, N) arrays of the pairs: the catalogue's linear-loop and margin columns, the limit
// cycles, their counts and the refinement's status.
void write_pairs(h5::Group& st, const StabilityMap& map, const h5::Dataset& vs,
                 const h5::Dataset& ds_scale) {
  const std::vector<hsize_t> dims = {map.variants, map.drivers};
  const std::vector<const h5::Dataset*> scales = {&vs, &ds_scale};
  std::vector<double> col(map.pairs.size());
  auto put = [&](std::string_view name, std::string_view units, std::string_view description,
                 auto get) {
    for (std::size_t i = 0; i < map.pairs.size(); ++i) col[i] = get(map.pairs[i]);
    write_array(st, name, col, dims, {units, description, scales});
  };
  for (const auto& f : engine::kLinearStabilityFields)
    put(f.name, f.units, f.description, [&](const PairStability& p) { return p.linear.*f.member; });
  for (const auto& f : engine::kMarginFields)
    put(f.name, f.units, f.description,
        [&](const PairStability& p) { return p.margins.*f.member; });
  for (const Column& c : kCycleColumns)
    put(c.name, c.units, c.description, [&](const PairStability& p) { return p.*c.field; });
  for (const auto& [name, field, description] :
       {std::tuple{"stable_cycles", &PairStability::stable_cycles,
                   "number of stable limit cycles predicted"},
        std::tuple{"unstable_cycles", &PairStability::unstable_cycles,
                   "number of unstable limit cycles predicted"}}) {
    std::vector<std::int64_t> counts(map.pairs.size());
    for (std::size_t i = 0; i < map.pairs.size(); ++i) counts[i] = map.pairs[i].*field;
    write_array(st, name, std::span<const std::int64_t>(counts), dims, {{}, description, scales});
  }
  std::vector<std::uint8_t> status(map.pairs.size());
  for (std::size_t i = 0; i < map.pairs.size(); ++i)
    status[i] = static_cast<std::uint8_t>(map.pairs[i].refined_status);
  write_array(st, "limit_cycle_refined_status", std::span<const std::uint8_t>(status), dims,
              {{}, kRefinedStatusDescription, scales});
}

// Per variant: the fractions of drivers with a stable linear loop, with a stable cycle and
// with that cycle refined.
void write_fractions(h5::Group& st, const StabilityMap& map, const h5::Dataset& vs) {
  const std::size_t V = map.variants, N = map.drivers;
  std::vector<double> stable(V, 0.0), cycling(V, 0.0), refined(V, 0.0);
  for (std::size_t v = 0; v < V; ++v) {
    for (std::size_t n = 0; n < N; ++n) {
      stable[v] += map.at(v, n).linear.max_real < 0.0;
      cycling[v] += map.at(v, n).stable_cycles > 0;
      refined[v] += map.at(v, n).refined_status == engine::RefineStatus::kRefined;
    }
    if (N > 0)
      for (auto* x : {&stable, &cycling, &refined}) (*x)[v] /= static_cast<double>(N);
  }
  for (const auto& [name, data, description] :
       {std::tuple{"linear_stable_fraction", &stable, "fraction of drivers with lin_max_real < 0"},
        std::tuple{"limit_cycle_fraction", &cycling,
                   "fraction of drivers with a stable predicted limit cycle"},
        std::tuple{"limit_cycle_refined_fraction", &refined,
                   "fraction of drivers whose stable cycle was refined (status 1)"}})
    write_array(st, name, *data, {V}, {"1", description, {&vs}});
}

}  // namespace

void write(h5::Group& parent, const StabilityMap& map, const Boundary* boundary) {
  h5::Group st = parent.create_group("stability");
  st.set_attribute("description",
                   "margins, limit cycles (describing functions) and stability boundaries of "
                   "every (variant, driver) pair; docs/stability.md");
  const h5::Dataset vs = st.write_index_scale("variant", map.variants, "variant index");
  const h5::Dataset ds_scale =
      st.write_index_scale("driver", map.drivers, "driver index (/drivers)");
  write_pairs(st, map, vs, ds_scale);
  write_fractions(st, map, vs);
  if (boundary) write_boundary(st, *boundary, vs, ds_scale);
}

}  // namespace drivepop::analysis::stability
