#pragma once
// Statistical linearisation of the driver's gates (eq. 5) in the stationary random loop: the fast
// approximation of a threshold driver's mean squares (docs/science/calibration.md).
//
// Each gate f(e) = k e [|e| >= e0] is replaced by its random-input describing function
// N = k / H(R)^2 at R = e0 / sigma_e (Booton; describing_function.hpp), sigma_e the rms of the
// gate's input in the linearised loop itself: a fixed point, iterated with the continuous
// Lyapunov equation. Plain linearisation drops the gate's distortion d = f(e) - N e, which is
// uncorrelated with e but not small: var d = N (k - N) sigma_e^2 (since E[f^2] = k N sigma_e^2).
// With `remnant` (Gaussian closure) each gate's distortion is added at the lag's input as an
// independent first-order noise of that variance whose correlation time is that of the
// distortion's leading (cubic) Hermite term, T_d = integral_0^inf rho_e(t)^3 dt, rho_e the gate
// input's autocorrelation in the linearised loop (exact for the cubic term's low-frequency power
// when rho_e is exponential; an approximation otherwise: tests/engine/quasilinear_test.cpp
// measures it against Monte Carlo).

#include <array>

#include "drivepop/engine/closed_loop.hpp"

namespace drivepop::engine {

struct QuasiLinearOptions {
  bool remnant = true;       // Gaussian closure: the gates' distortion as remnant noise
  int max_iterations = 200;  // of the fixed point (Anderson-accelerated)
  double tolerance = 1e-10;  // on the change of ln sigma_e, ln sigma_psi and ln T_d
  double relaxation = 1.0;   // plain step fraction (when Anderson's extrapolation is not used)
  // T_d is integrated exactly in the eigenbasis of the linearised loop; where that basis is
  // unusable (defective), by the trapezoid rule on [0, horizon_s] with this step.
  double horizon_s = 60.0;
  double horizon_step_s = 0.02;
};

struct QuasiLinearMoments {
  StationaryMoments moments{};
  std::array<double, 2> sigma{};           // rms of the gate inputs e = y - y_m (ft), psi (deg)
  std::array<double, 2> gain{};            // equivalent gains N_y (deg/ft), N_psi (deg/deg)
  std::array<double, 2> remnant_ms{};      // var of the distortion at the lag input, deg^2
  std::array<double, 2> remnant_corr_s{};  // its correlation time T_d, s
  int iterations = 0;
};

// The loop's driver's gates linearised as above; the loop's random processes (make-work, drift,
// noise gust) as in ClosedLoop. Throws std::domain_error if the linearised loop is unstable at
// some iterate or the fixed point does not converge (a threshold driver near a limit cycle).
QuasiLinearMoments stationary_quasilinear(const ClosedLoop& loop,
                                          const QuasiLinearOptions& opt = {});

}  // namespace drivepop::engine
