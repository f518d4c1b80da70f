#pragma once
// Linear stability of a (driver, vehicle) pair: the eigenvalues of the threshold-free loop,
// vehicle (n states) + the driver's first-order lag (1 state), without the random processes.

#include <Eigen/Dense>
#include <limits>

#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::engine {

struct LinearStability {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double max_real = kNaN;        // largest real part of the loop's eigenvalues, 1/s (< 0: stable)
  double damping = kNaN;         // damping ratio -Re(l)/|l| of the least damped mode
  double freq_rad_per_s = kNaN;  // natural frequency |l| of that mode, rad/s
};

// Loop matrix for delta = -(k_y y + k_psi psi) through tau s + 1. tau == 0 gives the loop
// without lag (vehicle states only), as in eq. 9's analysis.
Eigen::MatrixXd linear_loop_matrix(const Vehicle& v, double k_y, double k_psi, double tau);

// Eigenvalues of a loop matrix. Up to 8 x 8 (the loops: 5 and 3): Hessenberg reduction and the
// Francis double-shift QR iteration on plain arrays (a few times faster than Eigen's general
// EigenSolver, which it falls back to for larger, non-finite or non-converging matrices).
// Order unspecified.
Eigen::VectorXcd loop_eigenvalues(const Eigen::MatrixXd& m);

LinearStability stability_of(const Eigen::MatrixXd& loop);
LinearStability linear_stability(const Vehicle& v, const Driver& d);

}  // namespace drivepop::engine
