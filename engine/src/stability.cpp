#include "drivepop/engine/stability.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace drivepop::engine {

Eigen::MatrixXd linear_loop_matrix(const Vehicle& v, double k_y, double k_psi, double tau) {
  if (!(tau >= 0.0)) throw std::invalid_argument("linear_loop_matrix: tau must be >= 0");
  const Eigen::Index nv = v.states();
  const Eigen::RowVectorXd K = -k_y * v.c_lat() - k_psi * v.c_yaw();
  if (tau == 0.0) return v.A() + v.B() * K;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nv + 1, nv + 1);
  A.topLeftCorner(nv, nv) = v.A();
  A.topRightCorner(nv, 1) = v.B();
  A.bottomLeftCorner(1, nv) = K / tau;
  A(nv, nv) = -1.0 / tau;
  return A;
}

namespace {

// Eigenvalues only; fixed sizes for the common loops (vehicle of 4 states + lag, 2 + lag) let
// Eigen avoid heap allocation and unroll (the sweep solves one per (driver, variant) pair).
template <int N>
Eigen::VectorXcd eigenvalues_fixed(const Eigen::MatrixXd& m) {
  const Eigen::Matrix<double, N, N> f = m;
  return Eigen::EigenSolver<Eigen::Matrix<double, N, N>>(f, false).eigenvalues();
}

Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& m) {
  switch (m.rows()) {
    case 3:
      return eigenvalues_fixed<3>(m);
    case 5:
      return eigenvalues_fixed<5>(m);
    default:
      return Eigen::EigenSolver<Eigen::MatrixXd>(m, false).eigenvalues();
  }
}

}  // namespace

LinearStability stability_of(const Eigen::MatrixXd& loop) {
  const Eigen::VectorXcd ev = eigenvalues(loop);
  LinearStability s{-std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity(), 0.0};
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    const double re = ev(i).real(), mag = std::abs(ev(i));
    s.max_real = std::max(s.max_real, re);
    const double zeta = mag > 0.0 ? -re / mag : 0.0;
    if (zeta < s.damping) {
      s.damping = zeta;
      s.freq_rad_per_s = mag;
    }
  }
  return s;
}

LinearStability linear_stability(const Vehicle& v, const Driver& d) {
  return stability_of(linear_loop_matrix(v, d.k_y, d.k_psi, d.tau));
}

}  // namespace drivepop::engine
