#pragma once
// Per-variant aggregates of a sweep (/summary, docs/guide/sweeps.md): fractions with Wilson score
// intervals, SDLP percentiles with distribution-free order-statistic intervals. Every value is
// finite: a variant whose runs all diverged has its SDLP percentiles (and their bounds) set to
// the divergence bound, a censored value, and sdlp_runs = 0 says so. Deterministic: the result
// depends on the cells only, never on the order or thread they were computed in.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/measures.hpp"

namespace drivepop::analysis {

inline constexpr double kConfidenceLevel = 0.95;

struct Bounds {
  double low = 0.0;
  double high = 0.0;
};

// Wilson score interval of a binomial proportion k / n at the given two-sided level; n > 0.
Bounds wilson_interval(std::size_t k, std::size_t n, double level = kConfidenceLevel);

// The 0-based ranks type-7 interpolates between: quantile = x_(lo) + frac (x_(hi) - x_(lo)).
struct QuantileRanks {
  std::size_t lo = 0, hi = 0;
  double frac = 0.0;
};
QuantileRanks quantile_ranks(std::size_t n, double p);
double quantile_from(const QuantileRanks& q, double at_lo, double at_hi);

// The 0-based ranks of the order statistics bounding quantile_interval_sorted() below.
struct IntervalRanks {
  std::size_t low = 0, high = 0;
};
IntervalRanks quantile_interval_ranks(std::size_t n, double p, double level = kConfidenceLevel);

// The p-quantile of sorted (ascending, non-empty) values, linear interpolation between order
// statistics (Hyndman-Fan type 7, NumPy's default percentile).
double quantile_sorted(std::span<const double> sorted, double p);

// Distribution-free interval of the p-quantile from the order statistics X_(l) <= X_(u) with
// l the largest rank of P(Binom(n, p) <= l - 1) <= (1 - level)/2 and u the smallest rank of
// P(Binom(n, p) <= u - 1) >= (1 + level)/2; ranks are clamped to [1, n] (for small n the
// interval is then the sample range and its coverage is below the level).
Bounds quantile_interval_sorted(std::span<const double> sorted, double p,
                                double level = kConfidenceLevel);

// What the summary of one variant is computed from.
struct VariantCells {
  std::span<const engine::RunMeasures> runs;   // N x R, any order
  std::span<const LinearStabilityRow> linear;  // N, one per driver
  double censored_sdlp_ft = 100.0;             // used when no run is left (divergence bound)
};

struct VariantSummary {
  std::size_t drivers = 0, runs = 0;
  std::size_t stable = 0;       // drivers with lin_max_real < 0
  std::size_t diverged = 0;     // runs
  std::size_t sdlp_runs = 0;    // non-diverged runs the percentiles are over
  std::size_t lane_exceed = 0;  // runs with lane_exceed_frac > 0 or diverged
  double stable_fraction = 0, diverged_fraction = 0, lane_exceed_prob = 0;
  Bounds stable_ci, diverged_ci, lane_exceed_ci;
  double sdlp_p50 = 0, sdlp_p95 = 0;
  Bounds sdlp_p50_ci, sdlp_p95_ci;
  // Medians over the same runs as the SDLP percentiles (kFieldMedians); 0 when sdlp_runs = 0.
  double srr_p50 = 0, tlc_p50 = 0, tlc_below_1s_frac_p50 = 0, lane_departures_p50 = 0,
         lane_departure_mean_s_p50 = 0;
};

// The per-run field measures (SAE J2944, docs/science/model.md) whose median over a variant's
// non-diverged runs /summary gives, as <name>_p50.
struct FieldMedian {
  const char* name;  // the /runs dataset
  double engine::RunMeasures::*member;
  double VariantSummary::*median;
};
inline constexpr FieldMedian kFieldMedians[] = {
    {"srr", &engine::RunMeasures::srr, &VariantSummary::srr_p50},
    {"tlc_p50", &engine::RunMeasures::tlc_p50, &VariantSummary::tlc_p50},
    {"tlc_below_1s_frac", &engine::RunMeasures::tlc_below_1s_frac,
     &VariantSummary::tlc_below_1s_frac_p50},
    {"lane_departures", &engine::RunMeasures::lane_departures,
     &VariantSummary::lane_departures_p50},
    {"lane_departure_mean_s", &engine::RunMeasures::lane_departure_mean_s,
     &VariantSummary::lane_departure_mean_s_p50},
};

// The median of sorted values (type 7, as quantile_sorted) that stays a number when the two
// order statistics are infinite (a TLC median of +infinity): x_lo when they are equal or
// frac = 0, +infinity when x_hi is.
double median_from(const QuantileRanks& q, double at_lo, double at_hi);

VariantSummary summarize_variant(const VariantCells& cells);

// The step every summary shares: the fractions and their Wilson intervals from s's counts
// (drivers, runs, stable, diverged, lane_exceed) and, when sdlp_runs = 0, the SDLP percentiles
// and bounds censored at censored_sdlp_ft.
void summarize_counts(VariantSummary& s, double censored_sdlp_ft);

// The /summary columns of a sweep, one entry per variant, with their intervals.
Summary to_summary(const std::vector<VariantSummary>& variants);

}  // namespace drivepop::analysis
