#include "drivepop/support/nelder_mead.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace drivepop::support {
namespace {

using Simplex = NelderMeadOptions::Simplex;

struct State {
  const Objective& f;
  std::vector<std::vector<double>> s;  // vertices
  std::vector<double> fs;              // their values
  std::size_t evaluations = 0;

  // A NaN objective ranks last (as +inf): the vertices' sort needs a strict weak order.
  double eval(const std::vector<double>& x) {
    ++evaluations;
    const double v = f(x);
    return std::isnan(v) ? std::numeric_limits<double>::infinity() : v;
  }
};

// Slots of the vertices from best to worst.
std::vector<std::size_t> rank(const std::vector<double>& fs) {
  std::vector<std::size_t> order(fs.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return fs[a] < fs[b]; });
  return order;
}

// Moves the vertices into rank order; the ranks are then the slots.
void move_into_rank_order(State& st, std::vector<std::size_t>& order) {
  std::vector<std::vector<double>> s;
  std::vector<double> fs;
  for (auto i : order) {
    s.push_back(st.s[i]);
    fs.push_back(st.fs[i]);
  }
  st.s = std::move(s);
  st.fs = std::move(fs);
  std::iota(order.begin(), order.end(), std::size_t{0});
}

bool converged(const State& st, std::size_t best, std::size_t worst, const NelderMeadOptions& o) {
  const std::size_t n = st.s.size() - 1;
  double size = 0.0;
  for (std::size_t i = 0; i <= n; ++i)
    for (std::size_t k = 0; k < n; ++k) size = std::max(size, std::abs(st.s[i][k] - st.s[best][k]));
  return std::abs(st.fs[worst] - st.fs[best]) <= o.f_tolerance * (1.0 + std::abs(st.fs[best])) &&
         size < o.x_tolerance;
}

// One reflection, expansion, contraction or shrink of the worst vertex.
void step_once(State& st, std::size_t best, std::size_t second, std::size_t worst) {
  const std::size_t n = st.s.size() - 1;
  std::vector<double> c(n, 0.0);
  for (std::size_t i = 0; i <= n; ++i)
    if (i != worst)
      for (std::size_t k = 0; k < n; ++k) c[k] += st.s[i][k] / static_cast<double>(n);
  auto along = [&](double t) {
    std::vector<double> x(n);
    for (std::size_t k = 0; k < n; ++k) x[k] = c[k] + t * (st.s[worst][k] - c[k]);
    return x;
  };
  auto replace_worst = [&](std::vector<double> x, double fx) {
    st.s[worst] = std::move(x);
    st.fs[worst] = fx;
  };
  std::vector<double> xr = along(-1.0);
  const double fr = st.eval(xr);
  if (fr < st.fs[best]) {
    std::vector<double> xe = along(-2.0);
    const double fe = st.eval(xe);
    if (fe < fr)
      replace_worst(std::move(xe), fe);
    else
      replace_worst(std::move(xr), fr);
    return;
  }
  if (fr < st.fs[second]) {
    replace_worst(std::move(xr), fr);
    return;
  }
  const bool outside = fr < st.fs[worst];
  std::vector<double> xc = along(outside ? -0.5 : 0.5);
  const double fc = st.eval(xc);
  if (fc < (outside ? fr : st.fs[worst])) {
    replace_worst(std::move(xc), fc);
    return;
  }
  for (std::size_t i = 0; i <= n; ++i) {  // shrink towards the best
    if (i == best) continue;
    for (std::size_t k = 0; k < n; ++k)
      st.s[i][k] = st.s[best][k] + 0.5 * (st.s[i][k] - st.s[best][k]);
    st.fs[i] = st.eval(st.s[i]);
  }
}

}  // namespace

Minimum nelder_mead(const Objective& f, const std::vector<double>& x0,
                    const std::vector<double>& step, const NelderMeadOptions& options) {
  const std::size_t n = x0.size();
  if (step.size() != n || n == 0)
    throw std::invalid_argument("nelder_mead: " + std::to_string(step.size()) + " steps for " +
                                std::to_string(n) + " coordinates violates one step each, n > 0");
  State st{f, std::vector<std::vector<double>>(n + 1, x0), std::vector<double>(n + 1)};
  for (std::size_t i = 0; i < n; ++i) st.s[i + 1][i] += step[i];
  for (std::size_t i = 0; i <= n; ++i) st.fs[i] = st.eval(st.s[i]);
  while (st.evaluations < options.max_evaluations) {
    std::vector<std::size_t> order = rank(st.fs);
    if (options.simplex == Simplex::kRanked) move_into_rank_order(st, order);
    const std::size_t best = order.front(), worst = order.back(), second = order[n - 1];
    if (converged(st, best, worst, options)) break;
    step_once(st, best, second, worst);
  }
  const auto it = std::min_element(st.fs.begin(), st.fs.end());
  return {st.s[static_cast<std::size_t>(it - st.fs.begin())], *it, st.evaluations};
}

}  // namespace drivepop::support
