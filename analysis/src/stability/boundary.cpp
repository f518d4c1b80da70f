// Stability boundaries along one vehicle parameter: per driver by bracketing and bisection on
// the linear loop's largest real eigenvalue part, per population by order statistics with a
// bootstrap over drivers.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <boost/random/uniform_int_distribution.hpp>
#include <cmath>
#include <sstream>

#include "drivepop/analysis/stability/stability.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/sampler.hpp"

namespace drivepop::analysis::stability {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void check_options(const Config& cfg, const BoundaryOptions& o) {
  (void)boundary_parameter(cfg, o.parameter ? o.parameter.key() : std::string_view());
  if (!(std::isfinite(o.low) && std::isfinite(o.high) && o.low < o.high)) {
    std::ostringstream os;
    os << "--boundary-range = " << o.low << "," << o.high << " violates: finite, low < high";
    throw std::invalid_argument(os.str());
  }
  if (o.scan_points < 2 || o.bootstrap < 1)
    throw std::invalid_argument("stability_boundary: scan_points >= 2 and bootstrap >= 1 needed");
}

std::vector<double> scan_grid(const BoundaryOptions& o) {
  std::vector<double> g(static_cast<std::size_t>(o.scan_points));
  for (std::size_t k = 0; k < g.size(); ++k) {
    const double t = static_cast<double>(k) / static_cast<double>(g.size() - 1);
    g[k] = o.low > 0 ? std::exp(std::log(o.low) + t * (std::log(o.high) - std::log(o.low)))
                     : o.low + t * (o.high - o.low);
  }
  g.front() = o.low;
  g.back() = o.high;
  return g;
}

engine::Vehicle vehicle_at(Config& c, Param key, double x) {
  key.set(c, x);
  try {
    return make_vehicle(c.vehicle);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--boundary-range: ") + e.what());
  }
}

// The first crossing from low: grid scan, then bisection.
double critical_value(Config& c, const BoundaryOptions& o, const std::vector<double>& grid,
                      const std::vector<engine::Vehicle>& grid_vehicles, const engine::Driver& d) {
  std::size_t k = 0;
  while (k < grid.size() && engine::linear_stability(grid_vehicles[k], d).max_real < 0.0) ++k;
  if (k == 0) return grid.front();
  if (k == grid.size()) return kInf;
  double lo = grid[k - 1], hi = grid[k];
  const auto unstable_at = [&](double x) {
    return !(engine::linear_stability(vehicle_at(c, o.parameter, x), d).max_real < 0.0);
  };
  // A range of more than two decades (the default spans two) is bisected in log, to a
  // tolerance relative to the value: one relative to the range would be wider than values at
  // its low end (1e-6..1e3 with rel_tol 1e-6: 1e-3, for a critical gain of 2e-3).
  if (o.low > 0 && o.high > 100.0 * o.low) {
    while (hi > lo * (1.0 + o.rel_tol)) {
      const double mid = std::sqrt(lo) * std::sqrt(hi);  // (lo hi would overflow near 1e308)
      if (!(mid > lo && mid < hi)) break;
      (unstable_at(mid) ? hi : lo) = mid;
    }
    return hi;
  }
  const double tol = o.rel_tol * (o.high - o.low);
  while (hi - lo > tol) {
    const double mid = 0.5 * (lo + hi);
    (unstable_at(mid) ? hi : lo) = mid;
  }
  return hi;
}

// The critical value of every driver of one variant, into out[0..N).
void critical_values(const Config& variant_config, const BoundaryOptions& o,
                     const std::vector<double>& grid, const std::vector<engine::Driver>& drivers,
                     double* out) {
  Config c = variant_config;
  std::vector<engine::Vehicle> grid_vehicles;
  grid_vehicles.reserve(grid.size());
  for (double x : grid) grid_vehicles.push_back(vehicle_at(c, o.parameter, x));
  engine::parallel_loop(std::size_t{0}, drivers.size(), [&](std::size_t n) {
    Config local = variant_config;
    out[n] = critical_value(local, o, grid, grid_vehicles, drivers[n]);
  });
}

// The ceil(p N)-th smallest of values (sorted in place); NaN when it is +inf (not reached).
double fraction_value(std::vector<double>& values, double p) {
  const std::size_t n = values.size();
  const double rank = std::ceil(p * static_cast<double>(n) - 1e-9);  // 1-based
  const std::size_t idx = std::min(n, static_cast<std::size_t>(std::max(1.0, rank))) - 1;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(idx), values.end());
  const double x = values[idx];
  return std::isfinite(x) ? x : kNaN;
}

// The percentile of the bootstrap values (NaN, for "not reached", sorts last).
double percentile(std::vector<double> v, double q) {
  for (double& x : v)
    if (std::isnan(x)) x = kInf;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const double lo = v[i], hi = v[std::min(i + 1, v.size() - 1)];
  const double x = lo + (pos - static_cast<double>(i)) * (hi - lo);
  return std::isfinite(x) ? x : kNaN;
}

void population_values(Boundary& b, std::size_t v) {
  const std::size_t N = b.drivers, F = kBoundaryFractions.size();
  const double* crit = b.critical.data() + v * N;
  for (std::size_t f = 0; f < F; ++f) {
    std::vector<double> all(crit, crit + N);
    b.value[v * F + f] = fraction_value(all, kBoundaryFractions[f]);
  }
  const std::size_t B = static_cast<std::size_t>(b.options.bootstrap);
  std::vector<std::vector<double>> boot(F, std::vector<double>(B));
  engine::parallel_loop(std::size_t{0}, B, [&](std::size_t r) {
    engine::RandomEngine eng = engine::make_engine(engine::RunKey{b.options.seed, v, 0, r},
                                                   engine::Stream::kStabilityBootstrap);
    boost::random::uniform_int_distribution<std::size_t> pick(0, N - 1);
    std::vector<double> sample(N);
    for (double& x : sample) x = crit[pick(eng)];
    for (std::size_t f = 0; f < F; ++f) boot[f][r] = fraction_value(sample, kBoundaryFractions[f]);
  });
  for (std::size_t f = 0; f < F; ++f) {
    b.ci_low[v * F + f] = percentile(boot[f], 0.025);
    b.ci_high[v * F + f] = percentile(boot[f], 0.975);
  }
}

}  // namespace

Param boundary_parameter(const Config& cfg, std::string_view key) {
  const std::vector<std::string> keys = vehicle_keys(cfg.vehicle.model);
  if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
    std::string list;
    for (const auto& k : keys) list += " " + k;
    throw std::invalid_argument("--boundary = \"" + std::string(key) +
                                "\" violates: a numeric vehicle key of vehicle.model = \"" +
                                std::string(to_string(cfg.vehicle.model)) + "\" (" +
                                list.substr(1) + ")");
  }
  return resolve_param(key);
}

void validate_boundary(const Config& cfg, const BoundaryOptions& options) {
  check_options(cfg, options);
  Config c = cfg;
  vehicle_at(c, options.parameter, options.low);
  vehicle_at(c, options.parameter, options.high);
}

Boundary stability_boundary(const std::vector<Config>& variant_configs,
                            const std::vector<std::vector<engine::Driver>>& drivers,
                            const BoundaryOptions& options) {
  if (variant_configs.empty() || variant_configs.size() != drivers.size())
    throw std::invalid_argument("stability_boundary: one driver list per variant is needed");
  for (const Config& c : variant_configs) validate_boundary(c, options);
  Boundary b;
  b.options = options;
  b.grid = scan_grid(options);
  b.variants = variant_configs.size();
  b.drivers = drivers[0].size();
  if (b.drivers == 0) throw std::invalid_argument("stability_boundary: no drivers");
  const std::size_t N = b.drivers, G = b.grid.size(), F = kBoundaryFractions.size();
  b.critical.assign(b.variants * N, kNaN);
  b.unstable_fraction.assign(b.variants * G, kNaN);
  b.value.assign(b.variants * F, kNaN);
  b.ci_low = b.value;
  b.ci_high = b.value;
  for (std::size_t v = 0; v < b.variants; ++v) {
    critical_values(variant_configs[v], options, b.grid, drivers[v], b.critical.data() + v * N);
    for (std::size_t k = 0; k < G; ++k) {
      std::size_t unstable = 0;
      for (std::size_t n = 0; n < N; ++n) unstable += b.critical[v * N + n] <= b.grid[k];
      b.unstable_fraction[v * G + k] = static_cast<double>(unstable) / static_cast<double>(N);
    }
    population_values(b, v);
  }
  return b;
}

namespace {

// The P populations of drivers refitted to bootstrap resamples of the subjects, as lists.
std::vector<std::vector<engine::Driver>> refitted_populations(const Config& cfg,
                                                              std::size_t populations,
                                                              std::vector<std::string>& sources) {
  if (cfg.population.source != PopulationSource::kFit)
    throw std::invalid_argument("--populations = " + std::to_string(populations) +
                                " violates: needs population.source = \"fit\" (the model is "
                                "refitted to resamples of the subjects; this study has \"" +
                                std::string(to_string(cfg.population.source)) + "\")");
  population::SampleOptions so = study::sample_options(cfg);
  so.populations = populations;
  population::SampleResult r = population::sample_population(study::population_model(cfg), so);
  if (r.report.unresolved > 0)
    throw std::runtime_error("--populations: " + std::to_string(r.report.unresolved) +
                             " drivers could not be drawn");
  sources = r.report.population_sources;
  std::vector<std::vector<engine::Driver>> out(populations);
  for (std::size_t p = 0; p < populations; ++p)
    out[p].assign(r.drivers.begin() + static_cast<std::ptrdiff_t>(p * so.n),
                  r.drivers.begin() + static_cast<std::ptrdiff_t>((p + 1) * so.n));
  return out;
}

}  // namespace

void add_population_uncertainty(Boundary& b, const Config& cfg,
                                const std::vector<Config>& variant_configs,
                                std::size_t populations) {
  if (populations < 2)
    throw std::invalid_argument("--populations = " + std::to_string(populations) +
                                " violates: >= 2 (an interval needs several populations)");
  if (variant_configs.size() != b.variants)
    throw std::invalid_argument("add_population_uncertainty: not the boundary's variants");
  const std::size_t V = b.variants, P = populations, F = kBoundaryFractions.size();
  const std::vector<std::vector<engine::Driver>> pops =
      refitted_populations(cfg, P, b.population_sources);
  b.populations = P;
  b.population_value.assign(V * P * F, kNaN);
  for (std::size_t p = 0; p < P; ++p) {
    const StudyPairs pairs = study_pairs(cfg, variant_configs, pops[p]);
    std::vector<double> crit(pops[p].size());
    for (std::size_t v = 0; v < V; ++v) {
      critical_values(variant_configs[v], b.options, b.grid, pairs.drivers[v], crit.data());
      for (std::size_t f = 0; f < F; ++f)
        b.population_value[(v * P + p) * F + f] = fraction_value(crit, kBoundaryFractions[f]);
    }
  }
  b.population_ci_low.assign(V * F, kNaN);
  b.population_ci_high.assign(V * F, kNaN);
  for (std::size_t v = 0; v < V; ++v)
    for (std::size_t f = 0; f < F; ++f) {
      std::vector<double> values(P);
      for (std::size_t p = 0; p < P; ++p) values[p] = b.population_value[(v * P + p) * F + f];
      b.population_ci_low[v * F + f] = percentile(values, 0.025);
      b.population_ci_high[v * F + f] = percentile(values, 0.975);
    }
}

}  // namespace drivepop::analysis::stability
