// Joint calibration on Tables 3 and 5: log least squares over the Phase-1
// linear models (Lyapunov) and the Phase-2 threshold models (quasi-linear closure for the grid
// and first descent, then Monte Carlo with common random numbers), with the profile over the
// corner and Gauss-Newton standard errors as in calibrate().
#include "drivepop/analysis/thesis/joint.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "drivepop/engine/quasilinear.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/support/format.hpp"
#include "nelder_mead.hpp"

namespace drivepop::analysis::thesis {

const char* to_string(Table5Method m) {
  return m == Table5Method::monte_carlo ? "monte_carlo" : "quasi_linear";
}

std::array<bool, kJointValues> joint_mask(const JointSelection& s) {
  std::array<bool, kJointValues> m{};
  for (std::size_t i = 0; i < 30; ++i) {
    m[i] = s.table3;
    m[30 + i] = s.table5;
  }
  if (s.drop_suspect_copies) {
    for (std::size_t model : {9u, 10u}) {  // 1-based: low-pass (0) and yaw (2)
      m[30 + 3 * (model - 1)] = false;
      m[30 + 3 * (model - 1) + 2] = false;
    }
  }
  return m;
}

namespace {

using detail::gauss_newton_identification;
using detail::grid_then_nelder_mead;
using detail::Minimum;
using detail::nelder_mead;
using detail::Objective;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint64_t kVariantJoint = 14;  // RunKey variant of the Table 5 Monte Carlo

CalibrationParams from_log(const std::vector<double>& x, const JointOptions& o) {
  return {std::exp(x[0]), std::exp(x[1] + x[2]), std::exp(x[2]), o.spectrum, o.entry};
}

bool in_range(const CalibrationParams& p) {
  return std::isfinite(p.gain_scale) && std::isfinite(p.gust_ms) &&
         std::isfinite(p.gust_corner_rad_per_s) && p.gain_scale >= 1e-6 && p.gain_scale <= 1.0 &&
         p.gust_ms >= 1e-6 && p.gust_ms <= 1e4 && p.gust_corner_rad_per_s >= 1e-3 &&
         p.gust_corner_rad_per_s <= 1e3;
}

// The three modelled mean squares of one model (low-pass reading, lat, yaw) against its row.
std::array<double, 3> log_errors(double low, double lat, double yaw, const MeanSquareRow& row) {
  return {std::log(low / row.ms_low), std::log(lat / row.ms_lat), std::log(yaw / row.ms_yaw)};
}

// Table 3: the Phase-1 loops' Lyapunov moments. Returns the penalty (0 if all stable).
double table3_errors(const engine::Vehicle& v, const engine::Environment& env,
                     const ThesisData& data, LowPassReading reading, std::vector<double>& r) {
  const std::vector<engine::Driver> drivers = phase1_drivers(data, data.table2);
  double penalty = 0.0;
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    const double max_real = engine::linear_stability(v, drivers[i]).max_real;
    if (!(max_real < -1e-9)) {
      penalty += kUnstablePenalty * (1.0 + std::min(max_real, 1e3));
      continue;
    }
    try {
      const engine::StationaryMoments m =
          engine::ClosedLoop(v, drivers[i], env, engine::SimulationOptions{})
              .stationary_continuous();
      const auto e = log_errors(low_pass_measure(m, reading), m.ms_lat, m.ms_yaw, data.table3[i]);
      for (std::size_t k = 0; k < 3; ++k) r[3 * i + k] = e[k];
    } catch (const std::domain_error&) {
      penalty += kUnstablePenalty;
    }
  }
  return penalty;
}

// Table 5 by the quasi-linear closure.
double table5_quasi_linear(const engine::Vehicle& v, const engine::Environment& env,
                           const ThesisData& data, const JointOptions& opt,
                           std::vector<double>& r) {
  double penalty = 0.0;
  for (std::size_t i = 0; i < data.table4.size(); ++i) {
    try {
      const engine::ClosedLoop loop(v, data.table4[i], env, opt.mc.sim);
      const engine::StationaryMoments m = engine::stationary_quasilinear(loop).moments;
      const auto e =
          log_errors(low_pass_measure(m, opt.reading), m.ms_lat, m.ms_yaw, data.table5[i]);
      for (std::size_t k = 0; k < 3; ++k) r[30 + 3 * i + k] = e[k];
    } catch (const std::domain_error&) {
      penalty += kUnstablePenalty;
    }
  }
  return penalty;
}

// Table 5 by Monte Carlo: all models' replicates in one batch, RunKey{seed, 14, model, r}.
double table5_monte_carlo(const engine::Vehicle& v, const engine::Environment& env,
                          const ThesisData& data, const JointOptions& opt, std::vector<double>& r) {
  const std::size_t nm = data.table4.size(), nr = opt.mc.replicates;
  std::vector<engine::Driver> drivers;
  std::vector<engine::RunKey> keys;
  for (std::size_t i = 0; i < nm; ++i)
    for (std::size_t k = 0; k < nr; ++k) {
      drivers.push_back(data.table4[i]);
      keys.push_back({opt.mc.seed, kVariantJoint, i, k});
    }
  std::vector<engine::RunMeasures> out(drivers.size());
  engine::default_kernel().run({v, env, opt.mc.sim, drivers, keys}, out);
  double penalty = 0.0;
  for (std::size_t i = 0; i < nm; ++i) {
    double low = 0, lat = 0, yaw = 0;
    bool diverged = false;
    for (std::size_t k = 0; k < nr; ++k) {
      const engine::RunMeasures& m = out[i * nr + k];
      diverged = diverged || m.diverged;
      low += low_pass_measure(m, opt.reading);
      lat += m.ms_lat;
      yaw += m.ms_yaw;
    }
    if (diverged) {
      penalty += kUnstablePenalty;
      continue;
    }
    const auto n = static_cast<double>(nr);
    const auto e = log_errors(low / n, lat / n, yaw / n, data.table5[i]);
    for (std::size_t k = 0; k < 3; ++k) r[30 + 3 * i + k] = e[k];
  }
  return penalty;
}

}  // namespace

double joint_objective(const CalibrationParams& p, const ThesisData& data, const JointOptions& opt,
                       Table5Method method, std::vector<double>* residuals) {
  std::vector<double> r(kJointValues, kNaN);
  if (residuals) *residuals = r;
  if (!in_range(p)) return 2 * kUnstablePenalty;
  const engine::Vehicle v = thesis_vehicle(p);
  const engine::Environment env = thesis_environment(p);
  const std::array<bool, kJointValues> mask = joint_mask(opt.selection);
  double penalty = 0.0;
  if (opt.selection.table3) penalty += table3_errors(v, env, data, opt.reading, r);
  if (opt.selection.table5)
    penalty += method == Table5Method::monte_carlo ? table5_monte_carlo(v, env, data, opt, r)
                                                   : table5_quasi_linear(v, env, data, opt, r);
  double sum = 0.0;
  for (std::size_t i = 0; i < kJointValues; ++i) {
    if (!mask[i]) r[i] = kNaN;
    if (mask[i] && std::isfinite(r[i])) sum += r[i] * r[i];
  }
  if (residuals) *residuals = r;
  return penalty > 0 ? penalty : sum;
}

namespace {

// The fit's state: the data, options, the corner's cap and an evaluation counter.
struct JointProblem {
  const ThesisData& data;
  const JointOptions& opt;
  double log_cap;
  std::size_t evaluations = 0;

  // The objective in theta with the corner's wall beyond the cap (as calibrate()).
  double operator()(const std::vector<double>& x, Table5Method method) {
    ++evaluations;
    if (x[2] <= log_cap) return joint_objective(from_log(x, opt), data, opt, method);
    std::vector<double> y = x;
    y[2] = log_cap;
    return joint_objective(from_log(y, opt), data, opt, method) +
           1e3 * (x[2] - log_cap) * (x[2] - log_cap);
  }
  Objective with(Table5Method method) {
    return [this, method](const std::vector<double>& x) { return (*this)(x, method); };
  }
};

// Grid, then Nelder-Mead from its best points, under the quasi-linear closure.
Minimum quasi_linear_search(JointProblem& prob) {
  return grid_then_nelder_mead(prob.with(Table5Method::quasi_linear), prob.opt.search,
                               "calibrate_joint");
}

// At the cap (within 0.1 %): the corner fixed there, the other two refined.
Minimum settle_on_cap(JointProblem& prob, Minimum best, Table5Method method, double step,
                      std::size_t evaluations, double tolerance, bool& at_cap) {
  best.x[2] = std::min(best.x[2], prob.log_cap);
  at_cap = best.x[2] > prob.log_cap - 1e-3;
  if (!at_cap) return best;
  const Objective f = prob.with(method);
  const double cap = prob.log_cap;
  const Objective g = [&](const std::vector<double>& y) { return f({y[0], y[1], cap}); };
  const Minimum m = nelder_mead(g, {best.x[0], best.x[1]}, step, evaluations, tolerance);
  return {{m.x[0], m.x[1], cap}, m.f, m.evaluations};
}

// Gauss-Newton identification over the free parameters (as calibrate()): central differences
// of step h in theta (large under Monte Carlo: the gates make the CRN objective piecewise
// smooth).
Identification identify(const JointProblem& prob, const std::vector<double>& x, bool at_cap,
                        Table5Method method, double objective, std::size_t n_values) {
  Identification id;
  id.free = {true, true, !at_cap};
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < 3; ++k)
    if (id.free[k]) free.push_back(k);
  id.n_free = free.size();
  const std::array<bool, kJointValues> mask = joint_mask(prob.opt.selection);
  const double h = method == Table5Method::monte_carlo ? 0.05 : 1e-4;
  const auto nf = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd J(static_cast<Eigen::Index>(n_values), nf);
  for (Eigen::Index j = 0; j < nf; ++j) {
    const std::size_t k = free[static_cast<std::size_t>(j)];
    std::vector<double> xp = x, xm = x, rp, rm;
    xp[k] += h;
    xm[k] -= h;
    joint_objective(from_log(xp, prob.opt), prob.data, prob.opt, method, &rp);
    joint_objective(from_log(xm, prob.opt), prob.data, prob.opt, method, &rm);
    Eigen::Index row = 0;
    for (std::size_t i = 0; i < kJointValues; ++i)
      if (mask[i]) J(row++, j) = (rp[i] - rm[i]) / (2 * h);
  }
  for (std::size_t a = 0; a < 3; ++a)
    for (std::size_t b = 0; b < 3; ++b) id.corr[a][b] = a == b ? 1.0 : 0.0;
  if (!J.allFinite() || n_values <= free.size()) return id;  // se_log stay 0: not available
  gauss_newton_identification(J, free, objective, id);
  return id;
}

// rms of the selected residuals in [begin, end).
double rms_of(const std::vector<double>& r, const std::array<bool, kJointValues>& mask,
              std::size_t begin, std::size_t end) {
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = begin; i < end; ++i)
    if (mask[i] && std::isfinite(r[i])) {
      s += r[i] * r[i];
      ++n;
    }
  return n > 0 ? std::sqrt(s / static_cast<double>(n)) : kNaN;
}

std::size_t selected_values(const JointSelection& s) {
  const std::array<bool, kJointValues> mask = joint_mask(s);
  return static_cast<std::size_t>(std::count(mask.begin(), mask.end(), true));
}

// The fit's report at fit.params under fit.method: objective, residuals, rms overall and per
// table, and the noise floor (fit.n_values set).
void score(JointFit& fit, const ThesisData& data, const JointOptions& opt) {
  const std::array<bool, kJointValues> mask = joint_mask(opt.selection);
  fit.objective = joint_objective(fit.params, data, opt, fit.method, &fit.residuals);
  fit.rms_log_error = std::sqrt(fit.objective / static_cast<double>(fit.n_values));
  fit.rms_table3 = rms_of(fit.residuals, mask, 0, 30);
  fit.rms_table5 = rms_of(fit.residuals, mask, 30, 60);
  fit.noise_floor = joint_noise_floor(fit.params, data, opt);
}

}  // namespace

double entry_intensity_scale(engine::GustEntry entry, double gain_scale) {
  if (entry == engine::GustEntry::kSteering) return 1.0;
  const engine::CarsonParams c;
  const double g = 3.92 * c.speed_ft_per_s * gain_scale * c.a / c.c;
  constexpr double kLoopBand = 1.5;  // rad/s
  return entry == engine::GustEntry::kLateralForce ? g * g : g * g / (kLoopBand * kLoopBand);
}

JointFit evaluate_joint(const ThesisData& data, const CalibrationParams& p, const JointOptions& opt,
                        Table5Method method) {
  const auto t0 = std::chrono::steady_clock::now();
  JointFit fit;
  fit.options = opt;
  fit.options.spectrum = p.gust_spectrum;
  fit.options.entry = p.gust_entry;
  fit.method = method;
  fit.fixed = true;
  fit.params = fit.quasi_linear_params = p;
  fit.n_values = selected_values(opt.selection);
  score(fit, data, opt);
  fit.evaluations = 1;
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return fit;
}

double joint_noise_floor(const CalibrationParams& p, const ThesisData& data,
                         const JointOptions& opt, std::size_t replicates) {
  if (replicates < 2)
    throw std::invalid_argument("joint_noise_floor: replicates = " + std::to_string(replicates) +
                                " violates >= 2");
  constexpr std::uint64_t kVariantFloor = 15;
  const std::vector<engine::Driver> p1 = phase1_drivers(data, data.table2);
  const std::array<bool, kJointValues> mask = joint_mask(opt.selection);
  std::vector<engine::Driver> drivers;
  std::vector<engine::RunKey> keys;
  for (std::size_t m = 0; m < 2 * kSubjects; ++m)
    for (std::size_t r = 0; r < replicates; ++r) {
      drivers.push_back(m < kSubjects ? p1[m] : data.table4[m - kSubjects]);
      keys.push_back({opt.mc.seed, kVariantFloor, m, r});
    }
  std::vector<engine::RunMeasures> out(drivers.size());
  engine::default_kernel().run(
      {thesis_vehicle(p), thesis_environment(p), opt.mc.sim, drivers, keys}, out);
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t m = 0; m < 2 * kSubjects; ++m)
    for (std::size_t k = 0; k < 3; ++k) {
      if (!mask[3 * m + k]) continue;
      double s = 0, s2 = 0;
      std::size_t n = 0;
      for (std::size_t r = 0; r < replicates; ++r) {
        const engine::RunMeasures& run = out[m * replicates + r];
        if (run.diverged) continue;
        const double v = std::log(k == 0   ? low_pass_measure(run, opt.reading)
                                  : k == 1 ? run.ms_lat
                                           : run.ms_yaw);
        s += v;
        s2 += v * v;
        ++n;
      }
      if (n < 2) return kNaN;
      const double nn = static_cast<double>(n), mean = s / nn;
      sum += std::max(0.0, (s2 - nn * mean * mean) / (nn - 1));
      ++count;
    }
  return count > 0 ? std::sqrt(sum / static_cast<double>(count)) : kNaN;
}

JointFit calibrate_joint(const ThesisData& data, const JointOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  JointOptions opt = options;
  {
    const std::vector<double>& gs = opt.search.grid_gain_scale;
    const double mid = gs.empty() ? 9e-4 : gs[gs.size() / 2];
    for (double& v : opt.search.grid_gust_intensity) v *= entry_intensity_scale(opt.entry, mid);
  }
  const CalibrationOptions& s = opt.search;
  if (!opt.selection.table3 && !opt.selection.table5)
    throw std::invalid_argument("calibrate_joint: selection violates at least one table");
  if (s.n_starts == 0 || s.grid_gain_scale.empty() || s.grid_gust_intensity.empty() ||
      s.grid_corner.empty())
    throw std::invalid_argument("calibrate_joint: n_starts and the grids violate non-empty");
  if (!(s.corner_max_rad_per_s > 0.1 && s.corner_max_rad_per_s <= 1e3))
    throw std::invalid_argument(
        "calibrate_joint: corner_max_rad_per_s = " + support::shortest(s.corner_max_rad_per_s) +
        " violates 0.1 < corner_max_rad_per_s <= 1000");
  if (opt.mc_evaluations > 0 && opt.mc.replicates < 1)
    throw std::invalid_argument("calibrate_joint: mc.replicates = 0 violates >= 1");
  JointProblem prob{data, opt, std::log(s.corner_max_rad_per_s)};
  JointFit fit;
  fit.options = opt;

  // 1. The quasi-linear fit.
  bool at_cap = false;
  Minimum best = settle_on_cap(prob, quasi_linear_search(prob), Table5Method::quasi_linear, 0.05,
                               s.max_evaluations, s.tolerance, at_cap);
  fit.quasi_linear_params = from_log(best.x, opt);
  fit.n_values = selected_values(opt.selection);
  fit.quasi_linear_rms =
      std::sqrt(joint_objective(fit.quasi_linear_params, data, opt, Table5Method::quasi_linear) /
                static_cast<double>(fit.n_values));

  // 2. Monte Carlo refinement from there (Table 5 only: Table 3 is exact either way).
  fit.method = Table5Method::quasi_linear;
  if (opt.mc_evaluations > 0 && opt.selection.table5) {
    fit.method = Table5Method::monte_carlo;
    const Objective f = prob.with(Table5Method::monte_carlo);
    Minimum m = nelder_mead(f, best.x, 0.1, opt.mc_evaluations, 1e-8);
    best = settle_on_cap(prob, m, Table5Method::monte_carlo, 0.05, opt.mc_evaluations / 2 + 1, 1e-8,
                         at_cap);
  }
  fit.corner_at_bound = at_cap;
  fit.params = from_log(best.x, opt);
  score(fit, data, opt);
  fit.identification = identify(prob, best.x, at_cap, fit.method, fit.objective, fit.n_values);

  // 3. The profile over the corner (gain_scale and intensity re-optimised at each corner).
  const std::size_t budget =
      fit.method == Table5Method::monte_carlo ? opt.profile_mc_evaluations : s.max_evaluations;
  const Objective f = prob.with(fit.method);
  for (double corner : opt.profile_corners) {
    if (!(corner > 0 && corner <= s.corner_max_rad_per_s)) continue;
    const double lc = std::log(corner);
    const Objective g = [&](const std::vector<double>& y) { return f({y[0], y[1], lc}); };
    const Minimum m = nelder_mead(g, {best.x[0], best.x[1]}, 0.2, budget, 1e-8);
    fit.profile.push_back({2, corner, std::sqrt(m.f / static_cast<double>(fit.n_values))});
  }
  fit.evaluations = prob.evaluations;
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return fit;
}

}  // namespace drivepop::analysis::thesis

namespace drivepop::analysis::thesis {

std::vector<Phase2Subject> phase2_at(const ThesisData& data, const JointFit& fit,
                                     Phase2Options opt) {
  opt.reading = fit.options.reading;
  return fit_phase2(data, data.table2, fit.params, opt);
}

namespace {

using support::printf_string;

std::string tables_of(const JointSelection& s) {
  std::string t = s.table3 && s.table5 ? "3+5" : s.table3 ? "3" : "5";
  if (s.table5 && s.drop_suspect_copies) t += " (copies dropped)";
  return t;
}

// "band_pass, side_slip (ft^2/s^2)".
std::string gust_of(const JointOptions& o) {
  return std::string(engine::to_string(o.spectrum)) + ", " + engine::to_string(o.entry) + " (" +
         engine::ms_unit(o.entry) + ")";
}

// "1.23e-3 (x/ 1.05)" or "at bound".
std::string with_se(double value, double se_log, bool free) {
  if (!free) return printf_string("%.4g", value) + " (bound)";
  if (!(se_log > 0)) return printf_string("%.4g", value);
  return printf_string("%.4g", value) + " (x/ " + printf_string("%.2f", std::exp(se_log)) + ")";
}

}  // namespace

std::string joint_report_markdown(const ThesisData& data, const std::vector<JointFit>& fits,
                                  const std::vector<std::vector<Phase2Subject>>& phase2) {
  std::string out =
      "| reading | gust (spectrum, entry) | tables | values | method | gain_scale | intensity "
      "(ms unit x s/rad) | corner (rad/s) | rms all | rms T3 | rms T5 | noise floor | corner "
      "profile (rms) | Phase-2 matched | s |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t f = 0; f < fits.size(); ++f) {
    const JointFit& j = fits[f];
    const Identification& id = j.identification;
    std::string profile;
    for (const ProfilePoint& p : j.profile)
      profile += (profile.empty() ? "" : ", ") + printf_string("%g", p.value) + ": " +
                 printf_string("%.4f", p.rms_log_error);
    std::string matched = "-";
    if (f < phase2.size() && !phase2[f].empty()) {
      std::size_t n = 0;
      std::string who;
      for (std::size_t i = 0; i < phase2[f].size(); ++i)
        if (phase2[f][i].matched) {
          ++n;
          who += (who.empty() ? "" : " ") + std::to_string(i + 1);
        }
      matched = std::to_string(n) + " (" + who + ")";
    }
    out += std::string("| ") + to_string(j.options.reading) + " | " + gust_of(j.options) + " | " +
           tables_of(j.options.selection) + " | " + std::to_string(j.n_values) + " | " +
           (j.fixed ? std::string("fixed, ") : std::string()) + to_string(j.method) + " | " +
           with_se(j.params.gain_scale, id.se_log[0], id.free[0]) + " | " +
           with_se(j.params.gust_intensity(), id.se_log[1], id.free[1]) + " | " +
           with_se(j.params.gust_corner_rad_per_s, id.se_log[2], id.free[2]) + " | " +
           printf_string("%.4f", j.rms_log_error) + " | " + printf_string("%.4f", j.rms_table3) +
           " | " + printf_string("%.4f", j.rms_table5) + " | " +
           printf_string("%.4f", j.noise_floor) + " | " + profile + " | " + matched + " | " +
           printf_string("%.1f", j.seconds) + " |\n";
  }
  out +=
      "\nResiduals ln(model / table), per fit: Table 3 then Table 5, per model (low-pass, lat, "
      "yaw); '.' = not fitted.\n\n";
  for (std::size_t f = 0; f < fits.size(); ++f) {
    const JointFit& j = fits[f];
    out += std::string("**") + to_string(j.options.reading) + ", " + gust_of(j.options) +
           ", tables " + tables_of(j.options.selection) +
           "**\n\n| model | T3 low | T3 lat | T3 yaw | T5 low | "
           "T5 lat | T5 yaw |\n|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < data.table3.size(); ++i) {
      out += "| " + std::to_string(i + 1);
      for (std::size_t t = 0; t < 2; ++t)
        for (std::size_t k = 0; k < 3; ++k) {
          const double r =
              j.residuals.size() == kJointValues ? j.residuals[30 * t + 3 * i + k] : kNaN;
          out += std::isfinite(r) ? " | " + printf_string("%+.3f", r) : " | .";
        }
      out += " |\n";
    }
    out += "\n";
  }
  return out;
}

}  // namespace drivepop::analysis::thesis
