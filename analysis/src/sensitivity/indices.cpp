#include "drivepop/analysis/sensitivity/indices.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"

namespace drivepop::analysis::sensitivity {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using engine::NormalStream;

// What a stream is for: its RunKey.variant (RunKey.driver is the item's index).
enum Purpose : std::uint64_t { kPermutation = 1, kVariance = 2, kBootstrap = 3, kSobolRows = 4 };

NormalStream stream(std::uint64_t seed, Purpose purpose, std::uint64_t index) {
  return NormalStream(engine::stream_seed({seed, purpose, index, 0}, engine::Stream::kSensitivity));
}

// A uniform on (0, 1) from the stream's next word (53 bits, never 0 or 1).
double uniform(NormalStream& g) {
  return (static_cast<double>(g.next_word() >> 11) + 0.5) * 0x1.0p-53;
}

std::size_t below(NormalStream& g, std::size_t n) {  // uniform on 0..n-1 (bias < n / 2^64)
  return static_cast<std::size_t>(g.next_word() % n);
}

// A symmetric square root of a covariance (eigenvalues clamped at 0, so a singular conditional
// covariance, e.g. a perfectly correlated pair, is handled).
MatrixXd covariance_root(const MatrixXd& cov) {
  if (cov.size() == 0) return cov;
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(cov);
  const VectorXd root = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * root.asDiagonal() * es.eigenvectors().transpose();
}

MatrixXd pick(const MatrixXd& a, const std::vector<Index>& rows, const std::vector<Index>& cols) {
  MatrixXd out(static_cast<Index>(rows.size()), static_cast<Index>(cols.size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < cols.size(); ++j)
      out(static_cast<Index>(i), static_cast<Index>(j)) = a(rows[i], cols[j]);
  return out;
}

// z_J given z_C (C the complement of J) for z ~ N(0, R): mean map R_JC R_CC^-1 and a root of the
// conditional covariance R_JJ - R_JC R_CC^-1 R_CJ.
struct Conditional {
  std::vector<Index> given, drawn;
  MatrixXd mean_map, root;
};

Conditional conditional(const MatrixXd& r, const std::vector<Index>& drawn) {
  Conditional c;
  c.drawn = drawn;
  for (Index i = 0; i < r.rows(); ++i)
    if (std::find(drawn.begin(), drawn.end(), i) == drawn.end()) c.given.push_back(i);
  const MatrixXd r_jj = pick(r, drawn, drawn);
  if (c.given.empty()) {
    c.mean_map = MatrixXd::Zero(static_cast<Index>(drawn.size()), 0);
    c.root = covariance_root(r_jj);
    return c;
  }
  const MatrixXd r_cc = pick(r, c.given, c.given), r_jc = pick(r, drawn, c.given);
  c.mean_map = r_cc.ldlt().solve(r_jc.transpose()).transpose();
  c.root = covariance_root(r_jj - c.mean_map * r_jc.transpose());
  return c;
}

VectorXd standard_normals(NormalStream& g, Index n) {
  VectorXd e(n);
  for (Index i = 0; i < n; ++i) e(i) = g();
  return e;
}

// The model on every row of x, in parallel chunks (each row's value does not depend on the
// chunking: the model's contract).
VectorXd evaluate(const BatchModel& model, const MatrixXd& x) {
  constexpr Index kChunk = 256;
  VectorXd y(x.rows());
  const Index chunks = (x.rows() + kChunk - 1) / kChunk;
  engine::parallel_loop(Index{0}, chunks, [&](Index c) {
    const Index begin = c * kChunk, n = std::min(kChunk, x.rows() - begin);
    const MatrixXd rows = x.middleRows(begin, n);
    VectorXd out(n);
    model(rows, out);
    y.segment(begin, n) = out;
  });
  return y;
}

MatrixXd to_inputs(const CopulaInputs& in, const MatrixXd& z) {
  if (!in.to_inputs) return z;
  MatrixXd x(z.rows(), z.cols());
  in.to_inputs(z, x);
  return x;
}

double sample_variance(const VectorXd& y) {
  const double mean = y.mean();
  return (y.array() - mean).square().sum() / static_cast<double>(y.size() - 1);
}

// One random order's increments of the cost c(J) = E[Var(y | x_{-J})] (Song, Nelson & Staum
// 2016, Algorithm 1): increments[order[j]] = c(order[0..j]) - c(order[0..j-1]) for j < d - 1;
// the last input's increment, V - c(order[0..d-2]), is completed with the variance estimate.
struct OrderIncrements {
  VectorXd increments;   // the last input's entry is 0 until completed
  Index last = 0;        // the order's last input
  double last_cost = 0;  // c(order[0..d-2])
};

OrderIncrements order_increments(const BatchModel& model, const CopulaInputs& in,
                                 const MatrixXd& root, const ShapleyOptions& o, std::size_t m) {
  const Index d = in.correlation.rows();
  NormalStream g = stream(o.seed, kPermutation, m);
  std::vector<Index> order(static_cast<std::size_t>(d));
  for (Index i = 0; i < d; ++i) order[static_cast<std::size_t>(i)] = i;
  for (std::size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[below(g, i + 1)]);
  const auto no = static_cast<Index>(o.outer), ni = static_cast<Index>(o.inner);
  // Points: for each proper prefix J (sizes 1..d-1), outer complements x_C, inner draws x_J | x_C.
  MatrixXd z(static_cast<Index>(d - 1) * no * ni, d);
  Index row = 0;
  for (Index j = 1; j < d; ++j) {
    const Conditional c =
        conditional(in.correlation, std::vector<Index>(order.begin(), order.begin() + j));
    for (Index l = 0; l < no; ++l) {
      const VectorXd full = root * standard_normals(g, d);
      VectorXd z_c(static_cast<Index>(c.given.size()));
      for (std::size_t k = 0; k < c.given.size(); ++k)
        z_c(static_cast<Index>(k)) = full(c.given[k]);
      const VectorXd mean = c.mean_map * z_c;
      for (Index k = 0; k < ni; ++k, ++row) {
        const VectorXd z_j = mean + c.root * standard_normals(g, j);
        for (std::size_t q = 0; q < c.given.size(); ++q)
          z(row, c.given[q]) = z_c(static_cast<Index>(q));
        for (std::size_t q = 0; q < c.drawn.size(); ++q)
          z(row, c.drawn[q]) = z_j(static_cast<Index>(q));
      }
    }
  }
  const VectorXd y = evaluate(model, to_inputs(in, z));
  OrderIncrements r;
  r.increments = VectorXd::Zero(d);
  double previous = o.noise_variance;  // c(empty set): the model's own noise
  for (Index j = 1; j < d; ++j) {
    double cost = 0.0;
    for (Index l = 0; l < no; ++l)
      cost += sample_variance(y.segment(((j - 1) * no + l) * ni, ni)) / static_cast<double>(no);
    r.increments(order[static_cast<std::size_t>(j - 1)]) = cost - previous;
    previous = cost;
  }
  r.last = order.back();
  r.last_cost = previous;
  return r;
}

VectorXd mean_effects(const std::vector<OrderIncrements>& orders,
                      const std::vector<std::size_t>& pick_orders, double variance) {
  VectorXd sum = VectorXd::Zero(orders.front().increments.size());
  for (std::size_t m : pick_orders) {
    sum += orders[m].increments;
    sum(orders[m].last) += variance - orders[m].last_cost;
  }
  return sum / static_cast<double>(pick_orders.size());
}

// Percentile interval and standard deviation of the rows of `draws` (one bootstrap replicate
// a row), column by column.
void summarise(const MatrixXd& draws, double level, IndexEstimate& e) {
  const Index d = draws.cols(), b = draws.rows();
  e.lower.resize(d), e.upper.resize(d), e.standard_error.resize(d);
  for (Index j = 0; j < d; ++j) {
    std::vector<double> v(draws.col(j).data(), draws.col(j).data() + b);
    std::sort(v.begin(), v.end());
    auto at = [&](double q) {
      const double pos = q * static_cast<double>(b - 1);
      const auto lo = static_cast<std::size_t>(std::floor(pos));
      const std::size_t hi = std::min(lo + 1, v.size() - 1);
      return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
    };
    e.lower(j) = at(0.5 * (1.0 - level));
    e.upper(j) = at(0.5 * (1.0 + level));
    const double mean = draws.col(j).mean();
    e.standard_error(j) =
        std::sqrt((draws.col(j).array() - mean).square().sum() / static_cast<double>(b - 1));
  }
}

void check(const CopulaInputs& in, const ShapleyOptions& o) {
  const Index d = in.correlation.rows();
  if (d < 2 || in.correlation.cols() != d)
    throw std::invalid_argument("shapley_effects: the correlation must be square with >= 2 inputs");
  if (!in.names.empty() && static_cast<Index>(in.names.size()) != d)
    throw std::invalid_argument("shapley_effects: one name per input");
  if (in.correlation.llt().info() != Eigen::Success)
    throw std::invalid_argument("shapley_effects: the correlation is not positive definite");
  if (o.permutations < 2 || o.outer < 1 || o.inner < 2 || o.variance_samples < 2 ||
      o.bootstrap < 2 || !(o.level > 0.0 && o.level < 1.0) || !(o.noise_variance >= 0.0))
    throw std::invalid_argument(
        "shapley_effects: needs permutations >= 2, outer >= 1, inner >= 2, variance_samples >= 2, "
        "bootstrap >= 2, 0 < level < 1, noise_variance >= 0");
}

}  // namespace

ShapleyResult shapley_effects(const BatchModel& model, const CopulaInputs& in,
                              const ShapleyOptions& o) {
  check(in, o);
  const Index d = in.correlation.rows();
  const MatrixXd root = MatrixXd(in.correlation.llt().matrixL());
  // The output's variance from independent points (in chunks keyed by chunk index).
  constexpr std::size_t kChunk = 1024;
  const std::size_t nv = o.variance_samples;
  MatrixXd z(static_cast<Index>(nv), d);
  engine::parallel_loop(std::size_t{0}, (nv + kChunk - 1) / kChunk, [&](std::size_t c) {
    NormalStream g = stream(o.seed, kVariance, c);
    for (std::size_t i = c * kChunk; i < std::min(nv, (c + 1) * kChunk); ++i)
      z.row(static_cast<Index>(i)) = (root * standard_normals(g, d)).transpose();
  });
  const VectorXd y = evaluate(model, to_inputs(in, z));
  std::vector<OrderIncrements> orders(o.permutations);
  engine::parallel_loop(std::size_t{0}, o.permutations, [&](std::size_t m) {
    orders[m] = order_increments(model, in, root, o, m);
  });

  ShapleyResult r;
  r.variance = sample_variance(y);
  r.explained_variance = r.variance - o.noise_variance;
  r.evaluations = nv + o.permutations * static_cast<std::size_t>(d - 1) * o.outer * o.inner;
  std::vector<std::size_t> all(o.permutations);
  for (std::size_t m = 0; m < all.size(); ++m) all[m] = m;
  r.effects.value = mean_effects(orders, all, r.variance);
  r.normalised.value = r.effects.value / r.explained_variance;
  // Bootstrap: the orders and the variance points resampled together.
  MatrixXd eff(static_cast<Index>(o.bootstrap), d), norm(static_cast<Index>(o.bootstrap), d);
  engine::parallel_loop(std::size_t{0}, o.bootstrap, [&](std::size_t b) {
    NormalStream g = stream(o.seed, kBootstrap, b);
    std::vector<std::size_t> picks(o.permutations);
    for (auto& p : picks) p = below(g, o.permutations);
    VectorXd yb(static_cast<Index>(nv));
    for (Index i = 0; i < yb.size(); ++i) yb(i) = y(static_cast<Index>(below(g, nv)));
    const double vb = sample_variance(yb);
    const VectorXd e = mean_effects(orders, picks, vb);
    eff.row(static_cast<Index>(b)) = e.transpose();
    norm.row(static_cast<Index>(b)) = (e / (vb - o.noise_variance)).transpose();
  });
  summarise(eff, o.level, r.effects);
  summarise(norm, o.level, r.normalised);
  return r;
}

Eigen::VectorXd linear_gaussian_shapley(const Eigen::VectorXd& b, const Eigen::MatrixXd& sigma) {
  const Index d = b.size();
  if (d < 1 || d > 20 || sigma.rows() != d || sigma.cols() != d)
    throw std::invalid_argument("linear_gaussian_shapley: 1 to 20 inputs, sigma d x d");
  const VectorXd cov_y = sigma * b;  // Cov(x_i, y)
  const std::size_t sets = std::size_t{1} << d;
  std::vector<double> value(sets, 0.0);  // Var(E[y | x_S]) by bit mask S
  for (std::size_t s = 1; s < sets; ++s) {
    std::vector<Index> idx;
    for (Index i = 0; i < d; ++i)
      if (s >> i & 1U) idx.push_back(i);
    const MatrixXd sss = pick(sigma, idx, idx);
    VectorXd cs(static_cast<Index>(idx.size()));
    for (std::size_t k = 0; k < idx.size(); ++k) cs(static_cast<Index>(k)) = cov_y(idx[k]);
    value[s] = cs.dot(sss.ldlt().solve(cs));
  }
  std::vector<double> weight(static_cast<std::size_t>(d));  // |S|! (d - |S| - 1)! / d!
  for (Index k = 0; k < d; ++k)
    weight[static_cast<std::size_t>(k)] = std::exp(std::lgamma(static_cast<double>(k) + 1.0) +
                                                   std::lgamma(static_cast<double>(d - k)) -
                                                   std::lgamma(static_cast<double>(d) + 1.0));
  VectorXd sh = VectorXd::Zero(d);
  for (std::size_t s = 0; s < sets; ++s)
    for (Index i = 0; i < d; ++i)
      if (!(s >> i & 1U)) {
        const auto size = static_cast<std::size_t>(__builtin_popcountll(s));
        sh(i) += weight[size] * (value[s | (std::size_t{1} << i)] - value[s]);
      }
  return sh;
}

SobolResult sobol_indices(const BatchModel& model, const IndependentInputs& in,
                          const SobolOptions& o) {
  const auto d = static_cast<Index>(in.quantile.size());
  if (d < 1 || o.samples < 2 || o.bootstrap < 2 || !(o.level > 0.0 && o.level < 1.0))
    throw std::invalid_argument(
        "sobol_indices: needs >= 1 input, samples >= 2, bootstrap >= 2, 0 < level < 1");
  const auto n = static_cast<Index>(o.samples);
  // Matrices A and B of independent points, row chunks keyed by chunk index; then A with its
  // column j taken from B, for each j: N (d + 2) points in all.
  constexpr Index kChunk = 256;
  MatrixXd a(n, d), bm(n, d);
  engine::parallel_loop(Index{0}, (n + kChunk - 1) / kChunk, [&](Index c) {
    NormalStream g = stream(o.seed, kSobolRows, static_cast<std::uint64_t>(c));
    for (Index i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i)
      for (Index j = 0; j < 2 * d; ++j) {
        const double u = uniform(g);
        if (j < d)
          a(i, j) = in.quantile[static_cast<std::size_t>(j)](u);
        else
          bm(i, j - d) = in.quantile[static_cast<std::size_t>(j - d)](u);
      }
  });
  MatrixXd x(n * (d + 2), d);
  x.topRows(n) = a;
  x.middleRows(n, n) = bm;
  for (Index j = 0; j < d; ++j) {
    x.middleRows((j + 2) * n, n) = a;
    x.block((j + 2) * n, j, n, 1) = bm.col(j);
  }
  const VectorXd y = evaluate(model, x);
  const VectorXd fa = y.head(n), fb = y.segment(n, n);
  // Saltelli et al. (2010): first order mean(fB (fABj - fA)) / V; Jansen: total
  // mean((fA - fABj)^2) / (2 V); V the variance of fA and fB together.
  auto indices = [&](const std::vector<Index>& rows, VectorXd& first, VectorXd& total) {
    const auto m = static_cast<double>(rows.size());
    double s = 0.0, s2 = 0.0;
    for (Index i : rows) s += fa(i) + fb(i), s2 += fa(i) * fa(i) + fb(i) * fb(i);
    const double v = (s2 - s * s / (2.0 * m)) / (2.0 * m - 1.0);
    first.resize(d), total.resize(d);
    for (Index j = 0; j < d; ++j) {
      double f1 = 0.0, ft = 0.0;
      for (Index i : rows) {
        const double fab = y((j + 2) * n + i);
        f1 += fb(i) * (fab - fa(i));
        ft += (fa(i) - fab) * (fa(i) - fab);
      }
      first(j) = f1 / m / v;
      total(j) = ft / (2.0 * m) / v;
    }
    return v;
  };
  SobolResult r;
  r.evaluations = static_cast<std::size_t>(x.rows());
  std::vector<Index> all(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  r.variance = indices(all, r.first_order.value, r.total.value);
  MatrixXd first(static_cast<Index>(o.bootstrap), d), total(static_cast<Index>(o.bootstrap), d);
  engine::parallel_loop(std::size_t{0}, o.bootstrap, [&](std::size_t b) {
    NormalStream g = stream(o.seed, kBootstrap, b);
    std::vector<Index> rows(static_cast<std::size_t>(n));
    for (auto& i : rows) i = static_cast<Index>(below(g, static_cast<std::size_t>(n)));
    VectorXd f1, ft;
    indices(rows, f1, ft);
    first.row(static_cast<Index>(b)) = f1.transpose();
    total.row(static_cast<Index>(b)) = ft.transpose();
  });
  summarise(first, o.level, r.first_order);
  summarise(total, o.level, r.total);
  return r;
}

}  // namespace drivepop::analysis::sensitivity
