// Calibration of the thesis vehicle's gain_scale and of the gust (mean square, corner) by least
// squares on the logarithms of Table 3's 30 Phase-1 values, with the continuous Lyapunov
// equation in the inner loop; Nelder-Mead in the log-parameters from the best points of a
// coarse grid; identification from the Gauss-Newton curvature and a profile of the objective.
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <stdexcept>

#include <Eigen/Dense>

#include "drivepop/analysis/thesis/thesis.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/support/format.hpp"
#include "nelder_mead.hpp"

namespace drivepop::analysis::thesis {

namespace {

using detail::gauss_newton_identification;
using detail::grid_then_nelder_mead;
using detail::Minimum;
using detail::nelder_mead;
using detail::Objective;

// theta = (ln gain_scale, ln intensity, ln corner); gust_ms = intensity * corner.
CalibrationParams from_log(const std::vector<double>& x) {
  return {std::exp(x[0]), std::exp(x[1] + x[2]), std::exp(x[2])};
}

bool in_range(const CalibrationParams& p) {
  return p.gain_scale >= 1e-6 && p.gain_scale <= 1.0 && p.gust_ms >= 1e-6 && p.gust_ms <= 1e4 &&
         p.gust_corner_rad_per_s >= 1e-3 && p.gust_corner_rad_per_s <= 1e3;
}

}  // namespace

double phase1_objective(const CalibrationParams& p, const std::vector<engine::Driver>& drivers,
                        const std::vector<MeanSquareRow>& table3, std::vector<double>* residuals) {
  if (drivers.size() != table3.size())
    throw std::invalid_argument("phase1_objective: " + std::to_string(drivers.size()) +
                                " drivers for " + std::to_string(table3.size()) + " models");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (residuals) residuals->assign(3 * drivers.size(), nan);
  if (!(std::isfinite(p.gain_scale) && std::isfinite(p.gust_ms) &&
        std::isfinite(p.gust_corner_rad_per_s)) ||
      !in_range(p))
    return 2 * kUnstablePenalty;
  const engine::Vehicle vehicle = thesis_vehicle(p);
  const engine::Environment env = thesis_environment(p);
  double sum = 0.0, penalty = 0.0;
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    const double max_real = engine::linear_stability(vehicle, drivers[i]).max_real;
    if (!(max_real < -1e-9)) {
      penalty += kUnstablePenalty * (1.0 + std::min(max_real, 1e3));
      continue;
    }
    engine::StationaryMoments m{};
    try {
      m = engine::ClosedLoop(vehicle, drivers[i], env, engine::SimulationOptions{})
              .stationary_continuous();
    } catch (const std::domain_error&) {
      penalty += kUnstablePenalty;
      continue;
    }
    const std::array<double, 3> e = {std::log(m.ms_delta_l / table3[i].ms_low),
                                     std::log(m.ms_lat / table3[i].ms_lat),
                                     std::log(m.ms_yaw / table3[i].ms_yaw)};
    for (std::size_t k = 0; k < 3; ++k) {
      sum += e[k] * e[k];
      if (residuals) (*residuals)[3 * i + k] = e[k];
    }
  }
  return penalty > 0 ? penalty : sum;
}

namespace {

void check_calibration_options(const CalibrationOptions& opt) {
  if (opt.n_starts == 0 || opt.grid_gain_scale.empty() || opt.grid_gust_intensity.empty() ||
      opt.grid_corner.empty())
    throw std::invalid_argument("calibrate: n_starts and the grids violate non-empty");
  if (!(opt.corner_max_rad_per_s > 0.1 && opt.corner_max_rad_per_s <= 1e3))
    throw std::invalid_argument(
        "calibrate: corner_max_rad_per_s = " + support::shortest(opt.corner_max_rad_per_s) +
        " violates 0.1 < corner_max_rad_per_s <= 1000");
}

// The Phase-1 objective in the log-parameters, each call counted in evaluations. The corner is
// bounded above; beyond the bound the objective continues at its value on the bound plus a
// steep quadratic wall, so that Nelder-Mead can settle on the bound.
Objective walled_objective(const std::vector<engine::Driver>& drivers,
                           const std::vector<MeanSquareRow>& table3, double log_cap,
                           std::size_t& evaluations) {
  return [&drivers, &table3, log_cap, &evaluations](const std::vector<double>& x) {
    ++evaluations;
    if (x[2] <= log_cap) return phase1_objective(from_log(x), drivers, table3);
    std::vector<double> y = x;
    y[2] = log_cap;
    return phase1_objective(from_log(y), drivers, table3) +
           1e3 * (x[2] - log_cap) * (x[2] - log_cap);
  };
}

// Coarse grid, then Nelder-Mead from its best points; at the bound (within 0.1 %) the corner
// is fixed there and the other two refined (corner_at_bound).
Minimum calibration_optimum(const Objective& f, const CalibrationOptions& opt, double log_cap,
                            bool& corner_at_bound) {
  Minimum best = grid_then_nelder_mead(f, opt, "calibrate");
  best.x[2] = std::min(best.x[2], log_cap);
  corner_at_bound = best.x[2] > log_cap - 1e-3;
  if (corner_at_bound) {
    const Objective g = [&](const std::vector<double>& y) { return f({y[0], y[1], log_cap}); };
    const Minimum m =
        nelder_mead(g, {best.x[0], best.x[1]}, 0.05, opt.max_evaluations, opt.tolerance);
    best.x = {m.x[0], m.x[1], log_cap};
    best.f = m.f;
  }
  return best;
}

// Gauss-Newton curvature over the free parameters at x: J = d residuals / d theta (central
// differences; one-sided inwards for none: a parameter at its bound is not free).
void identify(const std::vector<double>& x, const std::vector<engine::Driver>& drivers,
              const std::vector<MeanSquareRow>& table3, std::size_t nr, double objective,
              bool corner_at_bound, Identification& id) {
  id.free = {true, true, !corner_at_bound};
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < 3; ++k)
    if (id.free[k]) free.push_back(k);
  id.n_free = free.size();
  const auto nf = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd J(static_cast<Eigen::Index>(nr), nf);
  const double h = 1e-4;
  for (Eigen::Index j = 0; j < nf; ++j) {
    const std::size_t k = free[static_cast<std::size_t>(j)];
    std::vector<double> xp = x, xm = x, rp, rm;
    xp[k] += h;
    xm[k] -= h;
    phase1_objective(from_log(xp), drivers, table3, &rp);
    phase1_objective(from_log(xm), drivers, table3, &rm);
    for (std::size_t i = 0; i < nr; ++i)
      J(static_cast<Eigen::Index>(i), j) = (rp[i] - rm[i]) / (2 * h);
  }
  if (!J.allFinite())
    throw std::runtime_error(
        "calibrate: the Jacobian at the optimum is not finite (a Phase-1 "
        "loop is unstable next to it)");
  gauss_newton_identification(J, free, objective, id);
}

// The objective's minimum with parameter k fixed at `fixed`, the other two re-optimised from x.
double profile_at(const Objective& f, const std::vector<double>& x, const CalibrationOptions& opt,
                  std::size_t k, double fixed) {
  const Objective g = [&](const std::vector<double>& y) {
    std::vector<double> z(3);
    for (std::size_t a = 0, j = 0; a < 3; ++a) z[a] = a == k ? fixed : y[j++];
    return f(z);
  };
  std::vector<double> y0;
  for (std::size_t a = 0; a < 3; ++a)
    if (a != k) y0.push_back(x[a]);
  Minimum m = nelder_mead(g, y0, 0.2, opt.max_evaluations, 1e-8);
  m = nelder_mead(g, m.x, 0.05, opt.max_evaluations, 1e-8);
  return m.f;
}

// Profile: gain_scale and intensity at the optimum times each profile factor, the corner at
// each profile corner below the bound; then the corner's 95 % lower bound.
void profile(const Objective& f, const std::vector<double>& x, const CalibrationOptions& opt,
             CalibrationResult& res) {
  const double nn = static_cast<double>(res.residuals.size());
  for (std::size_t k = 0; k < 2; ++k)
    for (double factor : opt.profile_factors) {
      const double ssr = profile_at(f, x, opt, k, x[k] + std::log(factor));
      res.profile.push_back({k, std::exp(x[k]) * factor, std::sqrt(ssr / nn)});
    }
  for (double corner : opt.profile_corners) {
    if (!(corner > 0 && corner < opt.corner_max_rad_per_s)) continue;
    const double ssr = profile_at(f, x, opt, 2, std::log(corner));
    res.profile.push_back({2, corner, std::sqrt(ssr / nn)});
  }
  // The corner's 95 % lower bound: bisection in ln(corner) on n ln(SSR/SSR_min) = 3.84.
  const auto excess = [&](double log_corner) {
    return nn * std::log(profile_at(f, x, opt, 2, log_corner) / res.objective) - 3.84;
  };
  double lo = std::log(0.1), hi = x[2];
  if (excess(lo) <= 0) {
    res.corner_lower_bound_rad_per_s = 0.1;
  } else {
    for (int it = 0; it < 8; ++it) {  // ln-bracket of 5.7 / 2^8: 2 % in the corner
      const double mid = 0.5 * (lo + hi);
      (excess(mid) > 0 ? lo : hi) = mid;
    }
    res.corner_lower_bound_rad_per_s = std::exp(hi);
  }
}

}  // namespace

CalibrationResult calibrate(const ThesisData& data, const std::vector<Gains>& gains,
                            const CalibrationOptions& opt) {
  check_calibration_options(opt);
  const std::vector<engine::Driver> drivers = phase1_drivers(data, gains);
  const double log_cap = std::log(opt.corner_max_rad_per_s);
  CalibrationResult res;
  const Objective f = walled_objective(drivers, data.table3, log_cap, res.evaluations);
  const Minimum best = calibration_optimum(f, opt, log_cap, res.corner_at_bound);
  res.params = from_log(best.x);
  res.objective = phase1_objective(res.params, drivers, data.table3, &res.residuals);
  const std::size_t nr = res.residuals.size();
  res.rms_log_error = std::sqrt(res.objective / static_cast<double>(nr));
  identify(best.x, drivers, data.table3, nr, res.objective, res.corner_at_bound,
           res.identification);
  profile(f, best.x, opt, res);
  return res;
}

}  // namespace drivepop::analysis::thesis
