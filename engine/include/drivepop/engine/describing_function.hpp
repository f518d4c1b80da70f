#pragma once
// Describing functions of the driver's gated gain f(e) = k e [|e| >= e0] (eq. 5) and the
// limit cycles they predict for the two-gate loop (docs/science/stability.md has the derivations).
//
// Sinusoidal input e = A sin(theta), first harmonic (r = e0 / A):
//   N(A) = 0 for A < e0,   N(A) = k [1 - (2/pi) (asin r - r sqrt(1 - r^2))] for A >= e0,
// increasing from 0 at A = e0 to k as A -> inf (a dead zone would have + r sqrt(1 - r^2)).
// Gaussian input of standard deviation sigma (Booton's random-input describing function,
// R = e0 / sigma):
//   N_R(sigma) = E[e f(e)] / E[e^2] = k [sqrt(2/pi) R exp(-R^2/2) + 2 (1 - Phi(R))] = k / H(R)^2
// with the thesis's H(R) of eq. 26 (H is the gain that restores the gated output's RMS,
// N_R the one that minimises the mean-square error of the linear fit).

#include <complex>
#include <cstdint>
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

// Harmonics of the gated gain f = k s [|s| >= e0] of a half-wave symmetric input
// s(theta) = Re sum_h x[h] e^{j (2h+1) theta}, h = 0..x.size()-1 (at most kMaxHarmonics):
// f = Re sum_h F[h] e^{j (2h+1) theta} + the odd harmonics above, which are not returned (f is
// half-wave symmetric too: no even ones). In closed form between the threshold crossings
// (the integral of a trigonometric polynomial), which are bracketed on a grid of
// kGateSearchPoints a half period and refined by safeguarded Newton to 1e-12 rad; an excursion
// beyond e0 narrower than the grid's step can be missed (its share of F is below about
// k e0 pi / kGateSearchPoints). F is continuous in x. e0 <= 0: F = k x.
inline constexpr int kMaxHarmonics = 8;  // odd harmonics 1, 3, ..., 15
inline constexpr int kGateSearchPoints = 64;
std::vector<std::complex<double>> gated_gain_harmonics(double k, double e0,
                                                       const std::vector<std::complex<double>>& x);

// Multi-harmonic balance of the two-gate loop (docs/science/stability.md §3, "Beyond the first
// harmonic"): the steering of the cycle is taken as its odd harmonics 1, 3, ..., max_harmonic
// (half-wave symmetric), D(t) = Re sum_k D_k e^{jkwt} with D_1 real > 0; y and psi follow from
// the vehicle's response at each kw; each gate acts on its true (non-sinusoidal) input
// (gated_gain_harmonics, closed form); and D_k = -Lag(kw) F_k, F_k the k-th harmonic of the
// gates' output. The residual (D_k + Lag(kw) F_k) / D_1 (scaled by D_1 so that the trivial
// solution, both gates shut, is not one) is solved for (log w, D_1, D_3, ...) by
// Levenberg-Marquardt with a trust region on each step, by continuation in the harmonic count:
// from the first-harmonic cycle `start` with harmonic 1 alone (the first-harmonic balance
// itself), then 1, 3, then 1, 3, 5, ... each from the last; a stage that stalls is retried by
// homotopy, the new harmonic's gate term scaled by 1/4, 1/2, 3/4, 1. A converged cycle is kept
// only if it stays near `start` (the guard against a jump to another solution branch).
enum class RefineStatus : std::int8_t {
  kNone = 0,          // not attempted (no stable first-harmonic cycle)
  kRefined = 1,       // converged and within the guard
  kNotConverged = 2,  // a continuation stage did not bring the residual below tolerance
  kRejected = 3,      // converged, but far from the first-harmonic cycle (see reason)
  kNoStart = 4,       // the first-harmonic cycle is the search grid's estimate, where no
                      // amplitude balances exactly (|1 + L_N| > 1e-3: the creep at y0)
};
struct HarmonicBalanceOptions {
  int max_harmonic = 5;     // odd, 1..2 kMaxHarmonics - 1
  double tolerance = 1e-9;  // on the scaled residual's 2-norm
  // Guard: the refined w and A_y within this factor of the first-harmonic ones, and y's
  // fundamental larger than each of its higher harmonics.
  double max_shift = 1.5;
  int max_iterations = 40;  // per continuation stage
};
struct RefinedCycle {
  RefineStatus status = RefineStatus::kNone;
  LimitCycle cycle{};       // amplitude_ft, amplitude_deg: y's and psi's fundamentals
  double residual = 0.0;    // the last stage's scaled residual norm
  int harmonics = 0;        // odd harmonics in the last stage attempted
  const char* reason = "";  // why not refined
  std::vector<std::complex<double>> steering;  // D_1, D_3, ... (deg) when converged
};
RefinedCycle refine_limit_cycle(const LoopResponse& r, const Driver& d, const LimitCycle& start,
                                const HarmonicBalanceOptions& options = {});

// The refined cycle (refine_limit_cycle with max_harmonic) when its status is kRefined, with
// `stable` copied from `start` (not re-derived), else nothing. Throws std::invalid_argument
// for a max_harmonic that is even, < 1 or > 2 kMaxHarmonics - 1. About 0.1-0.5 ms a cycle
// (bench: BM_RefineLimitCycle), comparable to predict_limit_cycles itself.
std::optional<LimitCycle> harmonic_balance_cycle(const LoopResponse& r, const Driver& d,
                                                 const LimitCycle& start, int max_harmonic = 5);

// The quasi-linear open loop L_N(jw, A_y) of the two-gate driver.
std::complex<double> describing_loop(const VehicleResponse& g, double w, const Driver& d,
                                     double amplitude_ft);

}  // namespace drivepop::engine
