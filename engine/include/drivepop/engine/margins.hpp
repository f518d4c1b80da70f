#pragma once
// The linear loop broken at the steering input and its stability margins
// (docs/science/stability.md).
//
// Open loop, input the total steering D, output the driver's lagged correction:
//   L(s) = (k_y Gy(s) + k_psi Gpsi(s)) / (tau s + 1),   Gy = c_lat (sI - A)^-1 B,
//   Gpsi = c_yaw (sI - A)^-1 B,
// so that the closed loop delta = -L-output has the characteristic equation 1 + L(s) = 0 and the
// eigenvalues of linear_loop_matrix(). For the carson and double-integrator vehicles
// Gpsi = k1 s Gy, so L(s) = (k_y + k_psi k1 s) Gy(s) / (tau s + 1) (docs/science/stability.md); for
// the bicycle model the yaw output is used as it is.

#include <complex>
#include <functional>
#include <limits>
#include <vector>

#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::engine {

// The vehicle's frequency response at s = jw: Gy (ft/deg) and Gpsi (deg/deg).
struct VehicleResponse {
  std::complex<double> y, psi;
};

// C (jwI - A)^-1 B from the state-space model (one complex LU solve). w > 0.
VehicleResponse vehicle_response(const Vehicle& v, double w_rad_per_s);

// The open loop at s = jw from the vehicle's response there.
inline std::complex<double> open_loop(const VehicleResponse& g, double w, double k_y, double k_psi,
                                      double tau) {
  // Division by 1 + j tau w written out (std::complex division handles infinities, slowly).
  const double tw = tau * w;
  return (k_y * g.y + k_psi * g.psi) * std::complex<double>(1.0, -tw) / (1.0 + tw * tw);
}

// A vehicle's response on a fixed log-spaced frequency grid (shared by every driver of a
// variant: the driver enters L only through k_y, k_psi and tau) plus exact evaluation between.
class LoopResponse {
 public:
  static constexpr double kLowRadPerS = 1e-3, kHighRadPerS = 1e3;
  static constexpr int kPoints = 601;  // 100 points a decade

  explicit LoopResponse(const Vehicle& v);
  const Vehicle& vehicle() const { return vehicle_; }
  const std::vector<double>& w() const { return w_; }
  const std::vector<VehicleResponse>& grid() const { return g_; }
  VehicleResponse at(double w) const { return vehicle_response(vehicle_, w); }

 private:
  Vehicle vehicle_;
  std::vector<double> w_;
  std::vector<VehicleResponse> g_;
};

// Margins of an open loop L (negative feedback, 1 + L = 0):
// * gain_margin_db = 20 log10 g*, g* = 1/|L(jw_pc)| at a phase crossover w_pc (L(jw_pc) real
//   and negative). Stable loop: the smallest g* > 1 (gain increase to instability, > 0 dB);
//   unstable loop: the largest g* < 1 (< 0 dB). +inf (stable) or NaN (unstable) when there is
//   no such crossover on the grid.
// * phase_margin_deg = 180 + arg L(jw_c), wrapped to (-180, 180], at the highest gain crossover
//   w_c (|L(jw_c)| = 1); delay_margin_s = phase margin in rad / w_c (the extra pure delay that
//   puts the loop at the edge; negative when the phase margin is). NaN without a crossover on
//   the grid (it lies outside the analysed band: the margin is not measured).
struct Margins {
  double gain_margin_db = std::numeric_limits<double>::quiet_NaN();
  double phase_crossover_rad_per_s = std::numeric_limits<double>::quiet_NaN();
  double phase_margin_deg = std::numeric_limits<double>::quiet_NaN();
  double gain_crossover_rad_per_s = std::numeric_limits<double>::quiet_NaN();
  double delay_margin_s = std::numeric_limits<double>::quiet_NaN();
};

// The general form: L sampled on an increasing frequency grid (crossovers are bracketed there)
// and evaluated exactly by `exact` to refine them (Illinois regula falsi on log w, to 1e-10).
// `stable` is whether the closed loop is stable (from its eigenvalues).
Margins margins_from_response(const std::vector<double>& w,
                              const std::vector<std::complex<double>>& samples,
                              const std::function<std::complex<double>(double)>& exact,
                              bool stable);

// The driver's loop on the vehicle of `r` (stability from linear_stability()).
Margins loop_margins(const LoopResponse& r, double k_y, double k_psi, double tau, bool stable);

// Root of f on [lo, hi] (f(lo), f(hi) of opposite sign) by Illinois regula falsi; shared by the
// margin and describing-function solvers.
double refine_root(const std::function<double(double)>& f, double lo, double hi, double f_lo,
                   double f_hi, double rel_tol = 1e-10, int max_iter = 60);

}  // namespace drivepop::engine
