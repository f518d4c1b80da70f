// Statistical linearisation of the gates (engine/quasilinear.hpp) against what it must reduce
// to (a driver without thresholds) and against Monte Carlo for the thesis's threshold drivers.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "drivepop/engine/describing_function.hpp"
#include "drivepop/engine/quasilinear.hpp"
#include "drivepop/engine/stepper.hpp"
#include "table4_drivers.hpp"

using namespace drivepop::engine;
using drivepop::test::table4_drivers;

// Without thresholds the gates are linear: N = k, no distortion, and the result is the loop's
// own Lyapunov solution.
TEST(QuasiLinear, LinearDriverIsTheLyapunovSolution) {
  const Driver d{0.56, 1.31, 0.0, 0.0, 0.5, 0.0834, 0.2};
  const ClosedLoop loop(Vehicle::carson({}), d, Environment{}, SimulationOptions{});
  const QuasiLinearMoments q = stationary_quasilinear(loop);
  const StationaryMoments m = loop.stationary_continuous();
  EXPECT_DOUBLE_EQ(q.gain[0], d.k_y);
  EXPECT_DOUBLE_EQ(q.gain[1], d.k_psi);
  EXPECT_EQ(q.remnant_ms[0], 0.0);
  EXPECT_NEAR(q.moments.ms_delta_l, m.ms_delta_l, 1e-12 * m.ms_delta_l);
  EXPECT_NEAR(q.moments.ms_lat, m.ms_lat, 1e-12 * m.ms_lat);
  EXPECT_NEAR(q.moments.ms_yaw, m.ms_yaw, 1e-12 * m.ms_yaw);
}

// At the fixed point each gain is the random-input describing function at the rms the loop
// gives its input, and the remnant's variance is N (k - N) sigma^2.
TEST(QuasiLinear, FixedPointIsSelfConsistent) {
  const Driver d = table4_drivers()[0];
  const ClosedLoop loop(Vehicle::carson({}), d, Environment{}, SimulationOptions{});
  const QuasiLinearMoments q = stationary_quasilinear(loop);
  ASSERT_GT(q.sigma[0], 0.0);
  EXPECT_NEAR(q.gain[0], gated_gain_random_df(d.k_y, d.y0, q.sigma[0]), 1e-8);
  EXPECT_NEAR(q.gain[1], gated_gain_random_df(d.k_psi, d.psi0, q.sigma[1]), 1e-8);
  EXPECT_LT(q.gain[0], d.k_y);
  EXPECT_NEAR(q.remnant_ms[0], q.gain[0] * (d.k_y - q.gain[0]) * q.sigma[0] * q.sigma[0], 1e-8);
  EXPECT_GT(q.remnant_corr_s[0], 0.0);
}

// Table 4's threshold drivers on the default (calibrated) vehicle and gust: the linearised loop
// against Monte Carlo (batched kernel, double, 32 replicates of 250 s after 50 s, per driver).
// Tolerance on |ln(QL / MC)| of each mean square: 0.09 + 3 MC standard errors (of ln). 0.09 is
// the closure's approximation error as measured with 128 replicates (the first 32 are these;
// largest |ln| 0.079, model 5's MS y; docs/science/calibration.md), the continuous-vs-sampled
// loop's 0.5-1 % included. Plain linearisation (no remnant) is the known failure: it falls 5-52 %
// below Monte Carlo on MS delta_L; the test also asserts that the closure is better on every gated
// model.
TEST(QuasiLinear, AgreesWithMonteCarloForTable4Drivers) {
  const std::vector<Driver> ds = table4_drivers();
  const Vehicle v = Vehicle::carson({});
  const Environment env{};
  SimulationOptions so{};
  so.precision = Precision::kDouble;
  constexpr std::size_t kReplicates = 32;
  std::vector<Driver> runs;
  std::vector<RunKey> keys;
  for (std::size_t i = 0; i < ds.size(); ++i)
    for (std::size_t r = 0; r < kReplicates; ++r) {
      runs.push_back(ds[i]);
      keys.push_back({14, 0, i, r});
    }
  std::vector<RunMeasures> out(runs.size());
  default_kernel().run({v, env, so, runs, keys}, out);
  const auto n = static_cast<double>(kReplicates);
  for (std::size_t i = 0; i < ds.size(); ++i) {
    const ClosedLoop loop(v, ds[i], env, so);
    const QuasiLinearMoments q = stationary_quasilinear(loop);
    QuasiLinearOptions plain;
    plain.remnant = false;
    const QuasiLinearMoments p = stationary_quasilinear(loop, plain);
    std::array<double, 4> mc{}, mc2{};
    for (std::size_t r = 0; r < kReplicates; ++r) {
      const RunMeasures& m = out[i * kReplicates + r];
      ASSERT_FALSE(m.diverged);
      const std::array<double, 4> x = {m.ms_delta_l, m.ms_steer_lp, m.ms_lat, m.ms_yaw};
      for (std::size_t k = 0; k < 4; ++k) {
        mc[k] += x[k] / n;
        mc2[k] += x[k] * x[k] / n;
      }
    }
    const std::array<double, 4> ql = {q.moments.ms_delta_l, q.moments.ms_steer_lp, q.moments.ms_lat,
                                      q.moments.ms_yaw};
    const std::array<double, 4> pl = {p.moments.ms_delta_l, p.moments.ms_steer_lp, p.moments.ms_lat,
                                      p.moments.ms_yaw};
    const std::array<const char*, 4> names = {"ms_delta_l", "ms_steer_lp", "ms_lat", "ms_yaw"};
    std::printf("model %2zu (ln QL/MC, ln plain/MC, se of ln):", i + 1);
    for (std::size_t k = 0; k < 4; ++k) {
      const double se_ln = std::sqrt((mc2[k] - mc[k] * mc[k]) / (n - 1)) / mc[k];
      const double e_ql = std::log(ql[k] / mc[k]), e_pl = std::log(pl[k] / mc[k]);
      std::printf("  %+.3f %+.3f %.3f", e_ql, e_pl, se_ln);
      EXPECT_LE(std::abs(e_ql), 0.09 + 3 * se_ln) << "model " << i + 1 << " " << names[k];
    }
    std::printf("\n");
    if (ds[i].y0 > 0) {
      EXPECT_LT(std::abs(std::log(ql[0] / mc[0])), std::abs(std::log(pl[0] / mc[0])))
          << "model " << i + 1;
    }
  }
}
