#include "drivepop/engine/describing_function.hpp"

#include <cmath>
#include <numbers>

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
  const double a_psi = std::abs(g.psi) / std::abs(g.y) * A;
  const double ny = gated_gain_sine_df(d.k_y, d.y0, A);
  const double npsi = gated_gain_sine_df(d.k_psi, d.psi0, a_psi);
  return (ny * g.y + npsi * g.psi) / cd(1.0, d.tau * w);
}

namespace {

struct Crossover {
  double w;  // phase crossover of L_N (Im L_N = 0, Re L_N < 0)
  double m;  // -Re L_N there
};

class Solver {
 public:
  Solver(const LoopResponse& r, const Driver& d) : r_(r), d_(d) {}

  // Phase crossovers of L_N(., A) on the (strided) grid, located by linear interpolation.
  std::vector<Crossover> on_grid(double A) const {
    std::vector<Crossover> out;
    const auto& w = r_.w();
    const auto& g = r_.grid();
    const int s = LimitCycleSearch::kFreqStride;
    cd prev = describing_loop(g[0], w[0], d_, A);
    for (std::size_t i = s; i < w.size(); i += s) {
      const cd cur = describing_loop(g[i], w[i], d_, A);
      if ((prev.imag() > 0) != (cur.imag() > 0) && (prev.real() < 0 || cur.real() < 0)) {
        const double t = prev.imag() / (prev.imag() - cur.imag());
        const double lw = std::log(w[i - s]) + t * (std::log(w[i]) - std::log(w[i - s]));
        const double re = prev.real() + t * (cur.real() - prev.real());
        if (re < 0) out.push_back({std::exp(lw), -re});
      }
      prev = cur;
    }
    return out;
  }

  // The crossover of L_N(., A) nearest w_guess, refined on the exact response.
  bool near(double A, double w_guess, Crossover& c) const {
    const std::vector<Crossover> all = on_grid(A);
    const Crossover* best = nullptr;
    for (const auto& x : all)
      if (!best || std::abs(std::log(x.w / w_guess)) < std::abs(std::log(best->w / w_guess)))
        best = &x;
    if (!best) return false;
    const auto im = [&](double u) {
      const double w = std::exp(u);
      return describing_loop(r_.at(w), w, d_, A).imag();
    };
    const double step = 2 * LimitCycleSearch::kFreqStride * std::log(r_.w()[1] / r_.w()[0]);
    double lo = std::log(best->w) - step, hi = std::log(best->w) + step;
    const double flo = im(lo), fhi = im(hi);
    double wc = best->w;
    if ((flo > 0) != (fhi > 0)) wc = std::exp(refine_root(im, lo, hi, flo, fhi, 1e-12));
    const cd L = describing_loop(r_.at(wc), wc, d_, A);
    if (!(L.real() < 0)) return false;
    c = {wc, -L.real()};
    return true;
  }

  // Bisection in log A on m(A) - 1 along one crossover branch: at a0 the crossover near w0, at
  // a1 the one near w1 (the branch can move fast in w as a gate opens); the guess in between
  // is interpolated in log A and log w. The solution is kept only if |1 + L_N| is small there.
  bool refine(double a0, double w0, double a1, double w1, LimitCycle& out) const {
    Crossover c0, c1;
    if (!near(a0, w0, c0) || !near(a1, w1, c1)) return false;
    if ((c0.m > 1) == (c1.m > 1)) return false;
    double lo = std::log(a0), hi = std::log(a1), wlo = c0.w, whi = c1.w;
    Crossover c = c0;
    for (int it = 0; it < 60 && hi - lo > 1e-11; ++it) {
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
  // bracket of +-1 % (kept at the grid's estimate when the bracket does not straddle m = 1).
  bool cycle_at(double A, LimitCycle& out) const {
    const std::vector<Crossover> all = on_grid(A);
    const Crossover* best = nullptr;
    for (const auto& x : all)
      if (!best || std::abs(std::log(x.m)) < std::abs(std::log(best->m))) best = &x;
    if (!best || std::abs(std::log(best->m)) > 0.1) return false;
    if (refine(A * 0.99, best->w, A * 1.01, best->w, out)) return true;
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
    const auto& w = r_.w();
    const auto& g = r_.grid();
    const int s = LimitCycleSearch::kFreqStride;
    cd prev = describing_loop(g[0], w[0], d_, A);
    int z = prev.real() < -1 && prev.imag() > 0 ? 1 : 0;
    for (std::size_t i = s; i < w.size(); i += s) {
      const cd cur = describing_loop(g[i], w[i], d_, A);
      if ((prev.imag() > 0) != (cur.imag() > 0)) {
        const double t = prev.imag() / (prev.imag() - cur.imag());
        if (prev.real() + t * (cur.real() - prev.real()) < -1) z += cur.imag() > 0 ? 1 : -1;
      }
      prev = cur;
    }
    return z;
  }

 private:
  const LoopResponse& r_;
  const Driver& d_;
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
  const double lo = std::log(LimitCycleSearch::kLowFt), hi = std::log(LimitCycleSearch::kHighFt);
  const int n = LimitCycleSearch::kAmplitudes;
  const double step = (hi - lo) / (n - 1);
  int z_prev = s.unstable_pairs(std::exp(lo));
  for (int i = 1; i < n; ++i) {
    const int z = s.unstable_pairs(std::exp(lo + step * i));
    if (z == z_prev) continue;
    double a = lo + step * (i - 1), b = lo + step * i;
    while (b - a > 1e-9) {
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
