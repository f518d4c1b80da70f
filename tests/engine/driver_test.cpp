// Eq. 5's four regions, the threshold jump, and driver validation.
#include "drivepop/engine/driver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace drivepop::engine;

namespace {
Driver gated() {
  return Driver{0.6, 1.2, 0.5, 0.3, 0.5, 0.05, 0.1};
}
}  // namespace

TEST(Driver, GateRegionBothBelowThresholdsGivesZero) {
  const Driver d = gated();
  EXPECT_EQ(gated_correction(d, 0.49, 0.29), 0.0);
  EXPECT_EQ(gated_correction(d, -0.49, -0.29), 0.0);
}

TEST(Driver, GateRegionLateralOnly) {
  const Driver d = gated();
  EXPECT_DOUBLE_EQ(gated_correction(d, 0.8, 0.1), -0.6 * 0.8);
  EXPECT_DOUBLE_EQ(gated_correction(d, -0.8, -0.29), 0.6 * 0.8);
}

TEST(Driver, GateRegionYawOnly) {
  const Driver d = gated();
  EXPECT_DOUBLE_EQ(gated_correction(d, 0.2, 0.4), -1.2 * 0.4);
  EXPECT_DOUBLE_EQ(gated_correction(d, -0.49, -0.4), 1.2 * 0.4);
}

TEST(Driver, GateRegionBoth) {
  const Driver d = gated();
  EXPECT_DOUBLE_EQ(gated_correction(d, 0.7, -0.5), -0.6 * 0.7 + 1.2 * 0.5);
}

TEST(Driver, GateSwitchesWholeTermOnAtThreshold) {
  const Driver d = gated();
  // |e| >= y0 switches on (the thesis's ">="): a jump of k_y * y0, not a dead zone.
  EXPECT_DOUBLE_EQ(gated_correction(d, 0.5, 0.0), -0.6 * 0.5);
  EXPECT_EQ(gated_correction(d, std::nextafter(0.5, 0.0), 0.0), 0.0);
  EXPECT_DOUBLE_EQ(gated_correction(d, 0.0, -0.3), 1.2 * 0.3);
}

TEST(Driver, ZeroThresholdsGiveTheLinearDriver) {
  Driver d = gated();
  d.y0 = d.psi0 = 0.0;
  for (double e : {-1.0, -1e-9, 0.0, 0.3})
    for (double p : {-0.2, 0.0, 1e-12})
      EXPECT_DOUBLE_EQ(gated_correction(d, e, p), -d.k_y * e - d.k_psi * p);
}

TEST(Driver, ValidateNamesParameterValueAndRule) {
  Driver d = gated();
  d.tau = 0.0;
  try {
    validate(d);
    FAIL() << "tau = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "tau = 0 violates tau > 0");
  }
  d = gated();
  d.ms_y_m = -0.1;
  EXPECT_THROW(validate(d), std::invalid_argument);
  d = gated();
  d.k_y = std::numeric_limits<double>::quiet_NaN();
  try {
    validate(d);
    FAIL() << "NaN accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("k_y"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos);
  }
}
