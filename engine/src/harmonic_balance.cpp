// Multi-harmonic balance of the two-gate loop: the gated gain's odd harmonics
// (gated_gain_harmonics) and the refinement of a first-harmonic limit cycle
// (refine_limit_cycle, harmonic_balance_cycle) by continuation in the harmonic count
// (docs/science/stability.md, "Beyond the first harmonic").
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "drivepop/engine/describing_function.hpp"

namespace drivepop::engine {

using cd = std::complex<double>;

namespace {

using Harmonics = std::array<cd, kMaxHarmonics>;

// cos and sin of (2h+1) theta_i on the crossing search grid theta_i = pi i / kGateSearchPoints.
struct GateGrid {
  using Row = std::array<double, kGateSearchPoints + 1>;
  std::array<Row, kMaxHarmonics> c{}, s{};
  GateGrid() {
    for (int h = 0; h < kMaxHarmonics; ++h)
      for (int i = 0; i <= kGateSearchPoints; ++i) {
        const double th = (2 * h + 1) * std::numbers::pi * i / kGateSearchPoints;
        c[h][i] = std::cos(th);
        s[h][i] = std::sin(th);
      }
  }
};

const GateGrid& gate_grid() {
  static const GateGrid grid;
  return grid;
}

// s(theta) = Re sum_h x[h] e^{j (2h+1) theta}, its slope, and z = e^{j theta}.
double signal_at(const Harmonics& x, int H, double th, double& slope, cd& z) {
  z = std::polar(1.0, th);
  const cd z2 = z * z;
  cd p = z;
  double s = 0.0;
  slope = 0.0;
  for (int h = 0; h < H; ++h) {
    const cd t = x[h] * p;
    s += t.real();
    slope -= (2 * h + 1) * t.imag();
    p *= z2;
  }
  return s;
}

// A threshold crossing: theta, e^{j theta} and the slope of s there.
struct Crossing {
  double theta;
  cd z;
  double slope;
};

// The root of s(theta) = level in [a, b] (g(a) = s(a) - level and g(b) of opposite signs):
// Newton from the linear interpolation, falling back to bisection when a step leaves the
// bracket; the last point evaluated, once the next step is below 1e-12 rad.
Crossing crossing(const Harmonics& x, int H, double level, double a, double b, double ga,
                  double gb) {
  Crossing c{a + (b - a) * ga / (ga - gb), cd(1.0, 0.0), 0.0};
  for (int it = 0; it < 40; ++it) {
    const double g = signal_at(x, H, c.theta, c.slope, c.z) - level;
    if ((g < 0) == (ga < 0)) {
      a = c.theta;
      ga = g;
    } else {
      b = c.theta;
    }
    double next = c.slope != 0.0 ? c.theta - g / c.slope : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    if (std::abs(next - c.theta) < 1e-12 || b - a < 1e-12) return c;
    c.theta = next;
  }
  return c;
}

// dF_m / d Re x_h and dF_m / d Im x_h: re[h][m], im[h][m].
struct GateDerivatives {
  std::array<Harmonics, kMaxHarmonics> re{}, im{};
};

// Adds (2 k / pi) int_a^b s(theta) e^{-j m theta} d theta for the odd m of F (the half
// period's share of F_m = (1 / pi) int_0^{2 pi} f e^{-j m theta}, doubled by half-wave
// symmetry), s = Re sum x_h e^{j n_h theta} = sum (x_h e^{j n_h theta} + conj) / 2:
// (k / pi) sum_h [x_h E(n_h - m) + conj(x_h) E(-(n_h + m))], E(q) =
// int_a^b e^{j q theta} d theta = (e^{jqb} - e^{jqa}) / (jq), or b - a for q = 0. Linear in
// x for fixed a, b: its derivatives (the interior part of dF) go to dF when given.
void add_interval(double k, const Harmonics& x, int H, double a, cd ea, double b, cd eb,
                  Harmonics& F, GateDerivatives* dF) {
  std::array<cd, 4 * kMaxHarmonics> za{}, zb{};  // e^{j q a}, e^{j q b}, q = 0..4H-2
  za[0] = zb[0] = 1.0;
  for (int q = 1; q <= 4 * H - 2; ++q) za[q] = za[q - 1] * ea, zb[q] = zb[q - 1] * eb;
  const auto E = [&](int q) -> cd {
    if (q == 0) return b - a;
    const cd diff = q > 0 ? zb[q] - za[q] : std::conj(zb[-q] - za[-q]);
    return cd(0.0, -1.0) * diff / static_cast<double>(q);
  };
  const double c = k / std::numbers::pi;
  for (int m = 0; m < H; ++m) {
    cd sum = 0.0;
    for (int h = 0; h < H; ++h) {
      const cd e_minus = E(2 * (h - m)), e_plus = E(-2 * (h + m + 1));
      sum += x[h] * e_minus + std::conj(x[h]) * e_plus;
      if (dF) {
        dF->re[h][m] += c * (e_minus + e_plus);
        dF->im[h][m] += c * cd(0.0, 1.0) * (e_minus - e_plus);
      }
    }
    F[m] += c * sum;
  }
}

// The moving end of an on-interval at a crossing theta_c (s(theta_c) = level, slope s'):
// Leibniz's boundary term (2 k / pi) sign level e^{-j m theta_c} d theta_c / dp with
// d theta_c / dp = -(ds / dp)(theta_c) / s', ds / d Re x_h = cos n_h theta,
// ds / d Im x_h = -sin n_h theta; sign +1 at an end, -1 at a start.
void add_crossing_terms(double k, int H, const Crossing& cr, double level, double sign,
                        GateDerivatives& dF) {
  const double slope = cr.slope;
  if (slope == 0.0) return;
  const cd z = cr.z, z2 = z * z;
  Harmonics e{};  // e^{j n_h theta_c}
  e[0] = z;
  for (int h = 1; h < H; ++h) e[h] = e[h - 1] * z2;
  const double c = -(2.0 * k / std::numbers::pi) * sign * level / slope;
  for (int m = 0; m < H; ++m) {
    const cd cm = c * std::conj(e[m]);
    for (int h = 0; h < H; ++h) {
      dF.re[h][m] += cm * e[h].real();
      dF.im[h][m] -= cm * e[h].imag();
    }
  }
}

// F += the harmonics of k s [|s| >= e0], from the on-intervals of the half period [0, pi];
// dF += their derivatives in x when given.
void add_gate(double k, double e0, const Harmonics& x, int H, Harmonics& F,
              GateDerivatives* dF = nullptr) {
  if (k == 0.0) return;
  if (!(e0 > 0.0)) {
    for (int h = 0; h < H; ++h) {
      F[h] += k * x[h];
      if (dF) dF->re[h][h] += k, dF->im[h][h] += cd(0.0, k);
    }
    return;
  }
  const GateGrid& grid = gate_grid();
  GateGrid::Row s{};
  for (int h = 0; h < H; ++h) {
    const double re = x[h].real(), im = x[h].imag();
    for (int i = 0; i <= kGateSearchPoints; ++i) s[i] += re * grid.c[h][i] - im * grid.s[h][i];
  }
  const double step = std::numbers::pi / kGateSearchPoints;
  bool on = std::abs(s[0]) >= e0;
  double start = 0.0;
  cd z_start(1.0, 0.0);
  for (int i = 0; i < kGateSearchPoints; ++i) {
    const bool next = std::abs(s[i + 1]) >= e0;
    if (next == on) continue;
    const double level = (next ? s[i + 1] : s[i]) > 0 ? e0 : -e0;
    const Crossing c =
        crossing(x, H, level, i * step, (i + 1) * step, s[i] - level, s[i + 1] - level);
    if (dF) add_crossing_terms(k, H, c, level, next ? -1.0 : 1.0, *dF);
    if (next) {
      start = c.theta;
      z_start = c.z;
    } else {
      add_interval(k, x, H, start, z_start, c.theta, c.z, F, dF);
    }
    on = next;
  }
  if (on) add_interval(k, x, H, start, z_start, std::numbers::pi, cd(-1.0, 0.0), F, dF);
}

constexpr int kMaxUnknowns = 2 * kMaxHarmonics;
constexpr double kStartTolerance = 1e-3;
constexpr double kStageTolerance = 1e-6;  // continuation stages before the last  // |1 + L_N| of
                                          // predict_limit_cycles' refined cycles
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnknowns, 1>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnknowns, kMaxUnknowns>;

// The balance with H odd harmonics; unknowns x = (log w, D_1, Re D_3, Im D_3, ...).
class HarmonicBalance {
 public:
  // lambda scales the gates' higher harmonics in their balance (the homotopy from the
  // first-harmonic cycle at 0, where D_3 = D_5 = ... = 0, to the balance at 1).
  HarmonicBalance(const LoopResponse& r, const Driver& d, int H, double lambda = 1.0)
      : r_(r), d_(d), H_(H), lambda_(lambda) {}
  int unknowns() const { return 2 * H_; }

  // What depends on w alone: the vehicle's response and the driver's lag at each kw.
  struct Frame {
    Harmonics gy{}, gpsi{}, lag{};
  };
  Frame frame(double w) const {
    Frame f;
    for (int h = 0; h < H_; ++h) {
      const double kw = (2 * h + 1) * w;
      const VehicleResponse g = r_.at(kw);
      f.gy[h] = g.y;
      f.gpsi[h] = g.psi;
      f.lag[h] = cd(1.0, -d_.tau * kw) / (1.0 + d_.tau * kw * d_.tau * kw);
    }
    return f;
  }

  static Harmonics steering(const Vec& x, int H) {
    Harmonics D{};
    D[0] = x[1];
    for (int h = 1; h < H; ++h) D[h] = cd(x[2 * h], x[2 * h + 1]);
    return D;
  }

  // (D_k + Lag(kw) F_k) / D_1 for k = 1, 3, ...: zero at a cycle; its derivatives in the
  // steering unknowns (columns 1.. of the Jacobian) into J when given.
  Vec residual(const Frame& f, const Vec& x, Mat* J = nullptr) const {
    const Harmonics D = steering(x, H_);
    Harmonics y{}, psi{}, F{};
    for (int h = 0; h < H_; ++h) y[h] = f.gy[h] * D[h], psi[h] = f.gpsi[h] * D[h];
    GateDerivatives dy, dpsi;
    add_gate(d_.k_y, d_.y0, y, H_, F, J ? &dy : nullptr);
    add_gate(d_.k_psi, d_.psi0, psi, H_, F, J ? &dpsi : nullptr);
    Vec R(2 * H_);
    for (int h = 0; h < H_; ++h) {
      const cd res = (D[h] + weight(h) * f.lag[h] * F[h]) / x[1];
      R[2 * h] = res.real();
      R[2 * h + 1] = res.imag();
    }
    if (J) steering_jacobian(f, x, R, dy, dpsi, *J);
    return R;
  }
  Vec residual(const Vec& x) const { return residual(frame(std::exp(x[0])), x); }

  // Column 0 (log w) by a forward difference, the steering columns analytic.
  Mat jacobian(const Vec& x, Vec& R) const {
    const int n = unknowns();
    Mat J(n, n);
    R = residual(frame(std::exp(x[0])), x, &J);
    Vec xp = x;
    xp[0] += 1e-7;
    J.col(0) = (residual(xp) - R) / 1e-7;
    return J;
  }

 private:
  double weight(int h) const { return h == 0 ? 1.0 : lambda_; }

  // dR_m / dp for the steering unknowns p = D_1, Re D_3, Im D_3, ...: X_h = G_h D_h for each
  // gate's input, so dX_h / d Re D_h = G_h, dX_h / d Im D_h = j G_h, and
  // R_m = (D_m + lambda_m Lag_m F_m) / D_1.
  void steering_jacobian(const Frame& f, const Vec& x, const Vec& R, const GateDerivatives& dy,
                         const GateDerivatives& dpsi, Mat& J) const {
    for (int h = 0; h < H_; ++h)
      for (int part = 0; part < (h == 0 ? 1 : 2); ++part) {
        const int col = h == 0 ? 1 : 2 * h + part;
        // dX / dp = G (real part) or j G (imaginary part): dRe X, dIm X.
        const cd gy = part == 0 ? f.gy[h] : cd(0.0, 1.0) * f.gy[h];
        const cd gpsi = part == 0 ? f.gpsi[h] : cd(0.0, 1.0) * f.gpsi[h];
        for (int m = 0; m < H_; ++m) {
          const cd dF = dy.re[h][m] * gy.real() + dy.im[h][m] * gy.imag() +
                        dpsi.re[h][m] * gpsi.real() + dpsi.im[h][m] * gpsi.imag();
          cd dres = weight(m) * f.lag[m] * dF;
          if (m == h) dres += part == 0 ? cd(1.0, 0.0) : cd(0.0, 1.0);
          dres /= x[1];
          if (h == 0) dres -= cd(R[2 * m], R[2 * m + 1]) / x[1];
          J(2 * m, col) = dres.real();
          J(2 * m + 1, col) = dres.imag();
        }
      }
  }

 private:
  const LoopResponse& r_;
  const Driver& d_;
  int H_;
  double lambda_;
};

// Levenberg-Marquardt (Marquardt's diagonal scaling) with a trust region: |d log w| <= 0.1 and
// |dD| <= 0.25 D_1 per step. Returns the residual norm reached.
double solve_levenberg_marquardt(const HarmonicBalance& hb, Vec& x, double tolerance,
                                 int max_iterations) {
  const int n = hb.unknowns();
  Vec R = hb.residual(x);
  double norm = R.norm(), mu = 1e-8;
  int slow = 0;  // accepted steps in a row that cut the residual by less than 20 %
  for (int it = 0; it < max_iterations && norm > tolerance && slow < 5; ++it) {
    const Mat J = hb.jacobian(x, R);  // R recomputed with it (the same bits)
    const Mat JtJ = J.transpose() * J;
    const Vec g = J.transpose() * R;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Mat A = JtJ;
      for (int j = 0; j < n; ++j) A(j, j) += mu * (JtJ(j, j) + 1e-12);
      Vec dx = A.ldlt().solve(-g);
      double scale = 1.0;
      if (std::abs(dx[0]) > 0.1) scale = 0.1 / std::abs(dx[0]);
      const double dd = dx.tail(n - 1).norm(), cap = 0.25 * std::abs(x[1]);
      if (dd * scale > cap) scale = cap / dd;
      dx *= scale;
      const Vec xn = x + dx;
      if (!(xn[1] > 0.0) || !xn.allFinite()) {
        mu = std::max(mu * 10.0, 1e-6);
        continue;
      }
      const Vec Rn = hb.residual(xn);
      const double nn = Rn.norm();
      if (nn < norm) {
        slow = nn > 0.8 * norm ? slow + 1 : 0;
        x = xn, R = Rn, norm = nn, improved = true;
        mu = std::max(1e-12, mu * 0.1);
      } else {
        mu = std::max(mu * 10.0, 1e-6);
      }
    }
    if (!improved) break;
  }
  return norm;
}

}  // namespace

std::vector<cd> gated_gain_harmonics(double k, double e0, const std::vector<cd>& x) {
  if (x.empty() || x.size() > static_cast<std::size_t>(kMaxHarmonics))
    throw std::invalid_argument("gated_gain_harmonics: 1 to kMaxHarmonics harmonics");
  const int H = static_cast<int>(x.size());
  Harmonics X{}, F{};
  std::copy(x.begin(), x.end(), X.begin());
  add_gate(k, e0, X, H, F);
  return {F.begin(), F.begin() + H};
}

namespace {

// One continuation stage with H harmonics from x (the last stage's cycle, grown by zeros);
// when it stalls (a local minimum of the residual), again from there by homotopy: the new
// harmonic's gate term scaled by lambda = 1/4, 1/2, 3/4, 1. Returns the residual reached.
double solve_stage(const LoopResponse& r, const Driver& d, int H, double tol, int max_iterations,
                   Vec& x) {
  const Vec from = x;
  double residual = solve_levenberg_marquardt(HarmonicBalance(r, d, H), x, tol, max_iterations);
  if (residual <= tol || H == 1) return residual;
  x = from;
  for (double lambda : {0.25, 0.5, 0.75, 1.0}) {
    const double tl = lambda < 1.0 ? std::max(tol, kStageTolerance) : tol;
    residual = solve_levenberg_marquardt(HarmonicBalance(r, d, H, lambda), x, tl, max_iterations);
    if (!(residual <= tl)) break;
  }
  return residual;
}

// The guard on a converged cycle: kRefined, or kRejected with the reason.
void apply_guard(const HarmonicBalanceOptions& o, const LimitCycle& start,
                 const HarmonicBalance::Frame& f, const Harmonics& D, int H, RefinedCycle& out) {
  const double lim = std::log(o.max_shift);
  out.status = RefineStatus::kRejected;
  if (std::abs(std::log(out.cycle.freq_rad_per_s / start.freq_rad_per_s)) > lim) {
    out.reason = "the frequency moved beyond the guard";
    return;
  }
  if (std::abs(std::log(out.cycle.amplitude_ft / start.amplitude_ft)) > lim) {
    out.reason = "the amplitude moved beyond the guard";
    return;
  }
  for (int h = 1; h < H; ++h)
    if (std::abs(f.gy[h] * D[h]) >= out.cycle.amplitude_ft) {
      out.reason = "a higher harmonic of y exceeds its fundamental";
      return;
    }
  out.status = RefineStatus::kRefined;
}

}  // namespace

RefinedCycle refine_limit_cycle(const LoopResponse& r, const Driver& d, const LimitCycle& start,
                                const HarmonicBalanceOptions& o) {
  if (o.max_harmonic < 1 || o.max_harmonic % 2 == 0 || o.max_harmonic > 2 * kMaxHarmonics - 1)
    throw std::invalid_argument("harmonic balance: max_harmonic must be odd, 1 to " +
                                std::to_string(2 * kMaxHarmonics - 1));
  RefinedCycle out;
  out.status = RefineStatus::kNotConverged;
  const double w1 = start.freq_rad_per_s, a1 = start.amplitude_ft;
  if (!(w1 > 0.0) || !(a1 > 0.0)) {
    out.reason = "no first-harmonic cycle to start from";
    return out;
  }
  // The search keeps a grid estimate where no bracket straddles the balance (the creep at
  // the position gate, A_y ~ y0, where N_y jumps): no exact cycle to continue from.
  if (std::abs(1.0 + describing_loop(r.at(w1), w1, d, a1)) > kStartTolerance) {
    out.status = RefineStatus::kNoStart;
    out.reason = "the first-harmonic cycle is the search's estimate, not a balance";
    return out;
  }
  // Continuation in the harmonic count: 1, then 1 and 3, ... each stage from the last; the
  // stages before the last only give the next its start (solved to kStageTolerance).
  Vec x(2);
  x[0] = std::log(w1);
  x[1] = a1 / std::abs(r.at(w1).y);
  const int H_max = (o.max_harmonic + 1) / 2;
  for (int H = 1; H <= H_max; ++H) {
    if (H > 1) {
      Vec grown = Vec::Zero(2 * H);
      grown.head(x.size()) = x;
      x = grown;
    }
    out.harmonics = 2 * H - 1;
    const double tol = H == H_max ? o.tolerance : std::max(o.tolerance, kStageTolerance);
    out.residual = solve_stage(r, d, H, tol, o.max_iterations, x);
    if (!(out.residual <= tol)) {
      out.reason = "the residual did not fall below the tolerance";
      return out;
    }
  }
  const double w = std::exp(x[0]);
  const HarmonicBalance::Frame f = HarmonicBalance(r, d, H_max).frame(w);
  const Harmonics D = HarmonicBalance::steering(x, H_max);
  out.steering.assign(D.begin(), D.begin() + H_max);
  out.cycle = {std::abs(f.gy[0]) * x[1], std::abs(f.gpsi[0]) * x[1], w, start.stable};
  apply_guard(o, start, f, D, H_max, out);
  return out;
}

std::optional<LimitCycle> harmonic_balance_cycle(const LoopResponse& r, const Driver& d,
                                                 const LimitCycle& start, int max_harmonic) {
  HarmonicBalanceOptions o;
  o.max_harmonic = max_harmonic;
  const RefinedCycle c = refine_limit_cycle(r, d, start, o);
  if (c.status != RefineStatus::kRefined) return std::nullopt;
  return c.cycle;
}

}  // namespace drivepop::engine
