// Describing functions of the gated gains (sinusoidal and Gaussian inputs), the loop closed
// through them, and the first-harmonic limit-cycle search (docs/science/stability.md).
#include "drivepop/engine/describing_function.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

namespace drivepop::engine {

using cd = std::complex<double>;

double gated_gain_sine_df(double k, double e0, double A) {
  if (!(A > 0.0)) return e0 > 0.0 ? 0.0 : k;
  if (A < e0) return 0.0;
  const double r = e0 / A;
  return k * (1.0 - (2.0 / std::numbers::pi) * (std::asin(r) - r * std::sqrt(1.0 - r * r)));
}

double gated_gain_random_df(double k, double e0, double sigma) {
  if (!(sigma > 0.0)) return e0 > 0.0 ? 0.0 : k;
  const double R = e0 / sigma;
  // 2 (R phi(R) + 1 - Phi(R)), with 1 - Phi(R) = erfc(R / sqrt 2) / 2.
  return k * (std::sqrt(2.0 / std::numbers::pi) * R * std::exp(-0.5 * R * R) +
              std::erfc(R / std::numbers::sqrt2));
}

cd describing_loop(const VehicleResponse& g, double w, const Driver& d, double A) {
  const double a_psi = std::sqrt(std::norm(g.psi) / std::norm(g.y)) * A;
  const double ny = gated_gain_sine_df(d.k_y, d.y0, A);
  const double npsi = gated_gain_sine_df(d.k_psi, d.psi0, a_psi);
  const double tw = d.tau * w;
  return (ny * g.y + npsi * g.psi) * cd(1.0, -tw) / (1.0 + tw * tw);
}

namespace {

// N / k as a function of r = e0 / A in [0, 1], tabulated for the grid scans (linear
// interpolation; the largest error, next to r = 1, is below 1e-4 k). The refinements use
// gated_gain_sine_df itself.
class SineDfTable {
 public:
  static constexpr int kSize = 4096;
  SineDfTable() {
    for (int i = 0; i <= kSize; ++i)
      t_[i] = gated_gain_sine_df(1.0, static_cast<double>(i) / kSize, 1.0);
  }
  double operator()(double k, double e0, double A) const {
    if (!(A > e0)) return e0 > 0.0 ? 0.0 : k;
    const double x = e0 / A * kSize;
    const int i = static_cast<int>(x);
    const double f = x - i;
    return k * (t_[i] + f * (t_[std::min(i + 1, kSize)] - t_[i]));
  }

 private:
  std::array<double, kSize + 1> t_{};
};

const SineDfTable& sine_df_table() {
  static const SineDfTable table;
  return table;
}

struct Crossover {
  double w;  // phase crossover of L_N (Im L_N = 0, Re L_N < 0)
  double m;  // -Re L_N there
};

class Solver {
 public:
  // The strided grid with what L_N needs there precomputed: Gy, Gpsi, |Gpsi / Gy| and the lag.
  Solver(const LoopResponse& r, const Driver& d) : r_(r), d_(d) {
    for (std::size_t i = 0; i < r.w().size(); i += LimitCycleSearch::kFreqStride) {
      const VehicleResponse& g = r.grid()[i];
      w_.push_back(r.w()[i]);
      gy_.push_back(g.y);
      gpsi_.push_back(g.psi);
      rho_.push_back(std::sqrt(std::norm(g.psi) / std::norm(g.y)));
      const double tw = d.tau * r.w()[i];
      lag_.push_back(cd(1.0, -tw) / (1.0 + tw * tw));
      rho_max_ = std::max(rho_max_, rho_.back());
    }
  }
  std::size_t size() const { return w_.size(); }

  // L_N on the strided grid at amplitude A; false when both gates stay shut (L_N = 0).
  bool row(double A, std::vector<cd>& L) const {
    const SineDfTable& df = sine_df_table();
    const double ny = df(d_.k_y, d_.y0, A);
    if (ny == 0.0 && rho_max_ * A < d_.psi0) return false;
    L.resize(w_.size());
    for (std::size_t j = 0; j < w_.size(); ++j) {
      const double npsi = df(d_.k_psi, d_.psi0, rho_[j] * A);
      L[j] = (ny * gy_[j] + npsi * gpsi_[j]) * lag_[j];
    }
    return true;
  }

  // Phase crossovers of L_N(., A) on the (strided) grid, located by linear interpolation.
  std::vector<Crossover> on_grid(double A) const {
    std::vector<Crossover> out;
    std::vector<cd> L;
    if (!row(A, L)) return out;
    for (std::size_t j = 1; j < L.size(); ++j) {
      const cd prev = L[j - 1], cur = L[j];
      if ((prev.imag() > 0) != (cur.imag() > 0) && (prev.real() < 0 || cur.real() < 0)) {
        const double t = prev.imag() / (prev.imag() - cur.imag());
        const double lw = std::log(w_[j - 1]) + t * (std::log(w_[j]) - std::log(w_[j - 1]));
        const double re = prev.real() + t * (cur.real() - prev.real());
        if (re < 0) out.push_back({std::exp(lw), -re});
      }
    }
    return out;
  }

  // The crossover of L_N(., A) nearest w_guess, refined on the exact response.
  bool near(double A, double w_guess, Crossover& c) const {
    // Only the grid cells within kWindow of the guess are evaluated.
    const double dlog = std::log(w_[1] / w_[0]);
    const long j0 = std::lround(std::log(w_guess / w_[0]) / dlog);
    const long n = static_cast<long>(w_.size());
    const long j_lo = std::clamp(j0 - kWindow, 0L, n - 1),
               j_hi = std::clamp(j0 + kWindow, 0L, n - 1);
    const double ny = gated_gain_sine_df(d_.k_y, d_.y0, A);
    const auto L_at = [&](long j) {
      const double npsi = gated_gain_sine_df(d_.k_psi, d_.psi0, rho_[j] * A);
      return (ny * gy_[j] + npsi * gpsi_[j]) * lag_[j];
    };
    long best = -1;
    cd prev = L_at(j_lo);
    for (long j = j_lo + 1; j <= j_hi; ++j) {
      const cd cur = L_at(j);
      if ((prev.imag() > 0) != (cur.imag() > 0) && (prev.real() < 0 || cur.real() < 0) &&
          (best < 0 || std::abs(j - j0) < std::abs(best - j0)))
        best = j;
      prev = cur;
    }
    if (best < 0) return false;
    const auto im = [&](double u) {
      const double w = std::exp(u);
      return describing_loop(r_.at(w), w, d_, A).imag();
    };
    const double lo = std::log(w_[best - 1]), hi = std::log(w_[best]);
    const double wc =
        std::exp(refine_root(im, lo, hi, L_at(best - 1).imag(), L_at(best).imag(), 1e-12));
    const cd L = describing_loop(r_.at(wc), wc, d_, A);
    if (!(L.real() < 0)) return false;
    c = {wc, -L.real()};
    return true;
  }
  static constexpr long kWindow = 6;

  // Bisection in log A on m(A) - 1 along one crossover branch: at a0 the crossover near w0, at
  // a1 the one near w1 (the branch can move fast in w as a gate opens); the guess in between
  // is interpolated in log A and log w. The solution is kept only if |1 + L_N| is small there.
  bool refine(double a0, double w0, double a1, double w1, LimitCycle& out) const {
    Crossover c0, c1;
    if (!near(a0, w0, c0) || !near(a1, w1, c1)) return false;
    if ((c0.m > 1) == (c1.m > 1)) return false;
    double lo = std::log(a0), hi = std::log(a1), wlo = c0.w, whi = c1.w;
    Crossover c = c0;
    for (int it = 0; it < 40 && hi - lo > 1e-9; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (!near(std::exp(mid), std::sqrt(wlo * whi), c)) return false;
      if ((c.m > 1) == (c0.m > 1)) {
        lo = mid;
        wlo = c.w;
      } else {
        hi = mid;
        whi = c.w;
      }
    }
    const double A = std::exp(0.5 * (lo + hi)), w = c.w;
    const VehicleResponse g = r_.at(w);
    if (std::abs(1.0 + describing_loop(g, w, d_, A)) > 1e-3) return false;
    out = {A, std::abs(g.psi) / std::abs(g.y) * A, w, false};
    return true;
  }

  // The cycle at amplitude ~A: the grid crossover with m nearest 1, polished by refine() in a
  // bracket of +-2, 8 or 25 % (the grid's interpolation can be off by a few per cent next to a
  // gate's kink); kept at the grid's estimate when no bracket straddles m = 1.
  bool cycle_at(double A, LimitCycle& out) const {
    const std::vector<Crossover> all = on_grid(A);
    const Crossover* best = nullptr;
    for (const auto& x : all)
      if (!best || std::abs(std::log(x.m)) < std::abs(std::log(best->m))) best = &x;
    if (!best || std::abs(std::log(best->m)) > 0.1) return false;
    for (double f : {1.02, 1.08, 1.25})
      if (refine(A / f, best->w, A * f, best->w, out)) return true;
    const VehicleResponse g = r_.at(best->w);
    out = {A, std::abs(g.psi) / std::abs(g.y) * A, best->w, false};
    return true;
  }

  // Half the number of unstable closed-loop poles of the quasi-linear loop at amplitude A, by
  // Nyquist: P = 0 (the double integrator indented around), each crossing of the negative real
  // axis left of -1 counts +1 when Im L_N goes from - to + (phase falling through -180 deg),
  // -1 the other way, and the curve's start at w -> 0 counts +1 when it leaves -inf above the
  // axis (phase below -180 deg there).
  int unstable_pairs(double A) const {
    std::vector<cd> L;
    if (!row(A, L)) return 0;
    int z = L[0].real() < -1 && L[0].imag() > 0 ? 1 : 0;
    for (std::size_t j = 1; j < L.size(); ++j) {
      const cd prev = L[j - 1], cur = L[j];
      if ((prev.imag() > 0) != (cur.imag() > 0)) {
        const double t = prev.imag() / (prev.imag() - cur.imag());
        if (prev.real() + t * (cur.real() - prev.real()) < -1) z += cur.imag() > 0 ? 1 : -1;
      }
    }
    return z;
  }

 private:
  const LoopResponse& r_;
  const Driver& d_;
  std::vector<double> w_, rho_;
  std::vector<cd> gy_, gpsi_, lag_;
  double rho_max_ = 0.0;
};

}  // namespace

// Where the quasi-linear loop's count of unstable poles changes between two amplitudes, a cycle
// lies between: bisection on the count, then the crossing nearest -1 there is polished on the
// exact response (bisection on m - 1 along its branch). Stable when the count falls as the
// amplitude grows through the cycle (Loeb's criterion in its Nyquist form).
std::vector<LimitCycle> predict_limit_cycles(const LoopResponse& r, const Driver& d) {
  std::vector<LimitCycle> cycles;
  if (d.y0 <= 0.0 && d.psi0 <= 0.0) return cycles;  // linear: N constant, no cycle
  const Solver s(r, d);
  // The log grid of amplitudes plus points just above the position gate, where the count
  // jumps (the gate opens) and may fall back within a few per cent (a cycle next to the gate).
  const double lo = std::log(LimitCycleSearch::kLowFt), hi = std::log(LimitCycleSearch::kHighFt);
  std::vector<double> grid;
  grid.reserve(static_cast<std::size_t>(LimitCycleSearch::kAmplitudes) + 7);
  for (int i = 0; i < LimitCycleSearch::kAmplitudes; ++i)
    grid.push_back(lo + (hi - lo) * i / (LimitCycleSearch::kAmplitudes - 1));
  if (d.y0 > 0.0)
    for (double f : {-1e-6, 1e-6, 3e-3, 1e-2, 3e-2, 0.1, 0.2})
      if (std::log(d.y0 * (1 + f)) > lo && std::log(d.y0 * (1 + f)) < hi)
        grid.push_back(std::log(d.y0 * (1 + f)));
  std::sort(grid.begin(), grid.end());
  int z_prev = s.unstable_pairs(std::exp(grid[0]));
  for (std::size_t i = 1; i < grid.size(); ++i) {
    const int z = s.unstable_pairs(std::exp(grid[i]));
    // The count jumps where the position gate opens (N_y leaves 0: a zero-frequency drift, no
    // cycle): that bracket, [y0 (1 - 1e-6), y0 (1 + 1e-6)], is skipped.
    const bool gate = d.y0 > 0.0 && grid[i - 1] < std::log(d.y0) && grid[i] > std::log(d.y0) &&
                      grid[i] - grid[i - 1] < 3e-6;
    if (z == z_prev || gate) {
      z_prev = z;
      continue;
    }
    double a = grid[i - 1], b = grid[i];
    while (b - a > 1e-5) {
      const double mid = 0.5 * (a + b);
      (s.unstable_pairs(std::exp(mid)) == z_prev ? a : b) = mid;
    }
    const double A = std::exp(0.5 * (a + b));
    LimitCycle lc;
    if (s.cycle_at(A, lc)) {
      lc.stable = z < z_prev;
      cycles.push_back(lc);
    }
    z_prev = z;
  }
  return cycles;
}

}  // namespace drivepop::engine
