#include "drivepop/engine/linear.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>

namespace drivepop::engine {

Discretized discretize_zoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * dt;
  M.topRightCorner(n, m) = B * dt;
  const Eigen::MatrixXd E = M.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

namespace {

// One Van Loan step over h: exp(A h) and the covariance over h, and the growth
// ||exp(-A h)||_1 ||exp(A h)||_1 of the block exponential's terms. The covariance is a product
// whose factors are that large, so its rounding error is about eps * growth * ||Q h||.
struct VanLoanStep {
  Eigen::MatrixXd F, Qd;
  double growth;
};

VanLoanStep van_loan_step(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q, double h) {
  const Eigen::Index n = A.rows();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  M.topLeftCorner(n, n) = -A * h;
  M.topRightCorner(n, n) = Q * h;
  M.bottomRightCorner(n, n) = A.transpose() * h;
  const Eigen::MatrixXd E = M.exp();
  VanLoanStep s;
  s.F = E.bottomRightCorner(n, n).transpose();  // exp(A h)
  s.Qd = s.F * E.topRightCorner(n, n);
  const auto norm1 = [](const Eigen::MatrixXd& X) {
    return X.cwiseAbs().colwise().sum().maxCoeff();
  };
  s.growth = norm1(E.topLeftCorner(n, n)) * norm1(s.F);
  return s;
}

// Beyond this growth the one-step form loses more than six of double's sixteen digits.
constexpr double kMaxVanLoanGrowth = 1e6;
constexpr int kMaxHalvings = 1100;  // dt / 2^k stays a normal double

}  // namespace

Eigen::MatrixXd van_loan_covariance(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q, double dt) {
  const auto accurate = [](const VanLoanStep& s) { return s.growth <= kMaxVanLoanGrowth; };
  VanLoanStep s = van_loan_step(A, Q, dt);
  if (accurate(s)) return 0.5 * (s.Qd + s.Qd.transpose());
  // A stiff A (a noise filter far faster than the step: exp(-A dt) ~ e^70): the covariance over
  // h = dt / 2^k, where the one-step form is accurate, then doubled k times by the exact
  // Qd(2h) = Qd(h) + F(h) Qd(h) F(h)', F(2h) = F(h)^2 (sums of positive semi-definite terms).
  // Start near where the one-step form is accurate (its growth is at most e^(2 ||A h||_1)).
  const double norm = (A * dt).cwiseAbs().colwise().sum().maxCoeff();
  int k = std::isfinite(norm) && norm > 1.0 ? static_cast<int>(std::ceil(std::log2(norm))) - 1 : 0;
  k = std::clamp(k, 0, kMaxHalvings - 1);
  while (!accurate(s) && k < kMaxHalvings) {
    ++k;
    s = van_loan_step(A, Q, std::ldexp(dt, -k));
  }
  Eigen::MatrixXd Qd = 0.5 * (s.Qd + s.Qd.transpose());
  for (int i = 0; i < k; ++i) {
    const Eigen::MatrixXd next = Qd + s.F * Qd * s.F.transpose();
    Qd = 0.5 * (next + next.transpose());
    s.F = s.F * s.F;
  }
  return Qd;
}

double max_real_eigenvalue(const Eigen::MatrixXd& A) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().real().maxCoeff();
}

namespace {
// vec(P) column-major: P solves K vec(P) = vec(Q) with K the n^2 x n^2 Kronecker system
// (n <= ~12 here, so n^2 <= 144). Each thread keeps one system and its LU and reuses their
// storage: a Lyapunov solve runs once per loop and evaluation in the calibration, and a fresh
// pair of ~120-160 KiB blocks per call made glibc hand the heap's top back to the system and
// fault it in again every time (most of the calibration's run time). K is filled entry by entry
// with the operations the explicit Kronecker products did (x_ij y_kl products, then their sum
// and sign), so the solution's bits are those of the former temporaries.
struct KroneckerSystem {
  Eigen::MatrixXd K;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
};

KroneckerSystem& thread_system(Eigen::Index n) {
  thread_local KroneckerSystem s;
  s.K.resize(n * n, n * n);
  return s;
}

// K(i n + k, j n + l) from (X_ij, Y_kl), for every i, j, k, l in [0, n).
template <class Entry>
void fill_system(Eigen::MatrixXd& K, Eigen::Index n, Entry entry) {
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index l = 0; l < n; ++l)
      for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index k = 0; k < n; ++k) K(i * n + k, j * n + l) = entry(i, j, k, l);
}

Eigen::MatrixXd solve_vec(KroneckerSystem& s, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = Q.rows();
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n);
  s.lu.compute(s.K);
  const Eigen::VectorXd p = s.lu.solve(q);
  Eigen::MatrixXd P = Eigen::Map<const Eigen::MatrixXd>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

double identity(Eigen::Index a, Eigen::Index b) {
  return a == b ? 1.0 : 0.0;
}
}  // namespace

Eigen::MatrixXd lyapunov_continuous(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const double mr = max_real_eigenvalue(A);
  if (!(mr < 0.0)) {
    std::ostringstream os;
    os << "lyapunov_continuous: max Re(eig(A)) = " << mr << " violates < 0 (no stationary state)";
    throw std::domain_error(os.str());
  }
  const Eigen::Index n = A.rows();
  KroneckerSystem& s = thread_system(n);
  // K = -(I (x) A + A (x) I)
  fill_system(s.K, n, [&](Eigen::Index i, Eigen::Index j, Eigen::Index k, Eigen::Index l) {
    return -(identity(i, j) * A(k, l) + A(i, j) * identity(k, l));
  });
  return solve_vec(s, Q);
}

Eigen::MatrixXd lyapunov_discrete(const Eigen::MatrixXd& F, const Eigen::MatrixXd& Q) {
  const double rho =
      Eigen::EigenSolver<Eigen::MatrixXd>(F, false).eigenvalues().cwiseAbs().maxCoeff();
  if (!(rho < 1.0)) {
    std::ostringstream os;
    os << "lyapunov_discrete: spectral radius " << rho << " violates < 1 (no stationary state)";
    throw std::domain_error(os.str());
  }
  const Eigen::Index n = F.rows();
  KroneckerSystem& s = thread_system(n);
  // K = I - F (x) F
  fill_system(s.K, n, [&](Eigen::Index i, Eigen::Index j, Eigen::Index k, Eigen::Index l) {
    return identity(i * n + k, j * n + l) - F(i, j) * F(k, l);
  });
  return solve_vec(s, Q);
}

Eigen::MatrixXd psd_factor(const Eigen::MatrixXd& Q, double rel_tol) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Q + Q.transpose()));
  const Eigen::VectorXd& w = es.eigenvalues();  // ascending
  const double wmax = w.size() ? w.maxCoeff() : 0.0;
  Eigen::Index keep = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i)
    if (w(i) > rel_tol * wmax && w(i) > 0.0) ++keep;
  Eigen::MatrixXd L(Q.rows(), keep);
  Eigen::Index c = 0;
  for (Eigen::Index i = w.size() - 1; i >= 0; --i)  // largest first
    if (w(i) > rel_tol * wmax && w(i) > 0.0)
      L.col(c++) = es.eigenvectors().col(i) * std::sqrt(w(i));
  return L;
}

Eigen::MatrixXd dominant_factor(const Eigen::MatrixXd& Q, Eigen::Index keep) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Q + Q.transpose()));
  const Eigen::Index n = Q.rows();
  Eigen::MatrixXd F(n, keep);
  for (Eigen::Index c = 0; c < keep; ++c) {
    const Eigen::Index i = n - 1 - c;  // eigenvalues ascending: largest first
    F.col(c) = es.eigenvectors().col(i) * std::sqrt(std::max(0.0, es.eigenvalues()(i)));
  }
  for (Eigen::Index r = 0; r < n; ++r)
    if (Q(r, r) == 0.0) F.row(r).setZero();
  return F;
}

}  // namespace drivepop::engine
