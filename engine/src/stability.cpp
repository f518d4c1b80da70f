#include "drivepop/engine/stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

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

constexpr int kSmall = 8;  // loops up to this size take the plain-array path below

// Reduces a (n x n, row-major, n <= kSmall) to upper Hessenberg form by Gaussian elimination
// with partial pivoting (a similarity transform: the eigenvalues are kept); the entries below
// the subdiagonal are set to zero.
void to_hessenberg(double a[kSmall][kSmall], int n) {
  for (int m = 1; m < n - 1; ++m) {
    double x = 0.0;
    int piv = m;
    for (int j = m; j < n; ++j)
      if (std::abs(a[j][m - 1]) > std::abs(x)) x = a[j][m - 1], piv = j;
    if (piv != m) {
      for (int j = m - 1; j < n; ++j) std::swap(a[piv][j], a[m][j]);
      for (int j = 0; j < n; ++j) std::swap(a[j][piv], a[j][m]);
    }
    if (x != 0.0)
      for (int i = m + 1; i < n; ++i) {
        const double y = a[i][m - 1] / x;
        if (y == 0.0) continue;
        for (int j = m; j < n; ++j) a[i][j] -= y * a[m][j];
        for (int j = 0; j < n; ++j) a[j][m] += y * a[j][i];
      }
  }
  for (int i = 2; i < n; ++i)
    for (int j = 0; j < i - 1; ++j) a[i][j] = 0.0;
}

double sign_of(double a, double b) {
  return b >= 0.0 ? std::abs(a) : -std::abs(a);
}

// The sum of |a_ij| over the Hessenberg part of a: the scale of "small" below.
double hessenberg_norm(const double a[kSmall][kSmall], int n) {
  double anorm = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = std::max(i - 1, 0); j < n; ++j) anorm += std::abs(a[i][j]);
  return anorm;
}

// The start l of the active block ending at row nn: the lowest l whose subdiagonal element
// a[l][l-1] is negligible (set to zero there: the matrix splits), or 0.
int split_point(double a[kSmall][kSmall], int nn, double anorm) {
  int l = nn;
  for (; l >= 1; --l) {
    double s = std::abs(a[l - 1][l - 1]) + std::abs(a[l][l]);
    if (s == 0.0) s = anorm;
    if (std::abs(a[l][l - 1]) + s == s) {
      a[l][l - 1] = 0.0;
      break;
    }
  }
  return l;
}

// The eigenvalues of a block that has deflated to one root (l == nn) or two (l == nn - 1) at
// row nn, plus the accumulated shift t, into wr + i wi. Returns how many.
int deflate(const double a[kSmall][kSmall], int l, int nn, double t, double wr[], double wi[]) {
  double x = a[nn][nn];
  if (l == nn) {  // one root
    wr[nn] = x + t;
    wi[nn] = 0.0;
    return 1;
  }
  const double y = a[nn - 1][nn - 1], w = a[nn][nn - 1] * a[nn - 1][nn];
  const double p = 0.5 * (y - x), q = p * p + w;  // two roots
  double z = std::sqrt(std::abs(q));
  x += t;
  if (q >= 0.0) {
    z = p + sign_of(z, p);
    wr[nn - 1] = wr[nn] = x + z;
    if (z != 0.0) wr[nn] = x - w / z;
    wi[nn - 1] = wi[nn] = 0.0;
  } else {
    wr[nn - 1] = wr[nn] = x + p;
    wi[nn - 1] = -z;
    wi[nn] = z;
  }
  return 2;
}

// The double shift: x, y and w = (a[nn][nn-1] a[nn-1][nn]) of the trailing 2 x 2 block.
struct Shift {
  double x, y, w;
};

// Iterations 10 and 20 of a block: the diagonal moved by x (added to t), and an ad hoc shift.
void exceptional_shift(double a[kSmall][kSmall], int nn, double& t, Shift& sh) {
  t += sh.x;
  for (int i = 0; i <= nn; ++i) a[i][i] -= sh.x;
  const double s = std::abs(a[nn][nn - 1]) + std::abs(a[nn - 1][nn - 2]);
  sh.y = sh.x = 0.75 * s;
  sh.w = -0.4375 * s * s;
}

// The first column (p, q, r) of the double-shifted matrix, started at the highest row m >= l
// below two consecutive small subdiagonal elements. Returns m.
int francis_start(const double a[kSmall][kSmall], int l, int nn, const Shift& sh, double& p,
                  double& q, double& r) {
  int m = nn - 2;
  for (; m >= l; --m) {
    const double z = a[m][m];
    r = sh.x - z;
    double s = sh.y - z;
    p = (r * s - sh.w) / a[m + 1][m] + a[m][m + 1];
    q = a[m + 1][m + 1] - z - r - s;
    r = a[m + 2][m + 1];
    s = std::abs(p) + std::abs(q) + std::abs(r);
    p /= s;
    q /= s;
    r /= s;
    if (m == l) break;
    const double u = std::abs(a[m][m - 1]) * (std::abs(q) + std::abs(r));
    const double v =
        std::abs(p) * (std::abs(a[m - 1][m - 1]) + std::abs(z) + std::abs(a[m + 1][m + 1]));
    if (u + v == v) break;
  }
  return m;
}

// The double QR step on rows l..nn, columns m..nn, from the first column (p, q, r):
// Householder reflections chasing the bulge down the subdiagonal.
void francis_step(double a[kSmall][kSmall], int l, int m, int nn, double p, double q, double r) {
  for (int i = m + 2; i <= nn; ++i) {
    a[i][i - 2] = 0.0;
    if (i != m + 2) a[i][i - 3] = 0.0;
  }
  double x = 0.0, y = 0.0, z = 0.0;
  for (int k = m; k <= nn - 1; ++k) {
    if (k != m) {
      p = a[k][k - 1];
      q = a[k + 1][k - 1];
      r = k != nn - 1 ? a[k + 2][k - 1] : 0.0;
      x = std::abs(p) + std::abs(q) + std::abs(r);
      if (x != 0.0) {
        p /= x;
        q /= x;
        r /= x;
      }
    }
    const double s = sign_of(std::sqrt(p * p + q * q + r * r), p);
    if (s == 0.0) continue;
    if (k == m) {
      if (l != m) a[k][k - 1] = -a[k][k - 1];
    } else {
      a[k][k - 1] = -s * x;
    }
    p += s;
    x = p / s;
    y = q / s;
    z = r / s;
    q /= p;
    r /= p;
    for (int j = k; j <= nn; ++j) {
      p = a[k][j] + q * a[k + 1][j];
      if (k != nn - 1) {
        p += r * a[k + 2][j];
        a[k + 2][j] -= p * z;
      }
      a[k + 1][j] -= p * y;
      a[k][j] -= p * x;
    }
    const int mmin = nn < k + 3 ? nn : k + 3;
    for (int i = l; i <= mmin; ++i) {
      p = x * a[i][k] + y * a[i][k + 1];
      if (k != nn - 1) {
        p += z * a[i][k + 2];
        a[i][k + 2] -= p * r;
      }
      a[i][k + 1] -= p * q;
      a[i][k] -= p;
    }
  }
}

// Eigenvalues of an upper Hessenberg matrix (destroyed) by the Francis double-shift QR
// iteration with deflation (the EISPACK hqr algorithm): wr + i wi. False if an eigenvalue
// takes more than 30 iterations (the caller then uses Eigen's general solver).
bool hessenberg_qr(double a[kSmall][kSmall], int n, double wr[], double wi[]) {
  const double anorm = hessenberg_norm(a, n);
  int nn = n - 1;
  double t = 0.0;
  while (nn >= 0) {
    int l = 0;
    for (int its = 0; (l = split_point(a, nn, anorm)) < nn - 1; ++its) {
      if (its == 30) return false;
      Shift sh{a[nn][nn], a[nn - 1][nn - 1], a[nn][nn - 1] * a[nn - 1][nn]};
      if (its == 10 || its == 20) exceptional_shift(a, nn, t, sh);
      double p = 0, q = 0, r = 0;
      const int m = francis_start(a, l, nn, sh, p, q, r);
      francis_step(a, l, m, nn, p, q, r);
    }
    nn -= deflate(a, l, nn, t, wr, wi);
  }
  return true;
}

// Parlett-Reinsch balancing with radix 2 (exact in floating point): the diagonal similarity
// D^-1 a D that brings each row's and column's off-diagonal norms within a factor of two. The
// eigenvalues are kept; a matrix whose entries span many decades (a vehicle gain many decades
// from its calibrated value) has them computed accurately only once balanced.
void balance(double a[kSmall][kSmall], int n) {
  for (bool done = false; !done;) {
    done = true;
    for (int i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      for (int j = 0; j < n; ++j)
        if (j != i) c += std::abs(a[j][i]), r += std::abs(a[i][j]);
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      for (const double g = r / 2.0; c < g;) f *= 2.0, c *= 4.0;
      for (const double g = r * 2.0; c > g;) f /= 2.0, c /= 4.0;
      if ((c + r) / f < 0.95 * s) {
        done = false;
        for (int j = 0; j < n; ++j) a[i][j] /= f;
        for (int j = 0; j < n; ++j) a[j][i] *= f;
      }
    }
  }
}

// Whether the nonzero entries span more than this ratio: then the matrix is balanced first
// (below it the unbalanced reduction is accurate, and its bits are kept).
constexpr double kBalanceSpread = 1e8;

bool badly_scaled(const double a[kSmall][kSmall], int n) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (a[i][j] != 0.0)
        lo = std::min(lo, std::abs(a[i][j])), hi = std::max(hi, std::abs(a[i][j]));
  return hi > kBalanceSpread * lo;
}

}  // namespace

Eigen::VectorXcd loop_eigenvalues(const Eigen::MatrixXd& m) {
  if (m.rows() != m.cols()) throw std::invalid_argument("loop_eigenvalues: matrix not square");
  const int n = static_cast<int>(m.rows());
  if (n > 0 && n <= kSmall && m.allFinite()) {
    double a[kSmall][kSmall], wr[kSmall], wi[kSmall];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) a[i][j] = m(i, j);
    if (badly_scaled(a, n)) balance(a, n);
    to_hessenberg(a, n);
    if (hessenberg_qr(a, n, wr, wi)) {
      Eigen::VectorXcd ev(n);
      for (int i = 0; i < n; ++i) ev(i) = {wr[i], wi[i]};
      return ev;
    }
  }
  return Eigen::EigenSolver<Eigen::MatrixXd>(m, false).eigenvalues();
}

LinearStability stability_of(const Eigen::MatrixXd& loop) {
  const Eigen::VectorXcd ev = loop_eigenvalues(loop);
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
