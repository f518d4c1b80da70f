#include "drivepop/analysis/sensitivity/indices.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/support/log_gamma.hpp"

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
MatrixXd evaluate(const MultiModel& model, std::size_t columns, const MatrixXd& x) {
  constexpr Index kChunk = 256;
  const auto k = static_cast<Index>(columns);
  MatrixXd y(x.rows(), k);
  const Index chunks = (x.rows() + kChunk - 1) / kChunk;
  engine::parallel_loop(Index{0}, chunks, [&](Index c) {
    const Index begin = c * kChunk, n = std::min(kChunk, x.rows() - begin);
    const MatrixXd rows = x.middleRows(begin, n);
    MatrixXd out(n, k);
    model(rows, out);
    y.middleRows(begin, n) = out;
  });
  return y;
}

MultiModel as_multi(const BatchModel& model) {
  return [&model](const MatrixXd& x, MatrixXd& y) {
    VectorXd out(x.rows());
    model(x, out);
    y.col(0) = out;
  };
}

MatrixXd to_inputs(const CopulaInputs& in, const MatrixXd& z) {
  if (!in.to_inputs) return z;
  MatrixXd x(z.rows(), z.cols());
  in.to_inputs(z, x);
  return x;
}

template <class V>
double sample_variance(const V& y) {
  const double mean = y.mean();
  return (y.array() - mean).square().sum() / static_cast<double>(y.size() - 1);
}

// One random order and its costs c(J) = E[Var(y | x_{-J})] for the proper prefixes J (Song,
// Nelson & Staum 2016, Algorithm 1), for every model column.
struct OrderCosts {
  std::vector<Index> order;
  MatrixXd costs;  // (d - 1) x columns: row j is c(order[0..j])
};

OrderCosts order_costs(const MultiModel& model, std::size_t columns, const CopulaInputs& in,
                       const MatrixXd& root, const ShapleyBatch& o, std::uint64_t seed,
                       std::uint64_t m) {
  const Index d = in.correlation.rows();
  NormalStream g = stream(seed, kPermutation, m);
  OrderCosts r;
  r.order.resize(static_cast<std::size_t>(d));
  std::vector<Index>& order = r.order;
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
  const MatrixXd y = evaluate(model, columns, to_inputs(in, z));
  r.costs = MatrixXd::Zero(d - 1, static_cast<Index>(columns));
  for (Index col = 0; col < static_cast<Index>(columns); ++col)
    for (Index j = 1; j < d; ++j)
      for (Index l = 0; l < no; ++l)
        r.costs(j - 1, col) += sample_variance(y.col(col).segment(((j - 1) * no + l) * ni, ni)) /
                               static_cast<double>(no);
  return r;
}

// The mean over the picked orders of the increments c(prefix + i) - c(prefix): the first
// input's increment starts from the noise (the cost of the empty set), the last one ends at the
// variance.
VectorXd mean_effects(const ShapleySamples& s, Index col, const std::vector<std::size_t>& picks,
                      double variance, double noise) {
  const auto d = static_cast<Index>(s.orders.front().size());
  VectorXd sum = VectorXd::Zero(d);
  for (std::size_t m : picks) {
    const std::vector<Index>& order = s.orders[m];
    double previous = noise;
    for (Index j = 0; j + 1 < d; ++j) {
      const double cost = s.costs[m](j, col);
      sum(order[static_cast<std::size_t>(j)]) += cost - previous;
      previous = cost;
    }
    sum(order.back()) += variance - previous;
  }
  return sum / static_cast<double>(picks.size());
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

void check(const CopulaInputs& in) {
  const Index d = in.correlation.rows();
  if (d < 2 || in.correlation.cols() != d)
    throw std::invalid_argument("shapley_effects: the correlation must be square with >= 2 inputs");
  if (!in.names.empty() && static_cast<Index>(in.names.size()) != d)
    throw std::invalid_argument("shapley_effects: one name per input");
  if (in.correlation.llt().info() != Eigen::Success)
    throw std::invalid_argument("shapley_effects: the correlation is not positive definite");
}

void check(const ShapleyBatch& o) {
  if (o.permutations < 2 || o.outer < 1 || o.inner < 2 || o.variance_samples < 2)
    throw std::invalid_argument(
        "shapley_effects: needs permutations >= 2, outer >= 1, inner >= 2, variance_samples >= 2");
}

void check_summary(const ShapleyOptions& o) {
  if (o.bootstrap < 2 || !(o.level > 0.0 && o.level < 1.0) || !(o.noise_variance >= 0.0))
    throw std::invalid_argument(
        "shapley_effects: needs bootstrap >= 2, 0 < level < 1, noise_variance >= 0");
}

}  // namespace

void shapley_sample(const MultiModel& model, std::size_t columns, const CopulaInputs& in,
                    const ShapleyBatch& o, std::uint64_t seed, std::size_t batch,
                    ShapleySamples& s) {
  check(in);
  check(o);
  if (columns < 1) throw std::invalid_argument("shapley_sample: the model needs >= 1 column");
  if (s.columns != 0 && s.columns != columns)
    throw std::invalid_argument("shapley_sample: every batch needs the same model columns");
  s.columns = columns;
  const Index d = in.correlation.rows();
  const MatrixXd root = MatrixXd(in.correlation.llt().matrixL());
  // The output's variance from independent points (in chunks keyed by batch and chunk index).
  constexpr std::size_t kChunk = 1024;
  const std::size_t nv = o.variance_samples;
  MatrixXd z(static_cast<Index>(nv), d);
  engine::parallel_loop(std::size_t{0}, (nv + kChunk - 1) / kChunk, [&](std::size_t c) {
    NormalStream g = stream(seed, kVariance, (std::uint64_t{batch} << 32) | c);
    for (std::size_t i = c * kChunk; i < std::min(nv, (c + 1) * kChunk); ++i)
      z.row(static_cast<Index>(i)) = (root * standard_normals(g, d)).transpose();
  });
  const MatrixXd y = evaluate(model, columns, to_inputs(in, z));
  const std::size_t first = s.orders.size();
  std::vector<OrderCosts> orders(o.permutations);
  engine::parallel_loop(std::size_t{0}, o.permutations, [&](std::size_t m) {
    orders[m] = order_costs(model, columns, in, root, o, seed, first + m);
  });
  MatrixXd all(s.variance_points.rows() + y.rows(), static_cast<Index>(columns));
  all << s.variance_points, y;
  s.variance_points = std::move(all);
  for (auto& oc : orders) {
    s.orders.push_back(std::move(oc.order));
    s.costs.push_back(std::move(oc.costs));
  }
  s.evaluations += nv + o.permutations * static_cast<std::size_t>(d - 1) * o.outer * o.inner;
}

ShapleyResult shapley_summary(const ShapleySamples& s, std::size_t column,
                              std::optional<std::size_t> noise_column, const ShapleyOptions& o) {
  check_summary(o);
  if (s.orders.size() < 2 || s.variance_points.rows() < 2 || column >= s.columns ||
      (noise_column && *noise_column >= s.columns))
    throw std::invalid_argument("shapley_summary: no samples or no such column");
  const auto col = static_cast<Index>(column);
  const VectorXd y = s.variance_points.col(col);
  const VectorXd noise_points =
      noise_column ? VectorXd(s.variance_points.col(static_cast<Index>(*noise_column)))
                   : VectorXd();
  const auto noise_of = [&](const std::vector<std::size_t>& rows) {
    if (!noise_column) return o.noise_variance;
    double sum = 0.0;
    for (std::size_t i : rows) sum += noise_points(static_cast<Index>(i));
    return sum / static_cast<double>(rows.size());
  };
  const std::size_t nv = static_cast<std::size_t>(y.size()), m = s.orders.size();
  std::vector<std::size_t> all_rows(nv), all_orders(m);
  for (std::size_t i = 0; i < nv; ++i) all_rows[i] = i;
  for (std::size_t i = 0; i < m; ++i) all_orders[i] = i;
  const Index d = static_cast<Index>(s.orders.front().size());

  ShapleyResult r;
  const double noise = noise_of(all_rows);
  r.variance = sample_variance(y);
  r.explained_variance = r.variance - noise;
  r.evaluations = s.evaluations;
  r.effects.value = mean_effects(s, col, all_orders, r.variance, noise);
  r.normalised.value = r.effects.value / r.explained_variance;
  // Bootstrap: the orders and the variance points (with their noise) resampled together.
  MatrixXd eff(static_cast<Index>(o.bootstrap), d), norm(static_cast<Index>(o.bootstrap), d),
      explained(static_cast<Index>(o.bootstrap), 1);
  engine::parallel_loop(std::size_t{0}, o.bootstrap, [&](std::size_t b) {
    NormalStream g = stream(o.seed, kBootstrap, b);
    std::vector<std::size_t> picks(m), rows(nv);
    for (auto& p : picks) p = below(g, m);
    VectorXd yb(static_cast<Index>(nv));
    for (Index i = 0; i < yb.size(); ++i) {
      rows[static_cast<std::size_t>(i)] = below(g, nv);
      yb(i) = y(static_cast<Index>(rows[static_cast<std::size_t>(i)]));
    }
    const double vb = sample_variance(yb), nb = noise_of(rows);
    const VectorXd e = mean_effects(s, col, picks, vb, nb);
    eff.row(static_cast<Index>(b)) = e.transpose();
    norm.row(static_cast<Index>(b)) = (e / (vb - nb)).transpose();
    explained(static_cast<Index>(b), 0) = vb - nb;
  });
  summarise(eff, o.level, r.effects);
  summarise(norm, o.level, r.normalised);
  IndexEstimate ex;
  summarise(explained, o.level, ex);
  r.explained_lower = ex.lower(0);
  r.explained_upper = ex.upper(0);
  r.resolved = r.explained_lower > 0.0;
  return r;
}

ShapleyResult shapley_effects(const BatchModel& model, const CopulaInputs& in,
                              const ShapleyOptions& o) {
  check(in);
  check(ShapleyBatch{o.permutations, o.outer, o.inner, o.variance_samples});
  check_summary(o);
  ShapleySamples s;
  shapley_sample(as_multi(model), 1, in,
                 ShapleyBatch{o.permutations, o.outer, o.inner, o.variance_samples}, o.seed, 0, s);
  return shapley_summary(s, 0, std::nullopt, o);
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
    weight[static_cast<std::size_t>(k)] =
        std::exp(support::log_gamma(static_cast<double>(k) + 1.0) +
                 support::log_gamma(static_cast<double>(d - k)) -
                 support::log_gamma(static_cast<double>(d) + 1.0));
  VectorXd sh = VectorXd::Zero(d);
  for (std::size_t s = 0; s < sets; ++s)
    for (Index i = 0; i < d; ++i)
      if (!(s >> i & 1U)) {
        const auto size = static_cast<std::size_t>(__builtin_popcountll(s));
        sh(i) += weight[size] * (value[s | (std::size_t{1} << i)] - value[s]);
      }
  return sh;
}

void sobol_sample(const MultiModel& model, std::size_t columns, const IndependentInputs& in,
                  std::size_t samples_per_batch, std::uint64_t seed, std::size_t batch,
                  SobolSamples& s) {
  const auto d = static_cast<Index>(in.quantile.size());
  if (d < 1 || samples_per_batch < 2 || columns < 1)
    throw std::invalid_argument("sobol_indices: needs >= 1 input, samples >= 2, >= 1 column");
  if (s.columns != 0 && s.columns != columns)
    throw std::invalid_argument("sobol_sample: every batch needs the same model columns");
  const auto n = static_cast<Index>(samples_per_batch);
  // Matrices A and B of independent points, row chunks keyed by batch and chunk index; then A
  // with its column j taken from B, for each j: N (d + 2) points in all.
  constexpr Index kChunk = 256;
  MatrixXd a(n, d), bm(n, d);
  engine::parallel_loop(Index{0}, (n + kChunk - 1) / kChunk, [&](Index c) {
    NormalStream g =
        stream(seed, kSobolRows, (std::uint64_t{batch} << 32) | static_cast<std::uint64_t>(c));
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
  const MatrixXd y = evaluate(model, columns, x);
  const auto append = [](MatrixXd& to, const MatrixXd& rows) {
    MatrixXd all(to.rows() + rows.rows(), rows.cols());
    all << to, rows;
    to = std::move(all);
  };
  if (s.columns == 0) {
    s.columns = columns;
    s.a.resize(0, static_cast<Index>(columns));
    s.b.resize(0, static_cast<Index>(columns));
    s.ab.assign(static_cast<std::size_t>(d), MatrixXd(0, static_cast<Index>(columns)));
  }
  append(s.a, y.topRows(n));
  append(s.b, y.middleRows(n, n));
  for (Index j = 0; j < d; ++j)
    append(s.ab[static_cast<std::size_t>(j)], y.middleRows((j + 2) * n, n));
  s.evaluations += static_cast<std::size_t>(x.rows());
}

SobolResult sobol_summary(const SobolSamples& s, std::size_t column, const SobolOptions& o,
                          std::optional<std::size_t> noise_column) {
  if (s.a.rows() < 2 || column >= s.columns || o.bootstrap < 2 ||
      !(o.level > 0.0 && o.level < 1.0) || (noise_column && *noise_column >= s.columns))
    throw std::invalid_argument(
        "sobol_indices: needs samples >= 2, bootstrap >= 2, 0 < level < 1 and a column");
  const auto d = static_cast<Index>(s.ab.size());
  const auto col = static_cast<Index>(column);
  const Index n = s.a.rows();
  const VectorXd fa = s.a.col(col), fb = s.b.col(col);
  // Saltelli et al. (2010): first order mean(fB (fABj - fA)) / V, with fB centred on the mean
  // of fA and fB (the same expectation, as E[fABj - fA] = 0, but a variance that does not grow
  // with the output's mean: an output far from 0, such as SDLP, needs it); Jansen: total
  // mean((fA - fABj)^2) / (2 V); V the variance of fA and fB together.
  auto indices = [&](const std::vector<Index>& rows, VectorXd& first, VectorXd& total) {
    const auto m = static_cast<double>(rows.size());
    double sum = 0.0, s2 = 0.0;
    for (Index i : rows) sum += fa(i) + fb(i), s2 += fa(i) * fa(i) + fb(i) * fb(i);
    double noise = 0.0;
    if (noise_column) {
      const auto nc = static_cast<Index>(*noise_column);
      for (Index i : rows) noise += s.a(i, nc) + s.b(i, nc);
      noise /= 2.0 * m;
    }
    const double v_noisy = (s2 - sum * sum / (2.0 * m)) / (2.0 * m - 1.0);
    const double v = v_noisy - noise;
    const double mean = sum / (2.0 * m);
    first.resize(d), total.resize(d);
    for (Index j = 0; j < d; ++j) {
      const MatrixXd& ab = s.ab[static_cast<std::size_t>(j)];
      double f1 = 0.0, ft = 0.0;
      for (Index i : rows) {
        const double fab = ab(i, col);
        f1 += (fb(i) - mean) * (fab - fa(i));
        ft += (fa(i) - fab) * (fa(i) - fab);
      }
      first(j) = f1 / m / v;
      total(j) = (ft / (2.0 * m) - noise) / v;
    }
    return v_noisy;
  };
  SobolResult r;
  r.evaluations = s.evaluations;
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

SobolResult sobol_indices(const BatchModel& model, const IndependentInputs& in,
                          const SobolOptions& o) {
  if (in.quantile.empty() || o.samples < 2 || o.bootstrap < 2 || !(o.level > 0.0 && o.level < 1.0))
    throw std::invalid_argument(
        "sobol_indices: needs >= 1 input, samples >= 2, bootstrap >= 2, 0 < level < 1");
  SobolSamples s;
  sobol_sample(as_multi(model), 1, in, o.samples, o.seed, 0, s);
  return sobol_summary(s, 0, o);
}

}  // namespace drivepop::analysis::sensitivity
