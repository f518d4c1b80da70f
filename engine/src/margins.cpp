#include "drivepop/engine/margins.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace drivepop::engine {

using cd = std::complex<double>;

namespace {

template <int N>
VehicleResponse response_fixed(const Vehicle& v, double w) {
  using Mat = Eigen::Matrix<cd, N, N>;
  using Vec = Eigen::Matrix<cd, N, 1>;
  Mat M = -v.A().cast<cd>();
  M.diagonal().array() += cd(0.0, w);
  const Vec x = M.partialPivLu().solve(Vec(v.B().cast<cd>()));
  return {(v.c_lat().cast<cd>() * x)(0), (v.c_yaw().cast<cd>() * x)(0)};
}

}  // namespace

// Fixed sizes for the 4-state vehicles (no allocation: the sweep of crossovers calls this).
VehicleResponse vehicle_response(const Vehicle& v, double w) {
  if (v.states() == 4) return response_fixed<4>(v, w);
  if (v.states() == 2) return response_fixed<2>(v, w);
  Eigen::MatrixXcd M = -v.A().cast<cd>();
  M.diagonal().array() += cd(0.0, w);
  const Eigen::VectorXcd x = M.partialPivLu().solve(v.B().cast<cd>());
  return {v.c_lat().cast<cd>() * x, v.c_yaw().cast<cd>() * x};
}

LoopResponse::LoopResponse(const Vehicle& v) : vehicle_(v) {
  w_.resize(kPoints);
  g_.resize(kPoints);
  const double lo = std::log(kLowRadPerS), hi = std::log(kHighRadPerS);
  for (int i = 0; i < kPoints; ++i) {
    w_[i] = std::exp(lo + (hi - lo) * i / (kPoints - 1));
    g_[i] = vehicle_response(vehicle_, w_[i]);
  }
}

double refine_root(const std::function<double(double)>& f, double lo, double hi, double f_lo,
                   double f_hi, double rel_tol, int max_iter) {
  // Illinois variant of regula falsi: superlinear, and never leaves the bracket.
  int side = 0;
  double x = lo;
  for (int it = 0; it < max_iter; ++it) {
    x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    const double fx = f(x);
    if (fx == 0.0 || hi - lo <= rel_tol * std::abs(x)) return x;
    if ((fx > 0) == (f_hi > 0)) {
      hi = x;
      f_hi = fx;
      if (side == 1) f_lo *= 0.5;
      side = 1;
    } else {
      lo = x;
      f_lo = fx;
      if (side == -1) f_hi *= 0.5;
      side = -1;
    }
  }
  return x;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Refines a crossover of f(L(jw)) bracketed by grid points i, i+1, on u = log w.
double refine_on_log(const std::function<double(cd)>& f, const std::function<cd(double)>& exact,
                     double w0, double w1, double f0, double f1) {
  const auto g = [&](double u) { return f(exact(std::exp(u))); };
  return std::exp(refine_root(g, std::log(w0), std::log(w1), f0, f1, 1e-12));
}

// The gain margin: critical gains 1/|L| at the phase crossovers (Im L changes sign where
// Re L < 0), then the one nearest 1 on the side that matters.
void gain_margin(const std::vector<double>& w, const std::vector<cd>& L,
                 const std::function<cd(double)>& exact, bool stable, Margins& m) {
  const auto im = [](cd z) { return z.imag(); };
  double best_g = stable ? kInf : kNaN, best_w = kNaN;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    if ((L[i].imag() > 0) == (L[i + 1].imag() > 0)) continue;
    if (!(L[i].real() < 0 || L[i + 1].real() < 0)) continue;
    const double wp = refine_on_log(im, exact, w[i], w[i + 1], L[i].imag(), L[i + 1].imag());
    const cd Lp = exact(wp);
    if (!(Lp.real() < 0)) continue;
    const double g = 1.0 / std::abs(Lp);
    if (stable ? (g > 1.0 && g < best_g) : (g < 1.0 && (std::isnan(best_g) || g > best_g))) {
      best_g = g;
      best_w = wp;
    }
  }
  m.gain_margin_db = std::isfinite(best_g) ? 20.0 * std::log10(best_g) : best_g;
  m.phase_crossover_rad_per_s = best_w;
}

// The phase margin at the highest gain crossover (|L| = 1) and the delay margin from it.
void phase_margin(const std::vector<double>& w, const std::vector<cd>& L,
                  const std::function<cd(double)>& exact, Margins& m) {
  const auto logmag = [](cd z) { return 0.5 * std::log(std::norm(z)); };  // no hypot
  for (std::size_t i = w.size() - 1; i-- > 0;) {
    const double f0 = logmag(L[i]), f1 = logmag(L[i + 1]);
    if ((f0 > 0) == (f1 > 0)) continue;
    const double wc = refine_on_log(logmag, exact, w[i], w[i + 1], f0, f1);
    double pm = 180.0 + std::arg(exact(wc)) * 180.0 / std::numbers::pi;
    if (pm > 180.0) pm -= 360.0;
    m.gain_crossover_rad_per_s = wc;
    m.phase_margin_deg = pm;
    m.delay_margin_s = pm * std::numbers::pi / 180.0 / wc;
    return;
  }
  // No gain crossover on the grid: it lies outside the analysed band (a loop with an integrator
  // crosses somewhere), so the margin is not measured there.
  m.phase_margin_deg = kNaN;
  m.delay_margin_s = kNaN;
}

}  // namespace

Margins margins_from_response(const std::vector<double>& w, const std::vector<cd>& samples,
                              const std::function<cd(double)>& exact, bool stable) {
  if (w.size() != samples.size() || w.size() < 2)
    throw std::invalid_argument("margins_from_response: grid and samples differ in size");
  Margins m;
  gain_margin(w, samples, exact, stable, m);
  phase_margin(w, samples, exact, m);
  return m;
}

Margins loop_margins(const LoopResponse& r, double k_y, double k_psi, double tau, bool stable) {
  std::vector<cd> L(r.w().size());
  for (std::size_t i = 0; i < L.size(); ++i)
    L[i] = open_loop(r.grid()[i], r.w()[i], k_y, k_psi, tau);
  const auto exact = [&](double w) { return open_loop(r.at(w), w, k_y, k_psi, tau); };
  return margins_from_response(r.w(), L, exact, stable);
}

}  // namespace drivepop::engine
