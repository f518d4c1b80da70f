#pragma once
// Stability beyond eigenvalues, per (variant, driver) pair and per population
// (docs/science/stability.md): the linear loop's eigenvalues and margins (engine/margins.hpp), the
// limit cycles the describing functions predict (engine/describing_function.hpp), and the
// stability boundary along one vehicle parameter. `drivepop stability` writes them as
// /stability (docs/guide/results-format.md); write() is the one function a sweep file calls to add
// them.
//
// Reproducibility: every pair is a pure function of its vehicle and driver, computed into its
// own cell (oneTBB over pairs), so the map is the same bits whatever the thread count. The
// bootstrap draws come from engine::make_engine(RunKey{seed, variant, 0, resample}), one stream
// per resample, so the intervals do not depend on threads either.

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/describing_function.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/margins.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::analysis::stability {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One (variant, driver) pair.
struct PairStability {
  engine::LinearStability linear;  // /stability lin_max_real, lin_damping, lin_freq
  engine::Margins margins;
  // The limit cycle the loop settles into from small disturbances: the stable predicted cycle
  // of smallest amplitude (NaN without one).
  double limit_cycle_amplitude_ft = kNaN, limit_cycle_amplitude_deg = kNaN;
  double limit_cycle_freq_rad_per_s = kNaN;
  // The smallest unstable predicted cycle: the amplitude beyond which the loop diverges or
  // leaves for a larger cycle (NaN without one).
  double unstable_cycle_amplitude_ft = kNaN;
  std::int64_t stable_cycles = 0, unstable_cycles = 0;
  // That stable cycle refined by the multi-harmonic balance (engine::refine_limit_cycle, odd
  // harmonics 1, 3, 5): NaN unless refined_status is kRefined.
  double refined_amplitude_ft = kNaN, refined_amplitude_deg = kNaN;
  double refined_freq_rad_per_s = kNaN;
  engine::RefineStatus refined_status = engine::RefineStatus::kNone;
};

PairStability analyse_pair(const engine::LoopResponse& r, const engine::Driver& d);

// Pairs of V variants x N drivers, variant-major: at(v, n) = pairs[v * drivers + n].
struct StabilityMap {
  std::size_t variants = 0, drivers = 0;
  std::vector<PairStability> pairs;
  const PairStability& at(std::size_t v, std::size_t n) const { return pairs[v * drivers + n]; }
};

// drivers[v] holds the N drivers as they drive variant v (adapted, when the study adapts them).
// Parallel over pairs (oneTBB); the vehicle's frequency response is computed once per variant.
// Under an h5::CancelScope (a sweep's finish) it throws h5::Cancelled between slices of pairs
// once the scope says to stop.
StabilityMap analyse(const std::vector<engine::Vehicle>& vehicles,
                     const std::vector<std::vector<engine::Driver>>& drivers);

// The drivers of every variant as a sweep of cfg runs them: population.adaptation applied to
// each variant's vehicle (the fixed rule: the drivers as sampled). Also the vehicles.
struct StudyPairs {
  std::vector<engine::Vehicle> vehicles;
  std::vector<std::vector<engine::Driver>> drivers;
};
StudyPairs study_pairs(const Config& cfg, const std::vector<Config>& variant_configs,
                       const std::vector<engine::Driver>& drivers);
// The same for a resolved study: its variants' vehicles and its drivers.
StudyPairs study_pairs(const study::Study& study);

// The map of a study: study_pairs then analyse. `drivepop stability` and the /stability of a
// `drivepop sweep` file both come from here, so they are the same bits for the same
// configuration, seed and drivers.
StabilityMap analyse_study(const Config& cfg, const std::vector<Config>& variant_configs,
                           const std::vector<engine::Driver>& drivers);
StabilityMap analyse_study(const study::Study& study);

// ---- stability boundary along one vehicle parameter ----------------------------------------

struct BoundaryOptions {
  Param parameter;                 // a numeric vehicle key, e.g. vehicle.speed_ft_per_s
  double low = kNaN, high = kNaN;  // the range searched
  int scan_points = 24;            // bracketing grid (log-spaced when low > 0)
  double rel_tol = 1e-6;           // bisection: of the range (over > 2 decades: the value)
  int bootstrap = 200;             // resamples of the drivers
  std::uint64_t seed = 1;          // the configuration's seed
};
inline constexpr std::array<double, 3> kBoundaryFractions = {0.01, 0.05, 0.50};

// Per driver: the smallest parameter value in [low, high] at which the linear loop is unstable
// (max Re >= 0), by scanning then bisection on lin_max_real: low when it is unstable already at
// low, +inf when it stays stable over the whole range. (The first crossing from low: a loop
// that restabilises further up is counted unstable from its first crossing.)
// Per variant and fraction p: the parameter value at which a fraction p of the drivers is
// unstable (the ceil(p N)-th smallest critical value; NaN when not reached in the range), and
// a 95 % percentile bootstrap interval over drivers.
struct Boundary {
  BoundaryOptions options;
  std::vector<double> grid;  // the scan's parameter values
  std::size_t variants = 0, drivers = 0;
  std::vector<double> critical;                // (V, N)
  std::vector<double> unstable_fraction;       // (V, grid): fraction unstable at each grid value
  std::vector<double> value, ci_low, ci_high;  // (V, 3) for kBoundaryFractions
  // With add_population_uncertainty (`--populations P`), else empty: population p's values,
  // (V, P, 3), and the 95 % percentile interval over the P populations, (V, 3), which covers
  // both the population model's uncertainty and the sampling of the drivers.
  std::size_t populations = 0;
  std::vector<double> population_value, population_ci_low, population_ci_high;
  std::vector<std::string> population_sources;  // which bootstrap resample each one refitted
};

// The handle of `--boundary KEY`: a numeric vehicle key of cfg's vehicle model; throws
// std::invalid_argument "--boundary = \"<key>\" violates: a numeric vehicle key of
// vehicle.model = ..." otherwise.
Param boundary_parameter(const Config& cfg, std::string_view key);

// The checks of stability_boundary() alone, for a command to make before any work.
void validate_boundary(const Config& cfg, const BoundaryOptions& options);

// Throws std::invalid_argument naming the option when the parameter is not a numeric vehicle
// key of the configured model or the range is not finite with low < high (and > 0 where the
// key must be).
Boundary stability_boundary(const std::vector<Config>& variant_configs,
                            const std::vector<std::vector<engine::Driver>>& drivers,
                            const BoundaryOptions& options);

// Intervals over the population model's uncertainty as well as over drivers (docs/
// stability.md, "Over the population model's uncertainty"): population p = 0..P-1 refits the
// population model to its own bootstrap resample of the ten subjects and samples as many
// drivers as the study (population::sample_population with populations = P: the resample and
// the drivers are streams of the configuration's seed), adapted to every variant as a sweep
// adapts them; its boundary values are b.value's order statistics of its own drivers. The
// interval is the 2.5 and 97.5 % percentiles of the P values (a combined, one-level parametric
// bootstrap of subjects -> model -> drivers -> value). Needs population.source = "fit"
// (std::invalid_argument naming --populations otherwise) and b from stability_boundary() of
// the same variant_configs. The same bits whatever the thread count.
void add_population_uncertainty(Boundary& b, const Config& cfg,
                                const std::vector<Config>& variant_configs,
                                std::size_t populations);

// ---- writing -------------------------------------------------------------------------------

// Writes `parent`/stability: the map's (V, N) datasets and, when boundary is given,
// /stability/boundary (docs/guide/results-format.md), each with units and a description, and the
// dimension scales stability/variant, stability/driver (and boundary/fraction, boundary/grid)
// attached, so netCDF-4 readers open the group as labelled arrays.
void write(h5::Group& parent, const StabilityMap& map, const Boundary* boundary = nullptr);

}  // namespace drivepop::analysis::stability
