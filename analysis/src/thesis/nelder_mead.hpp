#pragma once
// The numerics the thesis pipeline's least-squares fits share (thesis_calibration.cpp,
// thesis_joint.cpp): the grid search before Nelder-Mead (drivepop/support's), the
// Gauss-Newton identification after it; internal to the library.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "drivepop/analysis/thesis/thesis.hpp"
#include "drivepop/support/nelder_mead.hpp"

namespace drivepop::analysis::thesis::detail {

using support::Objective;

using support::Minimum;

// Nelder-Mead from x0 with the same initial step in every coordinate, the simplex held in
// place (the thesis's fits were made so).
inline Minimum nelder_mead(const Objective& f, const std::vector<double>& x0, double step,
                           std::size_t max_evaluations, double tolerance) {
  support::NelderMeadOptions o;
  o.max_evaluations = max_evaluations;
  o.f_tolerance = tolerance;
  o.x_tolerance = 1e-6;
  o.simplex = support::NelderMeadOptions::Simplex::kInPlace;
  return support::nelder_mead(f, x0, std::vector<double>(x0.size(), step), o);
}

// The search both calibrations share: f on the coarse log grid of opt (corners above
// corner_max_rad_per_s left out), then Nelder-Mead from the best n_starts points, each
// restarted once from its result (Nelder-Mead can stall on a degenerate simplex). `who` names
// the caller in the errors: no grid point, or every grid point unstable.
inline Minimum grid_then_nelder_mead(const Objective& f, const CalibrationOptions& opt,
                                     const std::string& who) {
  std::vector<std::pair<double, std::vector<double>>> grid;
  for (double g : opt.grid_gain_scale)
    for (double q : opt.grid_gust_intensity)
      for (double c : opt.grid_corner) {
        if (c > opt.corner_max_rad_per_s) continue;
        const std::vector<double> x = {std::log(g), std::log(q), std::log(c)};
        grid.emplace_back(f(x), x);
      }
  if (grid.empty())
    throw std::invalid_argument(who + ": no grid corner is <= corner_max_rad_per_s");
  std::sort(grid.begin(), grid.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (grid.front().first >= kUnstablePenalty)
    throw std::runtime_error(who + ": every grid point makes some loop unstable");
  Minimum best{{}, std::numeric_limits<double>::infinity(), 0};
  for (std::size_t k = 0; k < std::min(opt.n_starts, grid.size()); ++k) {
    Minimum m = nelder_mead(f, grid[k].second, 0.5, opt.max_evaluations, opt.tolerance);
    m = nelder_mead(f, m.x, 0.1, opt.max_evaluations, opt.tolerance);
    if (m.f < best.f) best = m;
  }
  return best;
}

// Gauss-Newton identification at an optimum: J (residuals x free parameters, finite, more rows
// than columns) of the free parameters `free` (indices into theta), objective = SSR. Sets
// se_log (0 for a parameter that is not free), corr (identity outside the free block) and
// J'J's eigen-decomposition, cov = s^2 (J'J)^-1 with s^2 = SSR / (rows - free).
inline void gauss_newton_identification(const Eigen::MatrixXd& J,
                                        const std::vector<std::size_t>& free, double objective,
                                        Identification& id) {
  id.se_log = {};
  for (std::size_t a = 0; a < 3; ++a)
    for (std::size_t b = 0; b < 3; ++b) id.corr[a][b] = a == b ? 1.0 : 0.0;
  id.hessian_eigenvalues = {};
  id.hessian_eigenvectors = {};
  const auto nf = static_cast<Eigen::Index>(free.size());
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  const double s2 = objective / static_cast<double>(J.rows() - nf);
  const Eigen::MatrixXd cov = s2 * JtJ.inverse();
  for (Eigen::Index a = 0; a < nf; ++a) {
    const std::size_t ka = free[static_cast<std::size_t>(a)];
    id.se_log[ka] = std::sqrt(cov(a, a));
    for (Eigen::Index b = 0; b < nf; ++b)
      id.corr[ka][free[static_cast<std::size_t>(b)]] = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(JtJ);
  for (Eigen::Index a = 0; a < nf; ++a) {
    id.hessian_eigenvalues[static_cast<std::size_t>(a)] = es.eigenvalues()(a);
    for (Eigen::Index b = 0; b < nf; ++b)
      id.hessian_eigenvectors[free[static_cast<std::size_t>(b)]][static_cast<std::size_t>(a)] =
          es.eigenvectors()(b, a);
  }
}

}  // namespace drivepop::analysis::thesis::detail
