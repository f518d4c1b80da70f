// Exact discretisation, Van Loan covariance and Lyapunov solvers against independent truths.
#include "drivepop/engine/linear.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace drivepop::engine;

namespace {

// Classical RK4 of x' = A x + B u with u constant.
Eigen::VectorXd rk4(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::VectorXd x,
                    const Eigen::VectorXd& u, double T, int steps) {
  const double h = T / steps;
  auto f = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd { return A * z + B * u; };
  for (int i = 0; i < steps; ++i) {
    const Eigen::VectorXd k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2),
                          k4 = f(x + h * k3);
    x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return x;
}

Eigen::MatrixXd test_matrix() {
  // A lightly damped oscillator, a double integrator and a fast real pole, coupled.
  Eigen::MatrixXd A(5, 5);
  A << 0, 1, 0, 0, 0,       //
      -7, -1.6, 0.3, 0, 0,  //
      0, 0, 0, 1, 0,        //
      0.2, 0, 0, 0, 1,      //
      0, 0.5, 0, 0, -20;
  return A;
}

}  // namespace

TEST(Linear, ZeroOrderHoldMatchesFineRK4) {
  const Eigen::MatrixXd A = test_matrix();
  Eigen::MatrixXd B(5, 2);
  B << 0, 1, 1, 0, 0, 0, 0.5, 0, 2, -1;
  const double dt = 0.05;
  const Discretized d = discretize_zoh(A, B, dt);
  Eigen::VectorXd x0(5), u(2);
  x0 << 0.3, -1.0, 2.0, 0.1, -0.4;
  u << 0.7, -0.2;
  const Eigen::VectorXd exact = d.Ad * x0 + d.Bd * u;
  const Eigen::VectorXd ref = rk4(A, B, x0, u, dt, 2000);
  EXPECT_LT((exact - ref).cwiseAbs().maxCoeff(), 1e-12);
  // Over many steps (t = 10 s) the composition stays on the RK4 trajectory.
  Eigen::VectorXd x = x0;
  for (int k = 0; k < 200; ++k) x = d.Ad * x + d.Bd * u;
  const Eigen::VectorXd ref10 = rk4(A, B, x0, u, 10.0, 200000);
  EXPECT_LT((x - ref10).norm() / ref10.norm(), 1e-9);
}

TEST(Linear, VanLoanMatchesQuadrature) {
  const Eigen::MatrixXd A = test_matrix();
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(5, 2);
  G(1, 0) = 1.0;
  G(4, 1) = 2.0;
  const Eigen::MatrixXd Q = G * G.transpose();
  const double dt = 0.1;
  const Eigen::MatrixXd Qd = van_loan_covariance(A, Q, dt);
  // Composite Simpson on integral_0^dt e^{As} Q e^{A's} ds.
  const int n = 400;
  const double h = dt / n;
  const Discretized step = discretize_zoh(A, Eigen::MatrixXd::Zero(5, 1), h);
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(5, 5), S = Eigen::MatrixXd::Zero(5, 5);
  for (int i = 0; i <= n; ++i) {
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    S += w * E * Q * E.transpose();
    E = step.Ad * E;
  }
  S *= h / 3.0;
  EXPECT_LT((Qd - S).cwiseAbs().maxCoeff(), 1e-10 * S.cwiseAbs().maxCoeff());
}

// An integrated Ornstein-Uhlenbeck process x1' = -w x1 + xi, x2' = x1 (a gust filter feeding a
// vehicle's integrator), against its closed-form covariance: a slow filter (one step of Van
// Loan's form) and one whose decay over the step is e^-100, where that form's terms are e^100.
TEST(Linear, VanLoanExactForAStiffFilterBesideAnIntegrator) {
  const double dt = 0.01;
  for (const double w : {1.0, 1e4, 1e7}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
    A(0, 0) = -w;
    A(1, 0) = 1.0;
    const double q = 2.0 * w;  // unit stationary variance of x1
    Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(2, 2);
    Q(0, 0) = q;
    const double e1 = -std::expm1(-w * dt), e2 = -std::expm1(-2.0 * w * dt);
    Eigen::Matrix2d P;
    P(0, 0) = q * e2 / (2.0 * w);
    P(0, 1) = P(1, 0) = q / w * (e1 / w - e2 / (2.0 * w));
    P(1, 1) = q / (w * w) * (dt - 2.0 * e1 / w + e2 / (2.0 * w));
    const Eigen::MatrixXd Qd = van_loan_covariance(A, Q, dt);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        EXPECT_NEAR(Qd(i, j), P(i, j), 1e-9 * std::abs(P(i, j))) << "w " << w << " (" << i << j;
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Qd).eigenvalues().minCoeff(),
              -1e-12 * Qd.norm())
        << "w " << w;
  }
}

TEST(Linear, LyapunovSolversSatisfyTheirEquations) {
  Eigen::MatrixXd A = test_matrix();
  A(2, 2) = -0.5;  // make it Hurwitz
  A(3, 3) = -0.8;
  ASSERT_LT(max_real_eigenvalue(A), 0.0);
  Eigen::MatrixXd G = Eigen::MatrixXd::Random(5, 2);
  const Eigen::MatrixXd Q = G * G.transpose();
  const Eigen::MatrixXd P = lyapunov_continuous(A, Q);
  EXPECT_LT((A * P + P * A.transpose() + Q).cwiseAbs().maxCoeff(), 1e-10);
  const Discretized d = discretize_zoh(A, Eigen::MatrixXd::Zero(5, 1), 0.05);
  const Eigen::MatrixXd Qd = van_loan_covariance(A, Q, 0.05);
  const Eigen::MatrixXd Pd = lyapunov_discrete(d.Ad, Qd);
  EXPECT_LT((d.Ad * Pd * d.Ad.transpose() + Qd - Pd).cwiseAbs().maxCoeff(), 1e-10);
  // Exact discretisation preserves the stationary covariance of the continuous system.
  EXPECT_LT((Pd - P).cwiseAbs().maxCoeff(), 1e-8 * P.cwiseAbs().maxCoeff());
}

TEST(Linear, LyapunovRefusesUnstableSystems) {
  Eigen::MatrixXd A(2, 2);
  A << 0.1, 1, -1, 0.1;
  EXPECT_THROW(lyapunov_continuous(A, Eigen::MatrixXd::Identity(2, 2)), std::domain_error);
  EXPECT_THROW(
      lyapunov_discrete(2.0 * Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(2, 2)),
      std::domain_error);
}

TEST(Linear, PsdFactorReproducesSemidefiniteMatrix) {
  Eigen::MatrixXd G = Eigen::MatrixXd::Random(6, 3);
  const Eigen::MatrixXd Q = G * G.transpose();  // rank 3
  const Eigen::MatrixXd L = psd_factor(Q);
  EXPECT_EQ(L.cols(), 3);
  EXPECT_LT((L * L.transpose() - Q).cwiseAbs().maxCoeff(), 1e-12);
}
