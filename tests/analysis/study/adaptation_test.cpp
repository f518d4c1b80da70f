// Driver adaptation rules: the kept characteristic is met, fixed and the reference vehicle
// leave the driver untouched, an unadaptable driver is flagged and kept.
#include "drivepop/analysis/study/adaptation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "drivepop/engine/stability.hpp"

using namespace drivepop;
using analysis::study::AdaptationRule;

namespace {

engine::Driver subject1() {
  return {0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};
}

engine::Vehicle carson(double gain_scale, double speed = 80.67) {
  engine::CarsonParams p;
  p.gain_scale = gain_scale;
  p.speed_ft_per_s = speed;
  return engine::Vehicle::carson(p);
}

}  // namespace

TEST(Adaptation, ParsesRuleNamesAndRefusesOthersByKey) {
  EXPECT_EQ(analysis::study::parse_adaptation("fixed"), AdaptationRule::kFixed);
  EXPECT_EQ(analysis::study::parse_adaptation("crossover"), AdaptationRule::kCrossover);
  EXPECT_EQ(analysis::study::parse_adaptation("natural_frequency"),
            AdaptationRule::kNaturalFrequency);
  for (const auto& name : analysis::study::adaptation_rule_names())
    EXPECT_EQ(analysis::study::to_string(analysis::study::parse_adaptation(name)), name);
  try {
    (void)analysis::study::parse_adaptation("retune");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("population.adaptation = \"retune\""), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("crossover"), std::string::npos);
  }
}

TEST(Adaptation, CrossoverIsWhereTheLoopGainIsOne) {
  const engine::Vehicle v = carson(1e-3);
  const double wc = analysis::study::crossover_frequency(v, subject1());
  ASSERT_TRUE(std::isfinite(wc));
  EXPECT_NEAR(analysis::study::loop_gain_magnitude(v, subject1(), wc), 1.0, 1e-9);
  EXPECT_LT(analysis::study::loop_gain_magnitude(v, subject1(), 1.1 * wc), 1.0);
  EXPECT_GT(analysis::study::loop_gain_magnitude(v, subject1(), 0.9 * wc), 1.0);
}

TEST(Adaptation, CrossoverOnAPlantTwiceAsSensitiveHalvesTheGains) {
  // Y/D = k/s^2: L scales with k, so the crossover is kept with g = k_ref / k exactly.
  engine::DoubleIntegratorParams p;
  const engine::Vehicle ref = engine::Vehicle::double_integrator(p);
  p.k_ft_per_s2_per_deg *= 2.0;
  const engine::Vehicle var = engine::Vehicle::double_integrator(p);
  const engine::Driver d = subject1();
  const double wc = analysis::study::adaptation_characteristic(AdaptationRule::kCrossover, ref, d);
  const analysis::study::Adapted a =
      analysis::study::adapt_driver(AdaptationRule::kCrossover, ref, var, d, wc);
  ASSERT_TRUE(a.adapted);
  EXPECT_NEAR(a.gain_factor, 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(a.driver.k_y, d.k_y * a.gain_factor);
  EXPECT_DOUBLE_EQ(a.driver.k_psi, d.k_psi * a.gain_factor);
  EXPECT_EQ(a.driver.y0, d.y0);
  EXPECT_EQ(a.driver.tau, d.tau);
  EXPECT_NEAR(analysis::study::crossover_frequency(var, a.driver), wc, 1e-9 * wc);
}

TEST(Adaptation, CrossoverKeptOnTheThesisVehicleAtHigherGain) {
  // gain_scale multiplies the whole transfer function of eq. 27, so keeping the crossover
  // means g = gain_scale_ref / gain_scale_variant and the adapted loop is the reference loop.
  const engine::Vehicle ref = carson(1e-3);
  const engine::Driver d = subject1();
  ASSERT_LT(engine::linear_stability(ref, d).max_real, 0.0);
  // The first of these gains on which the sampled driver is unstable.
  double gs = 0.0;
  for (double f : {2.5, 4.0, 6.0, 10.0, 16.0, 25.0})
    if (engine::linear_stability(carson(f * 1e-3), d).max_real > 0.0) {
      gs = f * 1e-3;
      break;
    }
  ASSERT_GT(gs, 0.0) << "subject 1 stays stable up to 25x the reference gain";
  const engine::Vehicle var = carson(gs);
  const double wc = analysis::study::crossover_frequency(ref, d);
  const analysis::study::Adapted a =
      analysis::study::adapt_driver(AdaptationRule::kCrossover, ref, var, d, wc);
  ASSERT_TRUE(a.adapted);
  EXPECT_NEAR(a.gain_factor, 1e-3 / gs, 1e-9);
  EXPECT_NEAR(analysis::study::crossover_frequency(var, a.driver), wc, 1e-8 * wc);
  EXPECT_NEAR(engine::linear_stability(var, a.driver).max_real,
              engine::linear_stability(ref, d).max_real, 1e-8);
  EXPECT_LT(engine::linear_stability(var, a.driver).max_real, 0.0);
}

TEST(Adaptation, NaturalFrequencyIsKept) {
  const engine::Vehicle ref = carson(1e-3), var = carson(1e-3, 120.0);
  const engine::Driver d = subject1();
  const double wn =
      analysis::study::adaptation_characteristic(AdaptationRule::kNaturalFrequency, ref, d);
  EXPECT_DOUBLE_EQ(wn, engine::linear_stability(ref, d).freq_rad_per_s);
  const analysis::study::Adapted a =
      analysis::study::adapt_driver(AdaptationRule::kNaturalFrequency, ref, var, d, wn);
  ASSERT_TRUE(a.adapted);
  EXPECT_NE(a.gain_factor, 1.0);
  EXPECT_NEAR(engine::linear_stability(var, a.driver).freq_rad_per_s, wn, 1e-5 * wn);
}

TEST(Adaptation, FixedAndTheReferenceVehicleKeepTheSampledDriverExactly) {
  const engine::Vehicle ref = carson(1e-3), same = carson(1e-3), var = carson(2e-3);
  const engine::Driver d = subject1();
  for (AdaptationRule r : {AdaptationRule::kCrossover, AdaptationRule::kNaturalFrequency}) {
    const double c = analysis::study::adaptation_characteristic(r, ref, d);
    const analysis::study::Adapted a = analysis::study::adapt_driver(r, ref, same, d, c);
    EXPECT_TRUE(a.adapted);
    EXPECT_EQ(a.gain_factor, 1.0);
    EXPECT_EQ(a.driver.k_y, d.k_y);
  }
  const analysis::study::Adapted f =
      analysis::study::adapt_driver(AdaptationRule::kFixed, ref, var, d, NAN);
  EXPECT_TRUE(f.adapted);
  EXPECT_EQ(f.gain_factor, 1.0);
  EXPECT_EQ(f.driver.k_psi, d.k_psi);
}

TEST(Adaptation, ADriverWithoutFeedbackIsFlaggedAndKept) {
  const engine::Vehicle ref = carson(1e-3), var = carson(2e-3);
  engine::Driver d = subject1();
  d.k_y = d.k_psi = 0.0;
  const double wc = analysis::study::crossover_frequency(ref, d);
  EXPECT_TRUE(std::isnan(wc));
  const analysis::study::Adapted a =
      analysis::study::adapt_driver(AdaptationRule::kCrossover, ref, var, d, wc);
  EXPECT_FALSE(a.adapted);
  EXPECT_EQ(a.gain_factor, 1.0);
  EXPECT_EQ(a.driver.k_y, 0.0);
}
