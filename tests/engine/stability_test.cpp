// The loop eigenvalue solver (Hessenberg reduction + Francis double-shift QR on plain arrays)
// against Eigen's general EigenSolver: the same eigenvalues, as multisets, to rounding.
#include "drivepop/engine/stability.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <random>
#include <vector>

using namespace drivepop::engine;

namespace {

// Largest distance from an eigenvalue of `got` to the nearest unused one of `want` (a greedy
// matching; the eigenvalues here are well separated against the tolerance).
double mismatch(const Eigen::VectorXcd& got, const Eigen::VectorXcd& want) {
  EXPECT_EQ(got.size(), want.size());
  std::vector<bool> used(static_cast<std::size_t>(want.size()), false);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < got.size(); ++i) {
    double best = 1e300;
    Eigen::Index at = -1;
    for (Eigen::Index j = 0; j < want.size(); ++j)
      if (!used[static_cast<std::size_t>(j)] && std::abs(got(i) - want(j)) < best)
        best = std::abs(got(i) - want(j)), at = j;
    if (at >= 0) used[static_cast<std::size_t>(at)] = true;
    worst = std::max(worst, best);
  }
  return worst;
}

Eigen::VectorXcd reference(const Eigen::MatrixXd& m) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(m, false).eigenvalues();
}

}  // namespace

// The sweep's loops: Table 4 drivers (and gains far outside it, unstable loops included) on
// the three vehicle models, with and without the lag. Tolerance 1e-9 of the matrix norm: both
// solvers are backward stable (error ~ 1e-16 |A| per eigenvalue, more for close pairs), a
// wrong eigenvalue would be off by order one.
TEST(LoopEigenvalues, AgreeWithEigensGeneralSolverOnTheLoops) {
  CarsonParams literal;
  literal.gain_scale = 1.0;
  const std::vector<Vehicle> vehicles = {thesis_vehicle(), Vehicle::carson(literal),
                                         Vehicle::bicycle(BicycleParams{}),
                                         Vehicle::double_integrator({0.5, 1.17})};
  int checked = 0;
  for (const Vehicle& v : vehicles)
    for (double k_y : {0.0, 0.05, 0.54, 1.1, 5.0, 50.0})
      for (double k_psi : {0.0, 0.3, 1.13, 2.0, 20.0})
        for (double tau : {0.0, 0.2, 0.5, 1.0}) {
          const Eigen::MatrixXd m = linear_loop_matrix(v, k_y, k_psi, tau);
          // Without feedback (k_y = k_psi = 0) position and heading integrate: a defective
          // double eigenvalue at 0, which any backward-stable solver finds only to
          // sqrt(1e-16 |A|) (measured 4.8e-8 apart on the bicycle): 1e-6 there.
          const double tol = k_y == 0.0 && k_psi == 0.0 ? 1e-6 : 1e-9 * (1.0 + m.norm());
          EXPECT_LT(mismatch(loop_eigenvalues(m), reference(m)), tol)
              << v.name() << " k_y " << k_y << " k_psi " << k_psi << " tau " << tau;
          ++checked;
        }
  EXPECT_EQ(checked, 4 * 6 * 5 * 4);
}

// Random dense matrices of every size the fast path takes, and structured ones (triangular,
// a Jordan-like block, a rotation: complex pairs), and zeros.
TEST(LoopEigenvalues, AgreeWithEigensGeneralSolverOnRandomMatrices) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> z;
  for (int n = 1; n <= 9; ++n)
    for (int rep = 0; rep < 200; ++rep) {
      Eigen::MatrixXd m(n, n);
      for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < n; ++j) m(i, j) = z(rng);
      if (rep % 4 == 1) m = m.triangularView<Eigen::Upper>().toDenseMatrix();
      if (rep % 4 == 2) m *= 1e3;
      EXPECT_LT(mismatch(loop_eigenvalues(m), reference(m)), 1e-9 * (1.0 + m.norm()))
          << "n " << n << " rep " << rep;
    }
  Eigen::MatrixXd rot(2, 2);
  rot << 0.0, -3.0, 3.0, 0.0;
  const Eigen::VectorXcd ev = loop_eigenvalues(rot);
  EXPECT_NEAR(std::abs(ev(0).imag()), 3.0, 1e-14);
  EXPECT_NEAR(ev(0).real(), 0.0, 1e-14);
  EXPECT_EQ(ev(0), std::conj(ev(1)));
  EXPECT_LT(mismatch(loop_eigenvalues(Eigen::MatrixXd::Zero(5, 5)), Eigen::VectorXcd::Zero(5)),
            1e-300);
  EXPECT_THROW(loop_eigenvalues(Eigen::MatrixXd::Zero(2, 3)), std::invalid_argument);
}

// Loop matrices whose entries span many decades (gain_scale 1e6 to 1e20, the calibrated value
// being 7.26e-4): every eigenvalue is a root of eq. 27's closed-loop characteristic polynomial
// p(s) = (tau s + 1) s^2 (s^2 + b s + c) + K (s + a) (k_y + k_psi k1 s), K = 3.92 u gain_scale,
// to a first-order relative error |p / (s p')| below 1e-9. (Unbalanced, gain_scale 1e10 gave a
// largest real part of 9.9e4 where the root is 9.7e3.) At 1e100 the small roots are lost beside
// ones of 1e34 in any double arithmetic; the largest real part is checked against 9.7433e33,
// the roots of p found by Durand-Kerner iteration on s scaled to unit coefficients (Python).
TEST(LoopEigenvalues, RootsOfTheCharacteristicPolynomialAtExtremeGains) {
  const double k_y = 0.48, k_psi = 1.0, tau = 0.5;
  const auto loop_at = [&](double g) {
    CarsonParams p;
    p.gain_scale = g;
    return loop_eigenvalues(linear_loop_matrix(Vehicle::carson(p), k_y, k_psi, tau));
  };
  const CarsonParams p;
  for (const double g : {1e6, 1e10, 1e20}) {
    const double K = 3.92 * p.speed_ft_per_s * g;
    const Eigen::VectorXcd ev = loop_at(g);
    ASSERT_EQ(ev.size(), 5);
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      const std::complex<double> s = ev(i), q = s * s + p.b * s + p.c;
      const std::complex<double> value =
          (tau * s + 1.0) * s * s * q + K * (s + p.a) * (k_y + k_psi * p.k1 * s);
      const std::complex<double> slope = tau * s * s * q +
                                         (tau * s + 1.0) * (2.0 * s * q + s * s * (2.0 * s + p.b)) +
                                         K * ((k_y + k_psi * p.k1 * s) + (s + p.a) * k_psi * p.k1);
      EXPECT_LT(std::abs(value / (s * slope)), 1e-9) << "gain_scale " << g << ", eigenvalue " << s;
    }
  }
  const Eigen::VectorXcd huge = loop_at(1e100);
  EXPECT_NEAR(huge.real().maxCoeff() / 9.74334314834987e33, 1.0, 1e-6);
}
