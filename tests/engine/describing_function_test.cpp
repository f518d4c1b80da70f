// Describing functions of the gated gain against numerical integrals and Monte Carlo; limit
// cycles predicted by harmonic balance against noise-free simulated time histories.
#include "drivepop/engine/describing_function.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <optional>
#include <random>

#include "drivepop/engine/gain_compensation.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

namespace {

// The thesis vehicle at gain_scale 9e-4 (the Table-3 calibration, the former engine
// default): docs/science/stability.md's limit-cycle tables were measured on it, and the tests below
// pin them. (The default vehicle, 7.26e-4, has the same cycles at a speed 1.24 times higher: eq. 27
// depends on speed x gain_scale only.)
Vehicle cycle_vehicle() {
  CarsonParams p;
  p.gain_scale = 9.0e-4;
  return Vehicle::carson(p);
}

// First-harmonic Fourier coefficient of f(A sin t) over sin t, by the midpoint rule.
double numerical_sine_df(double k, double e0, double A) {
  const int n = 400000;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * std::numbers::pi * (i + 0.5) / n;
    const double e = A * std::sin(t);
    sum += (std::abs(e) >= e0 ? k * e : 0.0) * std::sin(t);
  }
  return sum * (2 * std::numbers::pi / n) / (std::numbers::pi * A);
}

struct Observed {
  bool diverged;
  double amplitude_ft;  // first-harmonic amplitude of y at the dominant frequency
  double freq_rad_per_s;
  double y_range_ft, psi_max_deg;  // over the second half
};

// The observed half of a run's history.
struct Waveform {
  std::vector<double> t, y, psi;
};

// Noise-free run (no make-work, no drift, no gust) from y(0) = y_init, 200 s settling then
// 200 s observed; the dominant frequency by a DFT scan of y over the observed half (and that
// half itself into `wave`, when given).
Observed simulate(const Driver& d_in, double y_init, Waveform* wave = nullptr) {
  Driver d = d_in;
  d.ms_delta_h = 0;
  d.ms_y_m = 0;
  const Vehicle v = cycle_vehicle();
  Environment env;
  env.gust.kind = GustKind::kNone;
  SimulationOptions opt;
  opt.precision = Precision::kDouble;  // the scalar stepper's; set, not the default's
  opt.warmup_s = 200;
  opt.duration_s = 200;
  const ClosedLoop loop(v, d, env, opt);
  RunOptions ro;
  ro.noise = false;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(loop.states());
  x0(0) = y_init / loop.c_lat()(0);  // carson state 0 enters y alone (K a)
  ro.initial_state = x0;
  HistoryBuffer h;
  ro.history = &h;
  const RunMeasures m = simulate_run(loop, RunKey{1, 0, 0, 0}, ro);
  Observed o{m.diverged, 0, 0, 0, 0};
  const std::size_t n = h.y.size(), i0 = n / 2;
  double ymin = 1e300, ymax = -1e300;
  for (std::size_t i = i0; i < n; ++i) {
    ymin = std::min(ymin, h.y[i]);
    ymax = std::max(ymax, h.y[i]);
    o.psi_max_deg = std::max(o.psi_max_deg, std::abs(h.psi[i]));
  }
  o.y_range_ft = ymax - ymin;
  const double count = static_cast<double>((n - i0 + 1) / 2);
  for (double w = 0.05; w < 4.0; w += 0.002) {
    double c = 0, s = 0;
    for (std::size_t i = i0; i < n; i += 2) {
      c += h.y[i] * std::cos(w * h.t[i]);
      s += h.y[i] * std::sin(w * h.t[i]);
    }
    const double a = 2 * std::hypot(c, s) / count;
    if (a > o.amplitude_ft) o.amplitude_ft = a, o.freq_rad_per_s = w;
  }
  if (wave) {
    wave->t.assign(h.t.begin() + static_cast<long>(i0), h.t.end());
    wave->y.assign(h.y.begin() + static_cast<long>(i0), h.y.end());
    wave->psi.assign(h.psi.begin() + static_cast<long>(i0), h.psi.end());
  }
  return o;
}

// Complex Fourier coefficient of x at w over the samples: x ~ Re(X e^{jwt}).
std::complex<double> harmonic(const std::vector<double>& t, const std::vector<double>& x,
                              double w) {
  std::complex<double> sum = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    sum += x[i] * std::exp(std::complex<double>(0, -w * t[i]));
  return 2.0 * sum / static_cast<double>(x.size());
}

Driver driver(double k_y, double k_psi, double y0, double psi0) {
  Driver d;
  d.k_y = k_y;
  d.k_psi = k_psi;
  d.y0 = y0;
  d.psi0 = psi0;
  d.tau = 0.5;
  return d;
}

}  // namespace

TEST(DescribingFunction, SineInputMatchesFourierIntegral) {
  for (double k : {0.54, 2.0})
    for (double e0 : {0.0, 0.3, 1.0})
      for (double A : {0.31, 0.5, 1.0, 1.7, 10.0}) {
        if (A < e0) {
          EXPECT_EQ(gated_gain_sine_df(k, e0, A), 0.0);
          continue;
        }
        EXPECT_NEAR(gated_gain_sine_df(k, e0, A), numerical_sine_df(k, e0, A), 2e-5 * k)
            << k << " " << e0 << " " << A;
      }
  // Increasing from 0 at A = e0 to k; unlike a dead zone it jumps in above the gate.
  EXPECT_EQ(gated_gain_sine_df(1.0, 1.0, 1.0), 0.0);
  EXPECT_GT(gated_gain_sine_df(1.0, 1.0, 1.01), 0.0);
  EXPECT_NEAR(gated_gain_sine_df(1.0, 1.0, 1e4), 1.0, 1e-7);
}

TEST(DescribingFunction, RandomInputMatchesMonteCarloAndThesisH) {
  std::mt19937_64 rng(20261215);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double k = 0.8, sigma = 0.5;
  for (double e0 : {0.1, 0.5, 1.0}) {
    // N_R = E[x f(x)] / E[x^2]: ratio of sample means; its standard error by the delta method,
    // var(u/v) ~ (var u - 2 r cov(u, v) + r^2 var v) / (n E[v]^2), r = E[u] / E[v].
    const int n = 400000;
    double su = 0, sv = 0, suu = 0, svv = 0, suv = 0;
    for (int i = 0; i < n; ++i) {
      const double x = sigma * normal(rng);
      const double u = std::abs(x) >= e0 ? k * x * x : 0.0, v = x * x;
      su += u, sv += v, suu += u * u, svv += v * v, suv += u * v;
    }
    const double mu = su / n, mv = sv / n, mc = mu / mv;
    const double var =
        (suu / n - mu * mu) - 2 * mc * (suv / n - mu * mv) + mc * mc * (svv / n - mv * mv);
    const double se = std::sqrt(var / n) / mv;
    EXPECT_NEAR(gated_gain_random_df(k, e0, sigma), mc, 5 * se) << e0;
    // The thesis's H(R) (eq. 26) is the RMS-restoring factor: N_R = k / H(R)^2.
    const double H = threshold_gain_factor(e0 / sigma);
    EXPECT_NEAR(gated_gain_random_df(k, e0, sigma), k / (H * H), 1e-12);
  }
}

// The gate's harmonics of a multi-harmonic input in closed form (crossings located, the
// trigonometric polynomial integrated between them) against the Fourier integrals of the
// gated waveform by a 400000-point midpoint rule over the whole period (no symmetry used):
// waveforms with one to four threshold excursions a half period, a gate that never opens and
// a linear gain. The midpoint rule's error is about k e0 (pi / n) per crossing (a jump).
TEST(DescribingFunction, GateHarmonicsOfMultiHarmonicInputMatchFourierIntegrals) {
  using cd = std::complex<double>;
  const std::vector<std::vector<cd>> inputs = {
      {cd(1.0, 0.0), cd(0.3, -0.2), cd(-0.05, 0.1)},
      {cd(0.4, 0.7), cd(-0.5, 0.1), cd(0.0, 0.0), cd(0.02, -0.03)},
      {cd(0.2, 0.0), cd(0.25, 0.0)},  // strong third harmonic: several excursions
      {cd(0.6, -0.3)}};
  for (const auto& x : inputs)
    for (double e0 : {0.0, 0.15, 0.5, 0.9, 5.0}) {
      const double k = 1.7;
      const std::vector<cd> F = gated_gain_harmonics(k, e0, x);
      ASSERT_EQ(F.size(), x.size());
      const int n = 400000;
      std::vector<cd> ref(x.size(), 0.0);
      for (int i = 0; i < n; ++i) {
        const double th = 2 * std::numbers::pi * (i + 0.5) / n;
        double s = 0;
        for (std::size_t h = 0; h < x.size(); ++h)
          s += (x[h] * std::polar(1.0, static_cast<double>(2 * h + 1) * th)).real();
        const double f = std::abs(s) >= e0 ? k * s : 0.0;
        for (std::size_t h = 0; h < x.size(); ++h)
          ref[h] += f * std::polar(1.0, -static_cast<double>(2 * h + 1) * th) * (2.0 / n);
      }
      for (std::size_t h = 0; h < x.size(); ++h)
        EXPECT_LT(std::abs(F[h] - ref[h]), 1e-5) << "e0 " << e0 << " harmonic " << 2 * h + 1;
    }
  // One harmonic: the closed-form sine describing function.
  for (double A : {0.3, 0.51, 1.0, 4.0})
    EXPECT_NEAR(gated_gain_harmonics(0.8, 0.5, {cd(A, 0.0)})[0].real(),
                gated_gain_sine_df(0.8, 0.5, A) * A, 1e-12 * A);
  EXPECT_THROW(gated_gain_harmonics(1.0, 0.1, {}), std::invalid_argument);
}

// The yaw gate alone (y0 = 0): without yaw damping the loop is unstable, with it stable, so the
// amplitude settles where the gate's N brings the loop to the edge. Scaling psi0 scales the
// cycle (the loop is then homogeneous). The describing function is accurate here (the vehicle
// filters y well): amplitude and frequency within 20 % of the simulated ones.
TEST(LimitCycle, YawGateCyclePredictedAndFoundInSimulation) {
  const LoopResponse r(cycle_vehicle());
  for (double psi0 : {0.1, 0.3}) {
    const Driver d = driver(0.54, 1.13, 0.0, psi0);
    const std::vector<LimitCycle> cycles = predict_limit_cycles(r, d);
    ASSERT_EQ(cycles.size(), 1u) << psi0;
    const LimitCycle& c = cycles[0];
    EXPECT_TRUE(c.stable);
    const Observed o = simulate(d, 2.0);
    ASSERT_FALSE(o.diverged);
    SCOPED_TRACE(testing::Message() << "psi0 " << psi0 << " predicted A " << c.amplitude_ft << " w "
                                    << c.freq_rad_per_s << "; simulated A " << o.amplitude_ft
                                    << " w " << o.freq_rad_per_s);
    EXPECT_NEAR(o.amplitude_ft / c.amplitude_ft, 1.0, 0.20);
    EXPECT_NEAR(o.freq_rad_per_s / c.freq_rad_per_s, 1.0, 0.20);
  }
}

// At the predicted cycle the loop with the describing functions' constant gains has an
// eigenvalue pair on the imaginary axis at the cycle's frequency (an independent check of the
// harmonic balance through the state-space loop).
TEST(LimitCycle, HarmonicBalanceIsAnEigenvalueOnTheAxis) {
  const Vehicle v = cycle_vehicle();
  const LoopResponse r(v);
  for (const Driver& d : {driver(0.54, 1.13, 0.0, 0.3), driver(0.54, 1.13, 0.59, 0.28),
                          driver(2.0, 1.13, 0.5, 0.0)}) {
    const std::vector<LimitCycle> cycles = predict_limit_cycles(r, d);
    ASSERT_FALSE(cycles.empty());
    for (const LimitCycle& c : cycles) {
      const double ny = gated_gain_sine_df(d.k_y, d.y0, c.amplitude_ft);
      const double npsi = gated_gain_sine_df(d.k_psi, d.psi0, c.amplitude_deg);
      const Eigen::VectorXcd ev =
          Eigen::EigenSolver<Eigen::MatrixXd>(linear_loop_matrix(v, ny, npsi, d.tau)).eigenvalues();
      double best = 1e300;
      for (Eigen::Index i = 0; i < ev.size(); ++i)
        best = std::min(best, std::abs(ev(i) - std::complex<double>(0, c.freq_rad_per_s)));
      EXPECT_LT(best, 1e-4 * c.freq_rad_per_s) << c.amplitude_ft;
    }
  }
}

// The position gate alone with a gain the linear loop cannot take (max Re > 0): the cycle is
// unstable, a threshold: started below it the car settles inside the gate, above it diverges.
TEST(LimitCycle, UnstableCycleSeparatesSettlingFromDivergence) {
  const Driver d = driver(2.0, 1.13, 0.5, 0.0);
  ASSERT_GT(linear_stability(cycle_vehicle(), d).max_real, 0.0);
  const std::vector<LimitCycle> cycles = predict_limit_cycles(LoopResponse(cycle_vehicle()), d);
  ASSERT_EQ(cycles.size(), 1u);
  EXPECT_FALSE(cycles[0].stable);
  const Observed below = simulate(d, 0.8 * cycles[0].amplitude_ft);
  EXPECT_FALSE(below.diverged);
  EXPECT_LT(below.y_range_ft, 1e-3);  // at rest inside the gate
  EXPECT_TRUE(simulate(d, 1.25 * cycles[0].amplitude_ft).diverged);
}

// Neither predicted nor found: a linear driver and Table 4's model 8 (psi0 = 0) come to rest.
TEST(LimitCycle, NoCyclePredictedAndNoneFound) {
  const LoopResponse r(cycle_vehicle());
  for (const Driver& d : {driver(0.56, 1.30, 0.0, 0.0), driver(0.72, 1.20, 0.40, 0.0)}) {
    EXPECT_TRUE(predict_limit_cycles(r, d).empty());
    const Observed o = simulate(d, 2.0);
    EXPECT_FALSE(o.diverged);
    EXPECT_LT(o.y_range_ft, 1e-3);
    EXPECT_LT(o.psi_max_deg, 1e-3);
  }
}

// Table 4's threshold drivers (both gates), and the yaw gate with a large k_psi: every stable
// cycle predicted is a sustained oscillation in simulation. The first-harmonic balance is
// coarse here (the yaw cycle sits at its gate, psi is far from sinusoidal: see the next test):
// up to 36 % in amplitude and 32 % in frequency (docs/science/stability.md), held at 40 % / 35 % so
// a regression shows. The multi-harmonic balance (harmonics 1, 3, 5) meets the 20 % goal.
TEST(LimitCycle, TableFourTwoGateDriversOscillateAsPredicted) {
  const LoopResponse r(cycle_vehicle());
  const double t4[][4] = {{0.54, 1.13, 0.59, 0.28}, {0.61, 1.06, 0.67, 0.36},
                          {0.83, 2.01, 0.17, 0.73}, {0.54, 1.28, 0.48, 0.47},
                          {0.63, 1.29, 0.71, 0.35}, {0.61, 1.28, 0.67, 0.36},
                          {0.54, 2.0, 0.0, 0.3}};
  for (const auto& row : t4) {
    const Driver d = driver(row[0], row[1], row[2], row[3]);
    const std::vector<LimitCycle> cycles = predict_limit_cycles(r, d);
    ASSERT_EQ(cycles.size(), 1u) << row[0];
    EXPECT_TRUE(cycles[0].stable);
    const std::optional<LimitCycle> hb = harmonic_balance_cycle(r, d, cycles[0]);
    ASSERT_TRUE(hb.has_value()) << row[0] << " " << row[1];
    const Observed o = simulate(d, 3.0);
    SCOPED_TRACE(testing::Message()
                 << "driver (" << row[0] << ", " << row[1] << ", " << row[2] << ", " << row[3]
                 << ") first harmonic A " << cycles[0].amplitude_ft << " w "
                 << cycles[0].freq_rad_per_s << "; harmonics 1-5 A " << hb->amplitude_ft << " w "
                 << hb->freq_rad_per_s << "; simulated A " << o.amplitude_ft << " w "
                 << o.freq_rad_per_s);
    EXPECT_FALSE(o.diverged);
    EXPECT_NEAR(o.amplitude_ft / cycles[0].amplitude_ft, 1.0, 0.40);
    EXPECT_NEAR(o.freq_rad_per_s / cycles[0].freq_rad_per_s, 1.0, 0.35);
    EXPECT_NEAR(o.amplitude_ft / hb->amplitude_ft, 1.0, 0.20);
    EXPECT_NEAR(o.freq_rad_per_s / hb->freq_rad_per_s, 1.0, 0.20);
  }
}

// The multi-harmonic balance with the fundamental alone is the first-harmonic cycle: its gates
// integrated over sampled waveforms, against the closed-form describing functions (to 0.2 %).
TEST(LimitCycle, HarmonicBalanceWithOneHarmonicIsTheFirstHarmonicCycle) {
  const LoopResponse r(cycle_vehicle());
  for (const Driver& d : {driver(0.54, 1.13, 0.0, 0.3), driver(0.54, 1.28, 0.48, 0.47)}) {
    const std::vector<LimitCycle> cycles = predict_limit_cycles(r, d);
    ASSERT_EQ(cycles.size(), 1u);
    const std::optional<LimitCycle> one = harmonic_balance_cycle(r, d, cycles[0], 1);
    ASSERT_TRUE(one.has_value());
    EXPECT_NEAR(one->amplitude_ft / cycles[0].amplitude_ft, 1.0, 2e-3);
    EXPECT_NEAR(one->freq_rad_per_s / cycles[0].freq_rad_per_s, 1.0, 2e-3);
  }
  EXPECT_THROW(harmonic_balance_cycle(r, driver(0.54, 1.13, 0.0, 0.3), LimitCycle{}, 0),
               std::invalid_argument);
}

// Why the two-gate cycles of Table 4 miss by 17-32 % in frequency (docs/science/stability.md §3):
// not the simulation's measurement, not the amplitude ratio or the phase between the two gates'
// inputs, but the sinusoidal-input assumption at the yaw gate. Measured on the simulated cycle:
// psi's fundamental is the vehicle's Gpsi/Gy times y's (both gates' inputs in the linear
// ratio and phase), psi carries a large third harmonic (psi ~ dy/dt triples y's), its
// fundamental lies *below* psi0 while its peaks exceed it, so the sine describing function
// says the gate is shut (N_psi = 0) where the real gate passes pulses with a large, phase-
// leading first harmonic. With the gates' first-harmonic gains taken from the simulated
// waveforms instead, the harmonic balance 1 + L = 0 holds at the simulated frequency.
TEST(LimitCycle, TwoGateMissIsTheYawGatesNonSinusoidalInput) {
  const LoopResponse r(cycle_vehicle());
  const double models[][4] = {{0.54, 1.13, 0.59, 0.28},   // Table 4 model 1
                              {0.61, 1.06, 0.67, 0.36},   // 3
                              {0.63, 1.29, 0.71, 0.35},   // 7
                              {0.61, 1.28, 0.67, 0.36}};  // 9
  for (const auto& row : models) {
    const Driver d = driver(row[0], row[1], row[2], row[3]);
    Waveform wave;
    const Observed o = simulate(d, 3.0, &wave);
    ASSERT_FALSE(o.diverged);
    // The frequency to 1e-4 rad/s (the scan's step is 2e-3): the peak of |Y(w)|.
    double w = o.freq_rad_per_s, best = 0;
    for (double u = o.freq_rad_per_s - 2e-3; u <= o.freq_rad_per_s + 2e-3; u += 1e-4)
      if (const double a = std::abs(harmonic(wave.t, wave.y, u)); a > best) best = a, w = u;
    const std::complex<double> Y1 = harmonic(wave.t, wave.y, w), P1 = harmonic(wave.t, wave.psi, w),
                               P3 = harmonic(wave.t, wave.psi, 3 * w);
    const VehicleResponse g = r.at(w);
    SCOPED_TRACE(testing::Message()
                 << "model (" << row[0] << ", " << row[1] << ", " << row[2] << ", " << row[3]
                 << ") w " << w << " |Y1| " << std::abs(Y1) << " |P1| " << std::abs(P1)
                 << " |P3/P1| " << std::abs(P3 / P1));
    // 1. The two inputs' fundamentals are in the vehicle's ratio and phase (3 %, 3 deg).
    const std::complex<double> q = (P1 / Y1) / (g.psi / g.y);
    EXPECT_NEAR(std::abs(q), 1.0, 0.03);
    EXPECT_NEAR(std::arg(q), 0.0, 3.0 * std::numbers::pi / 180);
    // 2. psi is far from a sinusoid, its fundamental below the gate, its peaks above it.
    double psi_peak = 0;
    for (double x : wave.psi) psi_peak = std::max(psi_peak, std::abs(x));
    EXPECT_GT(std::abs(P3 / P1), 0.3);
    EXPECT_LT(std::abs(P1), d.psi0);
    EXPECT_GT(psi_peak, d.psi0);
    // 3. Harmonic balance with the gates' gains measured on the waveforms holds (|1 + L| of a
    // few 1e-3 on a loop whose terms are of order 1); with the sine describing functions at
    // the simulated amplitudes it does not.
    std::vector<double> fy(wave.y.size()), fpsi(wave.y.size());
    for (std::size_t i = 0; i < wave.y.size(); ++i) {
      fy[i] = std::abs(wave.y[i]) >= d.y0 ? d.k_y * wave.y[i] : 0.0;
      fpsi[i] = std::abs(wave.psi[i]) >= d.psi0 ? d.k_psi * wave.psi[i] : 0.0;
    }
    const std::complex<double> ny = harmonic(wave.t, fy, w) / Y1,
                               npsi = harmonic(wave.t, fpsi, w) / P1,
                               lag = 1.0 / std::complex<double>(1.0, d.tau * w);
    EXPECT_GT(std::arg(npsi), 0.3);  // the yaw gate's pulses lead psi's fundamental
    EXPECT_LT(std::abs(1.0 + (ny * g.y + npsi * g.psi) * lag), 0.03);
    const double ny_sine = gated_gain_sine_df(d.k_y, d.y0, std::abs(Y1)),
                 npsi_sine = gated_gain_sine_df(d.k_psi, d.psi0, std::abs(P1));
    EXPECT_EQ(npsi_sine, 0.0);
    EXPECT_GT(std::abs(1.0 + (ny_sine * g.y + npsi_sine * g.psi) * lag), 0.15);
  }
}
