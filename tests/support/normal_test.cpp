#include "drivepop/support/normal.hpp"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>
#include <boost/math/special_functions/erf.hpp>

namespace drivepop::support {
namespace {

TEST(Normal, CdfAtKnownPoints) {
  EXPECT_EQ(normal_cdf(0.0), 0.5);
  // Phi(1.959963984540054) = 0.975 (the 97.5 % point of every table).
  EXPECT_NEAR(normal_cdf(1.959963984540054), 0.975, 1e-15);
  EXPECT_NEAR(normal_cdf(-1.0), 0.15865525393145705, 1e-16);
}

TEST(Normal, UpperTailKeepsItsDigits) {
  // 1 - Phi(10) = 7.6198530241605e-24: the complement computed as 1 - cdf would be 0.
  EXPECT_NEAR(normal_sf(10.0) / 7.6198530241604696e-24, 1.0, 1e-13);
  EXPECT_EQ(normal_sf(1.5), normal_cdf(-1.5));
}

TEST(Normal, QuantileInvertsTheCdf) {
  for (double p : {1e-300, 1e-12, 0.025, 0.3, 0.5, 0.7, 0.975, 1.0 - 1e-12}) {
    const double z = normal_quantile(p);
    EXPECT_NEAR(normal_cdf(z) / p, 1.0, 1e-12) << p;
  }
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-15);
}

TEST(Normal, MatchesTheErfcFormulasBitForBit) {
  // The formulas the copies in population/ and analysis/ used before they came here: the
  // fitted and sampled values depend on these last bits.
  constexpr double kSqrt2 = 1.4142135623730950488;
  for (double z : {-37.5, -8.25, -1.0, -0.1, 0.3, 2.0, 6.5}) {
    EXPECT_EQ(normal_cdf(z), 0.5 * boost::math::erfc(-z / kSqrt2)) << z;
    EXPECT_EQ(normal_sf(z), 0.5 * boost::math::erfc(z / kSqrt2)) << z;
  }
  for (double p : {1e-200, 0.001, 0.2, 0.6, 0.999}) {
    EXPECT_EQ(normal_quantile(p), -kSqrt2 * boost::math::erfc_inv(2.0 * p)) << p;
  }
}

TEST(Normal, RefusesProbabilitiesOutsideTheOpenInterval) {
  EXPECT_THROW(normal_quantile(0.0), std::exception);
  EXPECT_THROW(normal_quantile(1.5), std::exception);
}

}  // namespace
}  // namespace drivepop::support
