// /stability in a results file (docs/guide/results-format.md): labelled (V, N) arrays of the map
// and the boundary group.
#include <tuple>

#include "drivepop/analysis/stability/stability.hpp"

namespace drivepop::analysis::stability {

namespace {

struct Column {
  std::string_view name, units, description;
  double PairStability::*field = nullptr;
  double engine::Margins::*margin = nullptr;
};

constexpr Column kColumns[] = {
    {"lin_max_real", "1/s", "largest real part of the linear loop's eigenvalues (< 0: stable)",
     &PairStability::lin_max_real, nullptr},
    {"lin_damping", "1", "damping ratio of the least damped mode", &PairStability::lin_damping,
     nullptr},
    {"lin_freq", "rad/s", "natural frequency of the least damped mode", &PairStability::lin_freq,
     nullptr},
    {"gain_margin_db", "dB",
     "gain margin of the loop broken at the steering input (stable: factor on k_y and k_psi to "
     "instability; unstable: < 0, the reduction to stability)",
     nullptr, &engine::Margins::gain_margin_db},
    {"phase_crossover_rad_per_s", "rad/s", "phase crossover frequency of the gain margin", nullptr,
     &engine::Margins::phase_crossover_rad_per_s},
    {"phase_margin_deg", "deg", "phase margin at the highest gain crossover", nullptr,
     &engine::Margins::phase_margin_deg},
    {"gain_crossover_rad_per_s", "rad/s", "highest gain crossover frequency (|L| = 1)", nullptr,
     &engine::Margins::gain_crossover_rad_per_s},
    {"delay_margin_s", "s", "extra pure delay the loop tolerates: phase margin / crossover",
     nullptr, &engine::Margins::delay_margin_s},
    {"limit_cycle_amplitude_ft", "ft",
     "lateral amplitude of the smallest stable predicted limit cycle (NaN: none)",
     &PairStability::limit_cycle_amplitude_ft, nullptr},
    {"limit_cycle_amplitude_deg", "deg", "yaw amplitude of that cycle",
     &PairStability::limit_cycle_amplitude_deg, nullptr},
    {"limit_cycle_freq_rad_per_s", "rad/s", "frequency of that cycle",
     &PairStability::limit_cycle_freq_rad_per_s, nullptr},
    {"limit_cycle_refined_amplitude_ft", "ft",
     "lateral amplitude (fundamental) of that cycle by the harmonic balance with odd harmonics "
     "1, 3, 5 (NaN unless limit_cycle_refined_status = 1)",
     &PairStability::refined_amplitude_ft, nullptr},
    {"limit_cycle_refined_amplitude_deg", "deg", "yaw amplitude (fundamental) of the refined cycle",
     &PairStability::refined_amplitude_deg, nullptr},
    {"limit_cycle_refined_freq_rad_per_s", "rad/s", "frequency of the refined cycle",
     &PairStability::refined_freq_rad_per_s, nullptr},
    {"unstable_cycle_amplitude_ft", "ft",
     "lateral amplitude of the smallest unstable predicted cycle: beyond it the oscillation "
     "grows (NaN: none)",
     &PairStability::unstable_cycle_amplitude_ft, nullptr},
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
  h5::Dataset pv = g.write("population_value", b.population_value, {V, P, F}, units);
  pv.set_attribute("description",
                   "value at which the fraction of population p's drivers is unstable (NaN: not "
                   "reached in the range)");
  pv.attach_scale(variant_scale, 0);
  pv.attach_scale(pop, 1);
  pv.attach_scale(frac, 2);
  for (const auto& [name, data, description] :
       {std::tuple{"population_ci_low", &b.population_ci_low,
                   "2.5 % percentile of population_value over the populations (model "
                   "uncertainty and driver sampling)"},
        std::tuple{"population_ci_high", &b.population_ci_high,
                   "97.5 % percentile of population_value over the populations (model "
                   "uncertainty and driver sampling)"}}) {
    h5::Dataset ds = g.write(name, *data, {V, F}, units);
    ds.set_attribute("description", description);
    ds.attach_scale(variant_scale, 0);
    ds.attach_scale(frac, 1);
  }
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
  h5::Dataset grid = g.write("grid", b.grid, {}, units);
  grid.make_scale("grid");
  grid.set_attribute("description", "the scan's values of the boundary parameter");
  h5::Dataset frac = g.write("fraction", std::span<const double>(kBoundaryFractions), {}, "1");
  frac.make_scale("fraction");
  frac.set_attribute("description", "fractions of the drivers unstable");
  auto put = [&](std::string_view name, const std::vector<double>& data,
                 const std::vector<hsize_t>& dims, std::string_view u, std::string_view description,
                 const h5::Dataset& axis1) {
    h5::Dataset ds = g.write(name, data, dims, u);
    ds.set_attribute("description", description);
    ds.attach_scale(variant_scale, 0);
    ds.attach_scale(axis1, 1);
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

}  // namespace

void write(h5::Group& parent, const StabilityMap& map, const Boundary* boundary) {
  h5::Group st = parent.create_group("stability");
  st.set_attribute("description",
                   "margins, limit cycles (describing functions) and stability boundaries of "
                   "every (variant, driver) pair; docs/stability.md");
  const hsize_t V = map.variants, N = map.drivers;
  const h5::Dataset vs = st.write_index_scale("variant", map.variants, "variant index");
  const h5::Dataset ds_scale =
      st.write_index_scale("driver", map.drivers, "driver index (/drivers)");
  std::vector<double> col(map.pairs.size());
  for (const Column& c : kColumns) {
    for (std::size_t i = 0; i < map.pairs.size(); ++i)
      col[i] = c.field ? map.pairs[i].*c.field : map.pairs[i].margins.*c.margin;
    h5::Dataset ds = st.write(c.name, col, {V, N}, c.units);
    ds.set_attribute("description", c.description);
    ds.attach_scale(vs, 0);
    ds.attach_scale(ds_scale, 1);
  }
  for (const auto& [name, field, description] :
       {std::tuple{"stable_cycles", &PairStability::stable_cycles,
                   "number of stable limit cycles predicted"},
        std::tuple{"unstable_cycles", &PairStability::unstable_cycles,
                   "number of unstable limit cycles predicted"}}) {
    std::vector<std::int64_t> counts(map.pairs.size());
    for (std::size_t i = 0; i < map.pairs.size(); ++i) counts[i] = map.pairs[i].*field;
    h5::Dataset ds = st.write(name, std::span<const std::int64_t>(counts), {V, N});
    ds.set_attribute("description", description);
    ds.attach_scale(vs, 0);
    ds.attach_scale(ds_scale, 1);
  }
  {
    std::vector<std::uint8_t> status(map.pairs.size());
    for (std::size_t i = 0; i < map.pairs.size(); ++i)
      status[i] = static_cast<std::uint8_t>(map.pairs[i].refined_status);
    h5::Dataset ds =
        st.write("limit_cycle_refined_status", std::span<const std::uint8_t>(status), {V, N});
    ds.set_attribute("description", kRefinedStatusDescription);
    ds.attach_scale(vs, 0);
    ds.attach_scale(ds_scale, 1);
  }
  // Per variant: the fractions of drivers with a stable linear loop, with a stable cycle and
  // with that cycle refined.
  std::vector<double> stable(V, 0.0), cycling(V, 0.0), refined(V, 0.0);
  for (std::size_t v = 0; v < V; ++v) {
    for (std::size_t n = 0; n < N; ++n) {
      stable[v] += map.at(v, n).lin_max_real < 0.0;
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
                   "fraction of drivers whose stable cycle was refined (status 1)"}}) {
    h5::Dataset ds = st.write(name, *data, {V}, "1");
    ds.set_attribute("description", description);
    ds.attach_scale(vs, 0);
  }
  if (boundary) write_boundary(st, *boundary, vs, ds_scale);
}

}  // namespace drivepop::analysis::stability
