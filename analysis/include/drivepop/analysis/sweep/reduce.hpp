#pragma once
// The reduction of a sweep to its per-variant summary (docs/guide/sweeps.md), in bounded memory:
// * counts (drivers, runs, stable, diverged, lane exceedances, SDLP runs) are integer partials
//   of a block of cells; they merge exactly, associatively and commutatively (operator+=), so
//   blocks reduced by any thread or MPI rank in any order give the same totals;
// * the SDLP percentiles and their order-statistic intervals are exact: OrderStatistics finds
//   the few order statistics they need by streaming the values in passes (over the written
//   /runs), refining a histogram of the values' bit patterns, never holding more than `cap`
//   values. The result is the same bits as sorting all values (summarize_variant(cells)).

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/summary.hpp"
#include "drivepop/engine/measures.hpp"

namespace drivepop::analysis {

// Integer partials of a set of cells of one variant.
struct VariantCounts {
  std::uint64_t drivers = 0;      // (driver) rows counted for the stable fraction
  std::uint64_t runs = 0;         // run cells
  std::uint64_t stable = 0;       // drivers with lin_max_real < 0
  std::uint64_t diverged = 0;     // runs that diverged
  std::uint64_t sdlp_runs = 0;    // non-diverged runs with a finite SDLP
  std::uint64_t lane_exceed = 0;  // runs with lane_exceed_frac > 0 or diverged
  std::uint64_t unadapted = 0;    // drivers the adaptation rule could not adapt

  static constexpr std::size_t kFields = 7;
  std::array<std::int64_t, kFields> to_array() const;
  static VariantCounts from_array(std::span<const std::int64_t> a);

  VariantCounts& operator+=(const VariantCounts& o);
  bool operator==(const VariantCounts&) const = default;
};

// The partial of one block: runs (drivers x replicates), one linear row per driver and, when
// not empty, one adapted flag per driver (0: not adapted).
VariantCounts count_cells(std::span<const engine::RunMeasures> runs,
                          std::span<const LinearStabilityRow> linear,
                          std::span<const std::uint8_t> adapted = {});

// Whether a run's SDLP enters the percentiles (not diverged, finite).
inline bool sdlp_counts(const engine::RunMeasures& m) {
  return !m.diverged && std::isfinite(m.sdlp);
}

// Exact order statistics of n values in bounded memory. Usage:
//   OrderStatistics os(n, {rank, ...});
//   while (!os.done()) { for (chunk : all n values, any order) os.feed(chunk); os.end_pass(); }
//   os.value(rank)
// Each pass either collects the values of the histogram bin that holds a wanted rank (once at
// most `cap` values are left in it) or refines that bin's histogram by the next 16 bits of the
// values' order-preserving bit pattern; at most 4 passes (after 64 bits the value is known), 1 when
// n <= cap. Memory: a 2^16-bin histogram per wanted rank plus `cap` values. The histograms are sums
// of counts, mergeable across ranks; here the passes run where the file is (one process).
class OrderStatistics {
 public:
  static constexpr std::size_t kDefaultCap = std::size_t{1} << 18;

  OrderStatistics(std::uint64_t n, std::vector<std::uint64_t> ranks, std::size_t cap = kDefaultCap);
  bool done() const noexcept { return groups_.empty(); }
  void feed(std::span<const double> values);  // NaN values are not allowed
  void end_pass();                            // throws if fewer or more than n values were fed
  double value(std::uint64_t rank) const;     // a rank given to the constructor
  int passes() const noexcept { return passes_; }

 private:
  struct Group {  // the values whose top `bits` bits of the key equal `prefix`
    std::uint64_t prefix = 0;
    int bits = 0;
    std::uint64_t below = 0;  // values with a smaller key (outside the group)
    std::uint64_t count = 0;  // values in the group
    bool collect = false;
    std::vector<std::uint64_t> hist;
    std::vector<double> values;
  };
  std::uint64_t n_ = 0, fed_ = 0;
  std::size_t cap_;
  std::vector<std::uint64_t> ranks_;
  std::vector<double> found_;
  std::vector<Group> groups_;
  int passes_ = 0;
};

// Feeds every SDLP value of a variant that enters the percentiles, in chunks, to a sink; it is
// called once per pass.
using SdlpSource = std::function<void(const std::function<void(std::span<const double>)>& sink)>;

// The summary of a variant from its merged counts and a source of its SDLP values (exact;
// equal to summarize_variant(cells) over the same cells). censored_sdlp_ft: as VariantCells.
VariantSummary summarize_variant(const VariantCounts& counts, const SdlpSource& sdlp,
                                 double censored_sdlp_ft,
                                 std::size_t cap = OrderStatistics::kDefaultCap);

// The medians of kFieldMedians from a source of each one's values over the same runs as the
// SDLP percentiles (not diverged, finite SDLP) that are not NaN (a measure the file predates);
// exact, equal to summarize_variant(cells)'s; one counting pass, then OrderStatistics' passes.
// 0 when no value is left (s.sdlp_runs = 0: no value is read).
using MeasureSource = std::function<SdlpSource(const FieldMedian&)>;
void summarize_field_medians(VariantSummary& s, const MeasureSource& source,
                             std::size_t cap = OrderStatistics::kDefaultCap);

}  // namespace drivepop::analysis
