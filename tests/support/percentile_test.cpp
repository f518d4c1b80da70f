#include "drivepop/support/percentile.hpp"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace drivepop::support {
namespace {

TEST(Percentile, InterpolatesBetweenOrderStatistics) {
  const std::vector<double> v = {1.0, 2.0, 4.0, 8.0, 16.0};
  EXPECT_EQ(percentile_sorted(v, 0.0), 1.0);
  EXPECT_EQ(percentile_sorted(v, 1.0), 16.0);
  EXPECT_EQ(percentile_sorted(v, 0.5), 4.0);
  // h = 0.3 * 4 = 1.2: 2 + 0.2 (4 - 2).
  EXPECT_DOUBLE_EQ(percentile_sorted(v, 0.3), 2.4);
  // R's quantile(c(1, 2, 4, 8, 16), 0.9, type = 7) = 12.8.
  EXPECT_DOUBLE_EQ(percentile_sorted(v, 0.9), 12.8);
}

TEST(Percentile, RanksAtTheEnds) {
  const PercentileRanks r = percentile_ranks(5, 1.0);
  EXPECT_EQ(r.lo, 4u);
  EXPECT_EQ(r.hi, 4u);
  EXPECT_EQ(r.frac, 0.0);
  const PercentileRanks one = percentile_ranks(1, 0.7);
  EXPECT_EQ(one.lo, 0u);
  EXPECT_EQ(one.hi, 0u);
}

TEST(Percentile, RefusesNoValuesAndProbabilitiesOutsideTheUnitInterval) {
  EXPECT_THROW(percentile_ranks(0, 0.5), std::invalid_argument);
  EXPECT_THROW(percentile_ranks(3, -0.1), std::invalid_argument);
  EXPECT_THROW(percentile_ranks(3, 1.1), std::invalid_argument);
  EXPECT_THROW(percentile_sorted({}, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace drivepop::support
