#pragma once
// Linear-systems algebra for the engine: exact zero-order-hold discretisation (matrix
// exponential), Van Loan's discrete noise covariance, continuous and discrete Lyapunov solvers.

#include <Eigen/Dense>

namespace drivepop::engine {

// x' = A x + B u (u held constant over each step) -> x[k+1] = Ad x[k] + Bd u[k].
struct Discretized {
  Eigen::MatrixXd Ad;
  Eigen::MatrixXd Bd;
};
Discretized discretize_zoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt);

// Covariance over one step of integral_0^dt exp(A s) Q exp(A' s) ds for continuous white noise
// of spectral density Q (= G W G'), by Van Loan's method (one matrix exponential of 2n x 2n).
Eigen::MatrixXd van_loan_covariance(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q, double dt);

// Solves A P + P A' + Q = 0 (A Hurwitz). Throws std::domain_error when A has an eigenvalue with
// real part >= 0 (no stationary covariance).
Eigen::MatrixXd lyapunov_continuous(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

// Solves P = F P F' + Q (F Schur-stable). Throws std::domain_error if |eig(F)| >= 1.
Eigen::MatrixXd lyapunov_discrete(const Eigen::MatrixXd& F, const Eigen::MatrixXd& Q);

// Largest real part of the eigenvalues of A.
double max_real_eigenvalue(const Eigen::MatrixXd& A);

// A factor L (n x r) with L L' = Q for a symmetric positive semi-definite Q, dropping
// eigen-directions below rel_tol * max eigenvalue (r = numerical rank).
Eigen::MatrixXd psd_factor(const Eigen::MatrixXd& Q, double rel_tol = 1e-10);

// F (n x keep) from the keep largest eigenpairs of the symmetric psd Q, F F^T ~ Q: the best
// rank-keep approximation. Rows where Q has a zero diagonal (states the noise does not reach)
// are exactly zero, so a stepper can skip them.
Eigen::MatrixXd dominant_factor(const Eigen::MatrixXd& Q, Eigen::Index keep);

}  // namespace drivepop::engine
