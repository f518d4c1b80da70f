#pragma once
// Describing functions of the driver's gated gain f(e) = k e [|e| >= e0] (eq. 5) and the
// limit cycles they predict for the two-gate loop (docs/stability.md has the derivations).
//
// Sinusoidal input e = A sin(theta), first harmonic (r = e0 / A):
//   N(A) = 0 for A < e0,   N(A) = k [1 - (2/pi) (asin r - r sqrt(1 - r^2))] for A >= e0,
// increasing from 0 at A = e0 to k as A -> inf (a dead zone would have + r sqrt(1 - r^2)).
// Gaussian input of standard deviation sigma (Booton's random-input describing function,
// R = e0 / sigma):
//   N_R(sigma) = E[e f(e)] / E[e^2] = k [sqrt(2/pi) R exp(-R^2/2) + 2 (1 - Phi(R))] = k / H(R)^2
// with the thesis's H(R) of eq. 26 (H is the gain that restores the gated output's RMS,
// N_R the one that minimises the mean-square error of the linear fit).

#include <optional>
#include <vector>

#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/margins.hpp"

namespace drivepop::engine {

double gated_gain_sine_df(double k, double e0, double amplitude);
double gated_gain_random_df(double k, double e0, double sigma);

// A limit cycle predicted by the harmonic balance 1 + L_N(jw, A) = 0 of the two-gate loop.
// Approximation (two-input describing function): the lateral error and the yaw are taken as
// sinusoids of one frequency w whose amplitudes are in the vehicle's ratio,
// A_psi = |Gpsi(jw) / Gy(jw)| A_y, each gate replaced by its own describing function:
//   L_N(jw, A_y) = (N_y(A_y) Gy(jw) + N_psi(A_psi) Gpsi(jw)) / (tau jw + 1).
// Stability by Loeb's criterion: with F(A, w) = 1 + L_N(jw, A) = U + jV, the cycle is stable
// when U_A V_w - U_w V_A > 0 (an amplitude a little above the cycle's sees a decaying envelope,
// one a little below a growing one). Where L_N crosses the negative real axis with falling
// phase (V_w > 0) this is the familiar rule "stable when -m(A), the crossing, leaves the -1
// point behind as A grows"; where the phase rises through -180 deg (the low-frequency crossing
// that the yaw gate produces) the rule is reversed.
struct LimitCycle {
  double amplitude_ft;    // A_y, lateral position (error) amplitude
  double amplitude_deg;   // A_psi, yaw amplitude
  double freq_rad_per_s;  // w
  bool stable;
};

// Every cycle found with A_y in [kLowFt, kHighFt] (log grid, refined by bisection), in
// increasing amplitude. A driver without thresholds has none (N constant).
struct LimitCycleSearch {
  static constexpr double kLowFt = 1e-3, kHighFt = 1e2;
  static constexpr int kAmplitudes = 41;  // 8 a decade
  static constexpr int kFreqStride = 4;   // every 4th point of LoopResponse's grid (25 a decade)
};
std::vector<LimitCycle> predict_limit_cycles(const LoopResponse& r, const Driver& d);

// Multi-harmonic balance of the two-gate loop (docs/stability.md §3, "Beyond the first
// harmonic"): the steering of the cycle is taken as its odd harmonics 1, 3, ..., max_harmonic
// (half-wave symmetric), D(t) = Re sum_k D_k e^{jkwt} with D_1 real > 0; y and psi follow from
// the vehicle's response at each kw; each gate acts on its true (non-sinusoidal) input, sampled
// at `samples` points a period with the threshold crossings located within a sample; and
// D_k = -Lag(kw) F_k, F_k the k-th harmonic of the gates' output. Solved for (w, D_1, D_3, ...)
// by Levenberg-Marquardt from the first-harmonic cycle `start` (a few starts around it); the
// residual is scaled by D_1 so that the trivial solution (both gates shut) is not one. Returns
// the cycle with amplitude_ft, amplitude_deg the fundamentals of y and psi, w the frequency and
// `stable` as in `start` (not re-derived), or nothing when it does not converge (|residual| >
// 1e-8). About 1-10 ms a cycle: for single drivers, not for the population map.
std::optional<LimitCycle> harmonic_balance_cycle(const LoopResponse& r, const Driver& d,
                                                 const LimitCycle& start, int max_harmonic = 5,
                                                 int samples = 2048);

// The quasi-linear open loop L_N(jw, A_y) of the two-gate driver.
std::complex<double> describing_loop(const VehicleResponse& g, double w, const Driver& d,
                                     double amplitude_ft);

}  // namespace drivepop::engine
