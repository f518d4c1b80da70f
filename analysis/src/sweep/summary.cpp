#include "drivepop/analysis/sweep/summary.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/normal.hpp>

#include "drivepop/support/format.hpp"
#include "drivepop/support/percentile.hpp"

namespace drivepop::analysis {
namespace {

void check_level(double level, const char* fn) {
  if (!(level > 0.0 && level < 1.0))
    throw std::invalid_argument(std::string(fn) + ": level = " + support::shortest(level) +
                                " violates 0 < level < 1");
}

}  // namespace

Bounds wilson_interval(std::size_t k, std::size_t n, double level) {
  check_level(level, "wilson_interval");
  if (n == 0 || k > n)
    throw std::invalid_argument("wilson_interval: k = " + std::to_string(k) +
                                ", n = " + std::to_string(n) + " violates 0 <= k <= n, n > 0");
  const double z = boost::math::quantile(boost::math::normal(), 0.5 + 0.5 * level);
  const double nn = static_cast<double>(n), p = static_cast<double>(k) / nn, z2 = z * z;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z / (1 + z2 / nn) * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  Bounds b{std::max(0.0, centre - half), std::min(1.0, centre + half)};
  if (k == 0) b.low = 0.0;  // exact at the edges (no rounding below 0 or above 1)
  if (k == n) b.high = 1.0;
  return b;
}

QuantileRanks quantile_ranks(std::size_t n, double p) {
  if (n == 0) throw std::invalid_argument("quantile_ranks: no values");
  if (!(p >= 0.0 && p <= 1.0))
    throw std::invalid_argument("quantile_ranks: p = " + support::shortest(p) +
                                " violates 0 <= p <= 1");
  const support::PercentileRanks r = support::percentile_ranks(n, p);
  return {r.lo, r.hi, r.frac};
}

double quantile_sorted(std::span<const double> sorted, double p) {
  if (sorted.empty()) throw std::invalid_argument("quantile_sorted: no values");
  quantile_ranks(sorted.size(), p);  // this function's errors
  return support::percentile_sorted(sorted, p);
}

double quantile_from(const QuantileRanks& q, double at_lo, double at_hi) {
  return at_lo + q.frac * (at_hi - at_lo);
}

double median_from(const QuantileRanks& q, double at_lo, double at_hi) {
  if (at_lo == at_hi || q.frac == 0.0) return at_lo;
  if (std::isinf(at_hi)) return at_hi;
  return quantile_from(q, at_lo, at_hi);
}

IntervalRanks quantile_interval_ranks(std::size_t n, double p, double level) {
  check_level(level, "quantile_interval_ranks");
  if (n == 0) throw std::invalid_argument("quantile_interval_ranks: no values");
  if (!(p > 0.0 && p < 1.0))
    throw std::invalid_argument("quantile_interval_ranks: p = " + support::shortest(p) +
                                " violates 0 < p < 1");
  const boost::math::binomial_distribution<double> bin(static_cast<double>(n), p);
  const double alpha = 0.5 * (1.0 - level);
  // Ranks are 1-based: P(X_(l) <= q) = P(B >= l), P(X_(u) >= q) = P(B <= u - 1). Both
  // predicates are monotone in the rank: binary search for the first rank where each fails
  // (l) or holds (u).
  auto cdf = [&](std::size_t k) { return boost::math::cdf(bin, static_cast<double>(k)); };
  auto first = [n](auto pred) {  // smallest r in [1, n + 1) with pred(r), n + 1 if none
    std::size_t lo = 1, hi = n + 1;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (pred(mid))
        hi = mid;
      else
        lo = mid + 1;
    }
    return lo;
  };
  std::size_t l = first([&](std::size_t r) { return cdf(r - 1) > alpha; }) - 1;
  std::size_t u = first([&](std::size_t r) { return cdf(r - 1) >= 1.0 - alpha; });
  l = std::clamp<std::size_t>(l, 1, n);
  u = std::clamp<std::size_t>(u, 1, n);
  return {l - 1, u - 1};
}

Bounds quantile_interval_sorted(std::span<const double> sorted, double p, double level) {
  if (sorted.empty()) throw std::invalid_argument("quantile_interval_sorted: no values");
  const IntervalRanks r = quantile_interval_ranks(sorted.size(), p, level);
  return {sorted[r.low], sorted[r.high]};
}

void summarize_counts(VariantSummary& s, double censored_sdlp_ft) {
  s.stable_fraction = static_cast<double>(s.stable) / static_cast<double>(s.drivers);
  s.diverged_fraction = static_cast<double>(s.diverged) / static_cast<double>(s.runs);
  s.lane_exceed_prob = static_cast<double>(s.lane_exceed) / static_cast<double>(s.runs);
  s.stable_ci = wilson_interval(s.stable, s.drivers);
  s.diverged_ci = wilson_interval(s.diverged, s.runs);
  s.lane_exceed_ci = wilson_interval(s.lane_exceed, s.runs);
  if (s.sdlp_runs == 0) {
    s.sdlp_p50 = s.sdlp_p95 = censored_sdlp_ft;
    s.sdlp_p50_ci = s.sdlp_p95_ci = {censored_sdlp_ft, censored_sdlp_ft};
  }
}

VariantSummary summarize_variant(const VariantCells& c) {
  VariantSummary s;
  s.drivers = c.linear.size();
  s.runs = c.runs.size();
  if (s.drivers == 0 || s.runs == 0)
    throw std::invalid_argument("summarize_variant: a variant needs drivers and runs");
  for (const auto& l : c.linear) s.stable += l.max_real < 0.0;  // NaN counts as not stable
  std::vector<double> sdlp;
  sdlp.reserve(s.runs);
  for (const auto& m : c.runs) {
    const bool ok = !m.diverged && std::isfinite(m.sdlp);
    s.diverged += m.diverged;
    s.lane_exceed += m.diverged || m.lane_exceed_frac > 0.0;
    if (ok) sdlp.push_back(m.sdlp);
  }
  s.sdlp_runs = sdlp.size();
  summarize_counts(s, c.censored_sdlp_ft);
  if (!sdlp.empty()) {
    std::sort(sdlp.begin(), sdlp.end());
    s.sdlp_p50 = quantile_sorted(sdlp, 0.50);
    s.sdlp_p95 = quantile_sorted(sdlp, 0.95);
    s.sdlp_p50_ci = quantile_interval_sorted(sdlp, 0.50);
    s.sdlp_p95_ci = quantile_interval_sorted(sdlp, 0.95);
    std::vector<double> v;
    for (const FieldMedian& f : kFieldMedians) {
      v.clear();
      for (const auto& m : c.runs)
        if (!m.diverged && std::isfinite(m.sdlp) && !std::isnan(m.*f.member))
          v.push_back(m.*f.member);
      if (v.empty()) continue;  // not measured (a file from before the measure): 0
      std::sort(v.begin(), v.end());
      const QuantileRanks q = quantile_ranks(v.size(), 0.50);
      s.*f.median = median_from(q, v[q.lo], v[q.hi]);
    }
  }
  return s;
}

Summary to_summary(const std::vector<VariantSummary>& variants) {
  Summary out;
  auto push = [](SummaryColumn& col, double v, Bounds b) {
    col.value.push_back(v);
    col.ci_low.push_back(b.low);
    col.ci_high.push_back(b.high);
  };
  for (const auto& s : variants) {
    push(out.stable_fraction, s.stable_fraction, s.stable_ci);
    push(out.diverged_fraction, s.diverged_fraction, s.diverged_ci);
    push(out.sdlp_p50, s.sdlp_p50, s.sdlp_p50_ci);
    push(out.sdlp_p95, s.sdlp_p95, s.sdlp_p95_ci);
    push(out.lane_exceed_prob, s.lane_exceed_prob, s.lane_exceed_ci);
    out.srr_p50.value.push_back(s.srr_p50);
    out.tlc_p50.value.push_back(s.tlc_p50);
    out.tlc_below_1s_frac_p50.value.push_back(s.tlc_below_1s_frac_p50);
    out.lane_departures_p50.value.push_back(s.lane_departures_p50);
    out.lane_departure_mean_s_p50.value.push_back(s.lane_departure_mean_s_p50);
  }
  return out;
}

}  // namespace drivepop::analysis
