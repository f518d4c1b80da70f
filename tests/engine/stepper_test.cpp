// The stepper against the Lyapunov steady state, eq. 9 from a simulated impulse response,
// divergence handling and reproducibility.
#include "drivepop/engine/stepper.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/stability.hpp"

using namespace drivepop::engine;

namespace {

struct StepperCase {
  const char* name;
  Vehicle vehicle;
  Driver driver;
  Environment env;
};

std::vector<StepperCase> linear_cases() {
  std::vector<StepperCase> cs;
  Environment gust_only;
  gust_only.gust.ms = 0.165;
  gust_only.gust.corner_rad_per_s = 1.86;
  cs.push_back({"thesis subject 1, make-work + gust", thesis_vehicle(),
                Driver{0.48, 1.0, 0, 0, 0.5, 0.0552, 0.0}, gust_only});
  Environment all;
  all.gust.ms = 0.3;
  all.gust.corner_rad_per_s = 1.0;
  CarsonParams fast;
  fast.speed_ft_per_s = 60.0;
  cs.push_back({"carson 60 ft/s, all three processes", Vehicle::carson(fast),
                Driver{0.6, 1.2, 0, 0, 0.3, 0.1, 0.2}, all});
  Environment mw_only;
  mw_only.gust.kind = GustKind::kNone;
  cs.push_back({"bicycle, make-work + drift only", Vehicle::bicycle(BicycleParams{}),
                Driver{0.3, 0.9, 0, 0, 0.4, 0.08, 0.1}, mw_only});
  Environment gust2;
  gust2.gust.ms = 0.2;
  gust2.gust.corner_rad_per_s = 3.0;
  cs.push_back({"double integrator, gust only", Vehicle::double_integrator({0.5, 1.17}),
                Driver{0.5, 0.8, 0, 0, 0.5, 0.0, 0.0}, gust2});
  // The other gust spectra and entries (the batched kernel's general step; two gust states).
  Environment band_slip;
  band_slip.gust.spectrum = GustSpectrum::kBandPass;
  band_slip.gust.entry = GustEntry::kSideSlip;
  band_slip.gust.ms = 0.04;
  band_slip.gust.corner_rad_per_s = 1.0;
  cs.push_back({"thesis subject 1, band-pass side slip", thesis_vehicle(),
                Driver{0.48, 1.0, 0, 0, 0.5, 0.0552, 0.1}, band_slip});
  Environment second_force;
  second_force.gust.spectrum = GustSpectrum::kSecondOrder;
  second_force.gust.entry = GustEntry::kLateralForce;
  second_force.gust.ms = 0.05;
  second_force.gust.corner_rad_per_s = 2.0;
  second_force.gust.damping = 0.5;
  cs.push_back({"bicycle, second-order lateral force", Vehicle::bicycle(BicycleParams{}),
                Driver{0.3, 0.9, 0, 0, 0.4, 0.08, 0.1}, second_force});
  Environment first_slip;
  first_slip.gust.entry = GustEntry::kSideSlip;
  first_slip.gust.ms = 0.05;
  first_slip.gust.corner_rad_per_s = 3.0;
  cs.push_back({"double integrator, first-order side slip", Vehicle::double_integrator({0.5, 1.17}),
                Driver{0.5, 0.8, 0, 0, 0.5, 0.02, 0.0}, first_slip});
  return cs;
}

struct Stat {
  double mean, se;
};

template <class F>
Stat over_replicates(const std::vector<RunMeasures>& runs, F f) {
  double s = 0, s2 = 0;
  for (const auto& r : runs) s += f(r);
  const double n = static_cast<double>(runs.size()), m = s / n;
  for (const auto& r : runs) s2 += (f(r) - m) * (f(r) - m);
  return {m, std::sqrt(s2 / (n - 1) / n)};
}

}  // namespace

// docs/science/model.md: for a linear driver the Monte Carlo mean squares agree with the discrete
// Lyapunov equation of the sampled loop (their exact reference) within 3 standard errors, and
// with the continuous Lyapunov steady state within 5 % (the sampling's own bias is < 3 %); for
// the scalar reference kernel and the default (batched) kernel alike.
TEST(Stepper, MonteCarloMeanSquaresMatchLyapunov) {
  SimulationOptions so;  // dt 0.01 s, warm-up 50 s, window 250 s
  const int R = 96;
  for (const auto& c : linear_cases()) {
    const ClosedLoop loop(c.vehicle, c.driver, c.env, so);
    std::vector<RunKey> keys;
    for (int r = 0; r < R; ++r) keys.push_back({7, 0, 0, static_cast<std::uint64_t>(r)});
    std::vector<RunMeasures> scalar_runs(keys.size()), batched_runs(keys.size());
    ScalarKernel().run(loop, keys, scalar_runs);
    const std::vector<Driver> drivers(keys.size(), c.driver);
    default_kernel().run({c.vehicle, c.env, so, drivers, keys}, batched_runs);
    const StationaryMoments cont = loop.stationary_continuous();
    const StationaryMoments disc = loop.stationary_discrete();
    struct Q {
      const char* what;
      double (*get)(const RunMeasures&);
      double cont, disc;
    };
    const Q qs[] = {
        {"ms_lat", [](const RunMeasures& m) { return m.ms_lat; }, cont.ms_lat, disc.ms_lat},
        {"ms_yaw", [](const RunMeasures& m) { return m.ms_yaw; }, cont.ms_yaw, disc.ms_yaw},
        {"ms_delta_l", [](const RunMeasures& m) { return m.ms_delta_l; }, cont.ms_delta_l,
         disc.ms_delta_l},
        {"ms_steer", [](const RunMeasures& m) { return m.ms_steer; }, cont.ms_steer, disc.ms_steer},
        {"ms_steer_lp", [](const RunMeasures& m) { return m.ms_steer_lp; }, cont.ms_steer_lp,
         disc.ms_steer_lp},
        {"ms_steer_hp", [](const RunMeasures& m) { return m.ms_steer_hp; }, cont.ms_steer_hp,
         disc.ms_steer_hp},
    };
    for (const auto* kernel_runs : {&scalar_runs, &batched_runs})
      for (const auto& q : qs) {
        const Stat s = over_replicates(*kernel_runs, q.get);
        SCOPED_TRACE(std::string(c.name) + " " + q.what +
                     (kernel_runs == &scalar_runs ? " scalar" : " batched"));
        // The exact reference of the sampled loop is the discrete Lyapunov value: the Monte
        // Carlo mean is tested against it. The continuous value is not the mean's reference
        // (the sampled loop sits up to 3 % above it), so it is only bounded: the deterministic
        // gap discrete/continuous below 3 %, and the mean within 5 %.
        EXPECT_LT(std::abs(s.mean - q.disc), 3.0 * s.se) << s.mean << " vs discrete " << q.disc;
        EXPECT_LT(std::abs(q.disc / q.cont - 1.0), 0.03) << q.disc << " vs continuous " << q.cont;
        EXPECT_LT(std::abs(s.mean / q.cont - 1.0), 0.05) << s.mean << " vs " << q.cont;
      }
    for (const auto& r : scalar_runs) ASSERT_FALSE(r.diverged);
    for (const auto& r : batched_runs) ASSERT_FALSE(r.diverged);
  }
}

// Eq. 9: Y/N = k / (s^2 + k k1 k_psi s + k k_y), w_n = sqrt(k k_y), zeta = k1 sqrt(k) k_psi /
// (2 sqrt(k_y)), for the simplified plant of eqs. 7-8 without lag.
TEST(Stepper, Eq9FromEigenvaluesAndImpulseResponse) {
  const double k = 0.5, k1 = 1.17, k_y = 0.5, k_psi = 0.3;
  const double wn = std::sqrt(k * k_y), zeta = k1 * std::sqrt(k) * k_psi / (2.0 * std::sqrt(k_y));
  const Vehicle v = Vehicle::double_integrator({k, k1});
  const LinearStability s = stability_of(linear_loop_matrix(v, k_y, k_psi, 0.0));
  EXPECT_NEAR(s.freq_rad_per_s, wn, 1e-12);
  EXPECT_NEAR(s.damping, zeta, 1e-12);
  EXPECT_NEAR(s.max_real, -zeta * wn, 1e-12);

  // Impulse of the disturbance N: y'(0+) = k. A 1 ms lag and 1 ms steps perturb eq. 9's
  // loop by about (tau + dt/2) * wn ~ 1e-3 in phase, so 1 % tolerances are generous.
  SimulationOptions so;
  so.dt_s = 0.001;
  so.warmup_s = 0.0;
  so.duration_s = 60.0;
  Environment env;
  env.gust.kind = GustKind::kNone;
  const ClosedLoop loop(v, Driver{k_y, k_psi, 0, 0, 1e-3, 0, 0}, env, so);
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(loop.states());
  x0(1) = k;
  HistoryBuffer h;
  RunOptions ro;
  ro.noise = false;
  ro.initial_state = x0;
  ro.history = &h;
  simulate_run(loop, RunKey{}, ro);
  std::vector<double> tp, yp;  // positive peaks
  for (std::size_t i = 1; i + 1 < h.y.size(); ++i)
    if (h.y[i] > h.y[i - 1] && h.y[i] >= h.y[i + 1] && h.y[i] > 0) {
      tp.push_back(h.t[i]);
      yp.push_back(h.y[i]);
    }
  ASSERT_GE(tp.size(), 3u);
  const double Td = (tp[2] - tp[0]) / 2.0;
  const double dec = std::log(yp[0] / yp[2]) / 2.0;
  const double zeta_sim = dec / std::sqrt(4.0 * std::numbers::pi * std::numbers::pi + dec * dec);
  const double wn_sim = 2.0 * std::numbers::pi / (Td * std::sqrt(1.0 - zeta_sim * zeta_sim));
  EXPECT_NEAR(wn_sim / wn, 1.0, 0.01);
  EXPECT_NEAR(zeta_sim / zeta, 1.0, 0.01);
}

TEST(Stepper, UnstableLoopIsFlaggedNotCrashedAndHasNoNumbers) {
  CarsonParams literal;
  literal.gain_scale = 1.0;  // eq. 27 read literally: violently unstable with Table 2 gains
  const Vehicle v = Vehicle::carson(literal);
  const Driver d{0.48, 1.0, 0, 0, 0.5, 0.0552, 0.0};
  EXPECT_GT(linear_stability(v, d).max_real, 5.0);
  const ClosedLoop loop(v, d, Environment{}, SimulationOptions{});
  const RunMeasures m = simulate_run(loop, RunKey{1, 0, 0, 0});
  EXPECT_TRUE(m.diverged);
  EXPECT_GE(m.diverged_at_s, 0.0);
  EXPECT_LT(m.diverged_at_s, 50.0);
  EXPECT_TRUE(std::isnan(m.ms_lat));
}

// A gust filter far faster than the step (decay e^-70 or e^-100 a step) is sampled exactly: the
// runs stay bounded and the recorded gust keeps its mean square (its samples are then almost
// independent, so 30000 of them give it to about 1 %).
TEST(Stepper, FastGustFilterIsHarmless) {
  for (const GustSpectrum s : {GustSpectrum::kBandPass, GustSpectrum::kFirstOrder}) {
    Environment env;
    env.gust.spectrum = s;
    env.gust.corner_rad_per_s = 1e4;
    const ClosedLoop loop(thesis_vehicle(), Driver{0.48, 1.0, 0, 0, 0.5, 0.0552, 0.0}, env,
                          SimulationOptions{});
    HistoryBuffer h;
    RunOptions ro;
    ro.history = &h;
    const RunMeasures m = simulate_run(loop, RunKey{7, 0, 0, 0}, ro);
    ASSERT_FALSE(m.diverged) << to_string(s) << " at " << m.diverged_at_s << " s";
    double ms = 0.0;
    for (const double g : h.gust) ms += g * g;
    ms /= static_cast<double>(h.gust.size());
    EXPECT_NEAR(ms / env.gust.ms, 1.0, 0.05) << to_string(s);
    EXPECT_LT(m.sdlp, 5.0) << to_string(s);
  }
}

TEST(Stepper, ThresholdDriverSteersLessThanLinearOne) {
  Driver lin{0.54, 1.13, 0.0, 0.0, 0.5, 0.0552, 0.1847};
  Driver thr = lin;
  thr.y0 = 0.59;
  thr.psi0 = 0.28;
  SimulationOptions so;
  const ClosedLoop a(thesis_vehicle(), lin, Environment{}, so),
      b(thesis_vehicle(), thr, Environment{}, so);
  double ma = 0, mb = 0;
  for (std::uint64_t r = 0; r < 8; ++r) {
    ma += simulate_run(a, {3, 0, 0, r}).ms_delta_l;
    mb += simulate_run(b, {3, 0, 0, r}).ms_delta_l;
  }
  EXPECT_LT(mb, ma);  // the gates remove the small corrections
}

TEST(Stepper, SameSeedSameBitsOnOneAndTwoThreadsAndAlone) {
  const Driver d{0.61, 1.06, 0.67, 0.36, 0.5, 0.0693, 0.2990};
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 20.0;
  const ClosedLoop loop(thesis_vehicle(), d, Environment{}, so);
  std::vector<RunKey> keys;
  for (std::uint64_t i = 0; i < 24; ++i) keys.push_back({42, 1, i % 5, i / 5});
  auto run_with = [&](std::size_t threads) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
    std::vector<RunMeasures> out(keys.size());
    ScalarKernel().run(loop, keys, out);
    return out;
  };
  const auto one = run_with(1), two = run_with(2);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    EXPECT_TRUE(bitwise_equal(one[i], two[i])) << "run " << i;
    const RunMeasures alone = simulate_run(loop, keys[i]);
    EXPECT_TRUE(bitwise_equal(alone, two[i])) << "run " << i;
  }
  // Different keys give different streams.
  EXPECT_NE(one[0].ms_lat, one[1].ms_lat);
  EXPECT_NE(stream_seed(keys[0], Stream::kProcess), stream_seed(keys[0], Stream::kInitialState));
}

TEST(Stepper, MeasuresAreConsistent) {
  const Driver d{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};
  SimulationOptions so;
  so.lane_margin_ft = 0.5;
  const ClosedLoop loop(thesis_vehicle(), d, Environment{}, so);
  HistoryBuffer h;
  RunOptions ro;
  ro.history = &h;
  const RunMeasures m = simulate_run(loop, {5, 0, 0, 0}, ro);
  ASSERT_FALSE(m.diverged);
  EXPECT_EQ(m.samples, 25000);
  EXPECT_EQ(h.t.size(), 30000u);
  // Recompute the window's measures from the recorded history.
  double s2 = 0, s = 0, mx = 0, ms_dh = 0;
  std::int64_t out = 0;
  for (std::size_t i = 5000; i < h.y.size(); ++i) {
    s2 += h.y[i] * h.y[i];
    s += h.y[i];
    mx = std::max(mx, std::abs(h.y[i]));
    out += std::abs(h.y[i]) > 0.5;
    ms_dh += h.delta_h[i] * h.delta_h[i];
  }
  EXPECT_NEAR(m.ms_lat, s2 / 25000, 1e-12);
  EXPECT_NEAR(m.mean_lat, s / 25000, 1e-12);
  EXPECT_DOUBLE_EQ(m.max_abs_lat, mx);
  EXPECT_DOUBLE_EQ(m.lane_exceed_frac, static_cast<double>(out) / 25000);
  EXPECT_NEAR(m.ms_delta_h, ms_dh / 25000, 1e-12);
  EXPECT_NEAR(m.sdlp * m.sdlp, m.ms_lat - m.mean_lat * m.mean_lat, 1e-12);
  EXPECT_GT(m.lane_exceed_frac, 0.0);
  EXPECT_GT(m.srr, 0.0);
}

TEST(Stepper, SteeringReversalsOfASine) {
  // A sine gust with no driver correction of note: steering = make-work only is random, so
  // test the counter on a deterministic loop: the lag output follows a sine of known period.
  Environment env;
  env.gust.kind = GustKind::kSine;
  env.gust.sine_amplitude_deg = 2.0;
  env.gust.sine_freq_rad_per_s = 2.0 * std::numbers::pi / 6.0;  // period 6 s
  SimulationOptions so;
  so.reversal_gap_deg = 1e-4;
  so.warmup_s = 60.0;
  so.duration_s = 120.0;
  const ClosedLoop loop(thesis_vehicle(), Driver{0.5, 1.0, 0, 0, 0.5, 0, 0}, env, so);
  RunOptions ro;
  ro.noise = false;
  const RunMeasures m = simulate_run(loop, {}, ro);
  // The loop settles into the 6 s forced oscillation: two reversals per period, 20 per minute,
  // through the pre-filter (|H|^2 = 0.994 at 1/6 Hz) or not.
  EXPECT_NEAR(m.srr, 20.0, 0.6);
  EXPECT_NEAR(m.srr_unfiltered, 20.0, 0.6);
  // A gap above the steering's peak to peak over the window: no reversal either way (the
  // filtered sine's peak to peak is 0.994 of it).
  HistoryBuffer h;
  RunOptions rh = ro;
  rh.history = &h;
  simulate_run(loop, {}, rh);
  const auto first = h.delta.begin() + 6000;
  const double pp =
      *std::max_element(first, h.delta.end()) - *std::min_element(first, h.delta.end());
  SimulationOptions wide = so;
  wide.reversal_gap_deg = 1.01 * pp;
  const RunMeasures none = simulate_run(
      ClosedLoop(thesis_vehicle(), Driver{0.5, 1.0, 0, 0, 0.5, 0, 0}, env, wide), {}, ro);
  EXPECT_EQ(none.srr, 0.0);
  EXPECT_EQ(none.srr_unfiltered, 0.0);
}

TEST(Stepper, StepGustSettlesWhereTheDriverCancelsIt) {
  // A constant gust n on a plant with integrators: at rest D = delta_L + n = 0 and psi = 0, so
  // the linear driver holds delta_L = -n = k_y (y - 0): y = n / k_y (here 0.2 / 0.5 = 0.4 ft).
  Environment env;
  env.gust.kind = GustKind::kStep;
  env.gust.step_deg = 0.2;
  env.gust.step_time_s = 1.0;
  SimulationOptions so;
  so.warmup_s = 200.0;
  so.duration_s = 20.0;
  const Driver d{0.5, 1.0, 0, 0, 0.5, 0, 0};
  for (const Vehicle& v : {thesis_vehicle(), Vehicle::bicycle(BicycleParams{}),
                           Vehicle::double_integrator({0.5, 1.17})}) {
    ASSERT_LT(linear_stability(v, d).max_real, 0.0) << v.name();
    const ClosedLoop loop(v, d, env, so);
    RunOptions ro;
    ro.noise = false;
    const RunMeasures m = simulate_run(loop, {}, ro);
    EXPECT_NEAR(m.mean_lat, 0.4, 1e-6) << v.name();
    EXPECT_NEAR(m.sdlp, 0.0, 1e-6) << v.name();
    EXPECT_NEAR(m.ms_delta_l, 0.04, 1e-6) << v.name();
  }
}
