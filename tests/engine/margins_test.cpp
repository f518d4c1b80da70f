// Loop margins against closed-form loops, an independent frequency response (the thesis's
// transfer function written out by hand), and the loop's eigenvalues (gain scaled by the gain
// margin, delay margin added as a Pade delay).
#include "drivepop/engine/margins.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "drivepop/engine/linear.hpp"
#include "drivepop/engine/stability.hpp"

using namespace drivepop::engine;
using cd = std::complex<double>;

namespace {

constexpr double kPi = std::numbers::pi;

Margins margins_of(const std::function<cd(double)>& L, bool stable) {
  const Vehicle v = thesis_vehicle();
  const LoopResponse grid(v);  // only its frequency grid is used
  std::vector<cd> s(grid.w().size());
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = L(grid.w()[i]);
  return margins_from_response(grid.w(), s, L, stable);
}

// Max real part of the loop with an extra pure delay T on the steering input, the delay
// replaced by its (3,3) Pade approximant (exact phase to well below the crossover's w T).
double max_real_with_delay(const Vehicle& v, const Driver& d, double T) {
  // e^{-sT} ~ N(-s)/N(s), N(s) = 1 + sT/2 + (sT)^2/10 + (sT)^3/120: controllable form of
  // P(s) = N(-s)/N(s) = -1 + 2 (1 + (sT)^2/10) / N(s).
  const double a3 = T * T * T / 120, a2 = T * T / 10, a1 = T / 2;
  Eigen::Matrix3d Ap = Eigen::Matrix3d::Zero();
  Ap(0, 1) = 1;
  Ap(1, 2) = 1;
  Ap(2, 0) = -1 / a3;
  Ap(2, 1) = -a1 / a3;
  Ap(2, 2) = -a2 / a3;
  Eigen::Vector3d Bp(0, 0, 1 / a3);
  Eigen::RowVector3d Cp(2.0, 0.0, 2 * a2);  // 2 (1 + a2 s^2) / N(s), then -1 feed-through
  const double Dp = -1.0;
  // States: vehicle (nv), lag z (tau z' + z = k_y y + k_psi psi), Pade (3); u_delay = -z.
  const Eigen::Index nv = v.states(), n = nv + 4;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  // Pade input is -z, output D = Cp xp + Dp (-z) drives the vehicle.
  A.topLeftCorner(nv, nv) = v.A();
  A.block(0, nv + 1, nv, 3) = v.B() * Cp;
  A.block(0, nv, nv, 1) = -Dp * v.B();
  A.block(nv, 0, 1, nv) = (d.k_y * v.c_lat() + d.k_psi * v.c_yaw()) / d.tau;
  A(nv, nv) = -1 / d.tau;
  A.block(nv + 1, nv + 1, 3, 3) = Ap;
  A.block(nv + 1, nv, 3, 1) = -Bp;
  return max_real_eigenvalue(A);
}

}  // namespace

// L = K / (s (s + 1)^2): phase crossover at w = 1 with |L| = K/2, gain crossover where
// w (1 + w^2) = K, phase margin 90 - 2 atan(w_c) deg.
TEST(Margins, ThirdOrderTypeOneLoopInClosedForm) {
  const double K = 0.5;
  const auto L = [&](double w) { return K / (cd(0, w) * cd(1, w) * cd(1, w)); };
  const Margins m = margins_of(L, true);
  EXPECT_NEAR(m.phase_crossover_rad_per_s, 1.0, 1e-9);
  EXPECT_NEAR(m.gain_margin_db, 20 * std::log10(2 / K), 1e-8);
  // w_c: root of w^3 + w - K, by Newton from 0.5.
  double wc = 0.5;
  for (int i = 0; i < 50; ++i) wc -= (wc * wc * wc + wc - K) / (3 * wc * wc + 1);
  EXPECT_NEAR(m.gain_crossover_rad_per_s, wc, 1e-9);
  EXPECT_NEAR(m.phase_margin_deg, 90 - 2 * std::atan(wc) * 180 / kPi, 1e-7);
  EXPECT_NEAR(m.delay_margin_s, (kPi / 2 - 2 * std::atan(wc)) / wc, 1e-8);
  // Unstable at K = 4: the gain must come down by 2 (-6.02 dB), phase margin negative.
  const double K2 = 4.0;
  const auto L2 = [&](double w) { return K2 / (cd(0, w) * cd(1, w) * cd(1, w)); };
  const Margins u = margins_of(L2, false);
  EXPECT_NEAR(u.gain_margin_db, 20 * std::log10(2 / K2), 1e-8);
  EXPECT_LT(u.phase_margin_deg, 0.0);
}

// An integrator with a pure delay, L = K e^{-sT} / s: w_c = K, PM = 90 deg - K T, delay margin
// pi/(2K) - T, phase crossover at w T = pi/2 with gain margin pi/(2 K T).
TEST(Margins, IntegratorWithDelayInClosedForm) {
  const double K = 1.0, T = 0.5;
  const auto L = [&](double w) { return K * std::exp(cd(0, -w * T)) / cd(0, w); };
  const Margins m = margins_of(L, true);
  EXPECT_NEAR(m.gain_crossover_rad_per_s, K, 1e-9);
  EXPECT_NEAR(m.phase_margin_deg, 90 - K * T * 180 / kPi, 1e-7);
  EXPECT_NEAR(m.delay_margin_s, kPi / (2 * K) - T, 1e-9);
  EXPECT_NEAR(m.phase_crossover_rad_per_s, kPi / (2 * T), 1e-8);
  EXPECT_NEAR(m.gain_margin_db, 20 * std::log10(kPi / (2 * K * T)), 1e-8);
}

// A loop whose gain crossover lies outside the analysed band has no measured phase margin
// (NaN), not +inf: eq. 27's double integrator makes |L| cross 1 somewhere for every gain. At
// gain_scale 1e-300 it crosses far below 1e-3 rad/s, at 1e100 far above 1e3 rad/s.
TEST(Margins, CrossoverOutsideTheBandIsNotAMargin) {
  for (const double g : {1e-300, 1e100}) {
    CarsonParams p;
    p.gain_scale = g;
    const LoopResponse r(Vehicle::carson(p));
    const double k_y = 0.48, k_psi = 1.0, tau = 0.5;
    for (const double w : {LoopResponse::kLowRadPerS, LoopResponse::kHighRadPerS})
      ASSERT_EQ(std::abs(open_loop(r.at(w), w, k_y, k_psi, tau)) > 1.0, g > 1.0) << g << " " << w;
    const Margins m = loop_margins(r, k_y, k_psi, tau, false);
    EXPECT_TRUE(std::isnan(m.phase_margin_deg)) << g << ": " << m.phase_margin_deg;
    EXPECT_TRUE(std::isnan(m.delay_margin_s)) << g;
  }
}

// The state-space response against eq. 27 written out: Gy = K (s + a) / (s^2 (s^2 + b s + c)),
// Gpsi = k1 s Gy.
TEST(Margins, VehicleResponseMatchesThesisTransferFunction) {
  CarsonParams p;
  p.gain_scale = 1.3e-3;
  const Vehicle v = Vehicle::carson(p);
  const double K = 3.92 * p.speed_ft_per_s * p.gain_scale;
  for (double w : {0.01, 0.3, 1.0, 2.6457, 7.0, 50.0}) {
    const cd s(0, w);
    const cd gy = K * (s + p.a) / (s * s * (s * s + p.b * s + p.c));
    const VehicleResponse r = vehicle_response(v, w);
    EXPECT_LT(std::abs(r.y - gy), 1e-12 * std::abs(gy)) << w;
    EXPECT_LT(std::abs(r.psi - p.k1 * s * gy), 1e-12 * std::abs(gy * s)) << w;
  }
}

// Over a grid of drivers on the thesis vehicle: a stable loop has GM > 0 dB and PM > 0 (this
// loop is minimum phase with L's only unstable-axis poles the double integrator, so Nyquist
// says so); scaling both gains by the gain margin puts an eigenvalue pair on the imaginary axis
// at the phase crossover; the delay margin as an extra delay puts the loop at the edge.
TEST(Margins, ConsistentWithEigenvaluesOverDrivers) {
  const Vehicle v = thesis_vehicle();
  const LoopResponse r(v);
  int stable_seen = 0, unstable_seen = 0, gm_checked = 0;
  for (double k_y : {0.2, 0.54, 1.0, 2.0, 4.0})
    for (double k_psi : {0.3, 1.13, 2.5, 6.0})
      for (double tau : {0.2, 0.5, 1.0}) {
        Driver d;
        d.k_y = k_y;
        d.k_psi = k_psi;
        d.tau = tau;
        const LinearStability ls = linear_stability(v, d);
        const bool stable = ls.max_real < 0;
        const Margins m = loop_margins(r, k_y, k_psi, tau, stable);
        SCOPED_TRACE(testing::Message() << "k_y " << k_y << " k_psi " << k_psi << " tau " << tau);
        if (stable) {
          ++stable_seen;
          EXPECT_GT(m.gain_margin_db, 0.0);
          EXPECT_GT(m.phase_margin_deg, 0.0);
          EXPECT_GT(m.delay_margin_s, 0.0);
        } else {
          ++unstable_seen;
          EXPECT_TRUE(!(m.phase_margin_deg > 0.0) || !(m.gain_margin_db > 0.0));
        }
        if (std::isfinite(m.gain_margin_db)) {
          ++gm_checked;
          const double g = std::pow(10.0, m.gain_margin_db / 20.0);
          const Eigen::MatrixXd A = linear_loop_matrix(v, g * k_y, g * k_psi, tau);
          const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A).eigenvalues();
          double best = 1e300, im = 0;
          for (Eigen::Index i = 0; i < ev.size(); ++i)
            if (std::abs(ev(i).real()) < best)
              best = std::abs(ev(i).real()), im = std::abs(ev(i).imag());
          EXPECT_LT(best, 1e-7);
          EXPECT_NEAR(im, m.phase_crossover_rad_per_s, 1e-6 * m.phase_crossover_rad_per_s);
        }
        if (stable && std::isfinite(m.delay_margin_s)) {
          const double T = m.delay_margin_s;
          EXPECT_LT(max_real_with_delay(v, d, 0.97 * T), 0.0);
          EXPECT_GT(max_real_with_delay(v, d, 1.03 * T), 0.0);
        }
      }
  EXPECT_GT(stable_seen, 10);
  EXPECT_GT(unstable_seen, 3);
  EXPECT_GT(gm_checked, 20);
}
