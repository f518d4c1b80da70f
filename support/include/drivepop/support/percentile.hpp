#pragma once
// The type-7 percentile (Hyndman and Fan): linear interpolation between the order statistics
// at rank h = p (n - 1), counted from 0.
#include <cstddef>
#include <span>

namespace drivepop::support {

struct PercentileRanks {
  std::size_t lo, hi;  // order statistics either side of h (hi = lo + 1, or lo at the end)
  double frac;         // h - lo
};

// n > 0 and 0 <= p <= 1, else std::invalid_argument.
PercentileRanks percentile_ranks(std::size_t n, double p);

// The type-7 percentile p of sorted values (ascending, not empty).
double percentile_sorted(std::span<const double> sorted, double p);

}  // namespace drivepop::support
