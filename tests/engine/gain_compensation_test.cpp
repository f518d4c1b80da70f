// H(R) of eq. 26 against a numerical integration of eq. 23.
#include "drivepop/engine/gain_compensation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace drivepop::engine;

namespace {
// Eq. 23 with k_y = sigma_y = 1: 2 * integral_R^inf x^2 phi(x) dx, composite Simpson to x = 12.
double gated_ms_by_quadrature(double R) {
  const int n = 20000;
  const double b = 12.0, h = (b - R) / n;
  double s = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double x = R + i * h;
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    s += w * x * x * std::exp(-0.5 * x * x) / std::sqrt(2.0 * std::numbers::pi);
  }
  return 2.0 * s * h / 3.0;
}
}  // namespace

TEST(GainCompensation, MatchesNumericalIntegrationOfEq23) {
  for (double R : {0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0}) {
    const double M = gated_ms_by_quadrature(R);
    EXPECT_NEAR(gated_mean_square_fraction(R), M, 1e-10) << "R = " << R;
    EXPECT_NEAR(threshold_gain_factor(R), 1.0 / std::sqrt(M), 1e-9) << "R = " << R;
  }
}

TEST(GainCompensation, NoThresholdNoCompensationAndMonotone) {
  EXPECT_DOUBLE_EQ(threshold_gain_factor(0.0), 1.0);
  double prev = 1.0;
  for (double R = 0.1; R < 3.0; R += 0.1) {
    const double H = threshold_gain_factor(R);
    EXPECT_GT(H, prev);
    prev = H;
  }
  EXPECT_THROW(threshold_gain_factor(-0.1), std::invalid_argument);
}
