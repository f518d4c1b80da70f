// Phase 2 of the thesis, automated: per subject, thresholds y0 and psi0 (with k_y and k_psi
// raised by H(R), eq. 26) such that the gated model's low-pass steering and yaw match the
// subject's (Table 1), by Monte Carlo with common random numbers (two_targets; or the low-pass
// steering alone along one search variable, equal_ratio and thesis_ratio), with MS y_m from
// eq. 30 iterated with the search to a fixed point (or added once after it).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <Eigen/Dense>

#include "drivepop/analysis/thesis/thesis.hpp"
#include "drivepop/engine/gain_compensation.hpp"
#include "drivepop/engine/quasilinear.hpp"
#include "drivepop/support/format.hpp"
#include "thesis_batch.hpp"

namespace drivepop::analysis::thesis {

const char* to_string(ThresholdRule r) {
  switch (r) {
    case ThresholdRule::two_targets:
      return "two_targets";
    case ThresholdRule::equal_ratio:
      return "equal_ratio";
    case ThresholdRule::thesis_ratio:
      return "thesis_ratio";
  }
  return "?";
}

ThresholdRule parse_threshold_rule(const std::string& s) {
  for (ThresholdRule r :
       {ThresholdRule::two_targets, ThresholdRule::equal_ratio, ThresholdRule::thesis_ratio})
    if (s == to_string(r)) return r;
  throw std::invalid_argument("rule = \"" + s +
                              "\" violates one of \"two_targets\", \"equal_ratio\", "
                              "\"thesis_ratio\"");
}

const char* to_string(DriftMode m) {
  return m == DriftMode::fixed_point ? "fixed_point" : "after_search";
}

DriftMode parse_drift_mode(const std::string& s) {
  if (s == "fixed_point") return DriftMode::fixed_point;
  if (s == "after_search") return DriftMode::after_search;
  throw std::invalid_argument("drift = \"" + s +
                              "\" violates one of \"fixed_point\", \"after_search\"");
}

const char* to_string(LowPassReading r) {
  return r == LowPassReading::steer_lp ? "steer_lp" : "delta_l";
}

LowPassReading parse_low_pass_reading(const std::string& s) {
  if (s == "delta_l") return LowPassReading::delta_l;
  if (s == "steer_lp") return LowPassReading::steer_lp;
  throw std::invalid_argument("reading = \"" + s + "\" violates one of \"delta_l\", \"steer_lp\"");
}

double low_pass_measure(const engine::StationaryMoments& m, LowPassReading r) {
  return r == LowPassReading::steer_lp ? m.ms_steer_lp : m.ms_delta_l;
}

double low_pass_measure(const McMeans& m, LowPassReading r) {
  return r == LowPassReading::steer_lp ? m.ms_steer_lp : m.ms_delta_l;
}

double low_pass_measure(const engine::RunMeasures& m, LowPassReading r) {
  return r == LowPassReading::steer_lp ? m.ms_steer_lp : m.ms_delta_l;
}

namespace {

// Monte Carlo variants (the RunKey's variant field) of the pipeline's parts.
constexpr std::uint64_t kVariantSearch = 2;
constexpr std::uint64_t kVariantFinal = 3;

// A candidate threshold: R_y, f = log(MS delta_L / target) (infinite if a run diverged) and the
// Monte Carlo means behind it.
struct Eval {
  double r, f;
  McMeans m;
};

// The Phase-1 driver p with thresholds y0 = R_y sigma_y and psi0 = R_psi sigma_psi, its gains
// raised by H(R), Table 1's high-pass MS and the drift MS y_m.
engine::Driver threshold_driver(const engine::Driver& p, const Phase2Subject& s, double ms_high,
                                double r_y, double r_psi, double ms_y_m) {
  engine::Driver d = p;
  d.k_y *= engine::threshold_gain_factor(r_y);
  d.k_psi *= engine::threshold_gain_factor(r_psi);
  d.y0 = r_y * s.sigma_y;
  d.psi0 = r_psi * s.sigma_psi;
  d.ms_delta_h = ms_high;
  d.ms_y_m = ms_y_m;
  return d;
}

// Scan R_y = 0, scan_step, ... up to scan_max, then bisect the first bracket of
// log(MS delta_L / target) = 0 (bracketed: one was found). Returns the candidate with the
// smallest |f|.
template <class Evaluate>
Eval threshold_search(const Evaluate& evaluate, const Phase2Options& opt, bool& bracketed) {
  Eval best = evaluate(0.0), prev = best;
  bracketed = false;
  Eval lo = best, hi = best;
  const auto steps = static_cast<int>(std::floor(opt.scan_max / opt.scan_step + 1e-9));
  for (int k = 1; k <= steps && !bracketed; ++k) {
    const Eval e = evaluate(k * opt.scan_step);
    if (std::abs(e.f) < std::abs(best.f)) best = e;
    if (std::isfinite(prev.f) && std::isfinite(e.f) && (prev.f <= 0) != (e.f <= 0)) {
      bracketed = true;
      lo = prev;
      hi = e;
    }
    prev = e;
  }
  if (bracketed) {
    for (std::size_t k = 0; k < opt.bisection_steps; ++k) {
      // Regula falsi step, kept inside the middle half of the bracket (robust to MC noise).
      double r = lo.r - lo.f * (hi.r - lo.r) / (hi.f - lo.f);
      const double w = hi.r - lo.r;
      r = std::clamp(r, lo.r + 0.25 * w, hi.r - 0.25 * w);
      const Eval e = evaluate(r);
      if (std::abs(e.f) < std::abs(best.f)) best = e;
      if ((e.f <= 0) == (lo.f <= 0))
        lo = e;
      else
        hi = e;
    }
  }
  return best;
}

// What one subject's search works with.
struct SubjectContext {
  const engine::Vehicle& vehicle;
  const engine::Environment& env;
  const Phase2Options& opt;
  const engine::Driver& phase1;
  const MeanSquareRow& subject;
  double psi_per_y;  // R_psi / R_y of the ratio rules
  std::size_t index;
  const detail::McFunction& mc;  // the Monte Carlo (alone or in lockstep with the others)

  McMeans monte_carlo(const engine::Driver& d, const McOptions& o, std::uint64_t variant) const {
    return mc(o, {d, variant, index});
  }
};

double low_pass_se(const McMeans& m, LowPassReading r) {
  return r == LowPassReading::steer_lp ? m.se_steer_lp : m.se_delta_l;
}

// A two-target candidate: (R_y, R_psi), the log errors of the low-pass steering and the yaw
// (infinite if a run diverged), their Monte Carlo standard errors and the means behind them.
struct Eval2 {
  Eigen::Vector2d x, f, se;
  McMeans m;
  double norm() const { return f.allFinite() ? f.norm() : std::numeric_limits<double>::infinity(); }
  bool within_noise() const {
    return f.allFinite() && std::abs(f(0)) <= 2 * se(0) && std::abs(f(1)) <= 2 * se(1);
  }
};

Eval2 evaluate2(const SubjectContext& c, Phase2Subject& s, const Eigen::Vector2d& x,
                double ms_y_m) {
  const engine::Driver d = threshold_driver(c.phase1, s, c.subject.ms_high, x(0), x(1), ms_y_m);
  Eval2 e{x, {}, {}, c.monte_carlo(d, c.opt.search, kVariantSearch)};
  const double low = low_pass_measure(e.m, c.opt.reading);
  s.scan.push_back({x(0), low});
  const double inf = std::numeric_limits<double>::infinity();
  e.f = e.m.diverged == 0 ? Eigen::Vector2d(std::log(low / c.subject.ms_low),
                                            std::log(e.m.ms_yaw / c.subject.ms_yaw))
                          : Eigen::Vector2d(inf, inf);
  e.se = {low_pass_se(e.m, c.opt.reading) / low, e.m.se_yaw / e.m.ms_yaw};
  return e;
}

// The two log errors under the quasi-linear closure (nothing if its fixed point fails).
std::optional<Eigen::Vector2d> closure_errors(const SubjectContext& c, const Phase2Subject& s,
                                              const Eigen::Vector2d& x, double ms_y_m) {
  try {
    const engine::Driver d = threshold_driver(c.phase1, s, c.subject.ms_high, x(0), x(1), ms_y_m);
    const engine::StationaryMoments m =
        engine::stationary_quasilinear(engine::ClosedLoop(c.vehicle, d, c.env, c.opt.search.sim))
            .moments;
    return Eigen::Vector2d(std::log(low_pass_measure(m, c.opt.reading) / c.subject.ms_low),
                           std::log(m.ms_yaw / c.subject.ms_yaw));
  } catch (const std::domain_error&) {
    return std::nullopt;
  }
}

// d(log errors)/d(R_y, R_psi) by central differences on the closure (nothing if it fails).
std::optional<Eigen::Matrix2d> closure_jacobian(const SubjectContext& c, const Phase2Subject& s,
                                                const Eigen::Vector2d& x, double ms_y_m) {
  constexpr double h = 0.05;
  Eigen::Matrix2d j;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d lo = x, hi = x;
    hi(k) += h;
    lo(k) = std::max(0.0, lo(k) - h);
    const auto a = closure_errors(c, s, lo, ms_y_m), b = closure_errors(c, s, hi, ms_y_m);
    if (!a || !b) return std::nullopt;
    j.col(k) = (*b - *a) / (hi(k) - lo(k));
  }
  return j;
}

Eigen::Vector2d clamp_thresholds(Eigen::Vector2d x, const Phase2Options& opt) {
  for (int k = 0; k < 2; ++k) x(k) = std::clamp(x(k), 0.0, opt.scan_max);
  return x;
}

// The Gauss-Newton step of the least squares |f|^2 with the thresholds in [0, max]: a threshold
// at a bound that the step would push beyond it is held there and the other solved alone
// (min over it of |f + J_k d_k|^2), so that an unreachable pair of targets ends at the
// constrained least-squares point; at most 0.5 in each threshold.
Eigen::Vector2d bounded_step(const Eigen::Matrix2d& j, const Eigen::Vector2d& f,
                             const Eigen::Vector2d& x, double max) {
  Eigen::Vector2d step = -j.completeOrthogonalDecomposition().solve(f);
  for (int k = 0; k < 2 && step.allFinite(); ++k) {
    const bool held = (x(k) <= 0.0 && step(k) < 0) || (x(k) >= max && step(k) > 0);
    if (!held) continue;
    const int o = 1 - k;
    const double n = j.col(o).squaredNorm();
    step(k) = 0.0;
    step(o) = n > 0 ? -j.col(o).dot(f) / n : 0.0;
  }
  if (step.allFinite() && step.lpNorm<Eigen::Infinity>() > 0.5)
    step *= 0.5 / step.lpNorm<Eigen::Infinity>();
  return step;
}

// The starting point: Newton on the closure's two log errors from R = (1, 1), kept inside the
// scan's range (where the closure fails, the point reached so far).
Eigen::Vector2d closure_start(const SubjectContext& c, const Phase2Subject& s, double ms_y_m) {
  Eigen::Vector2d x(1.0, 1.0);
  for (int k = 0; k < 20; ++k) {
    const auto f = closure_errors(c, s, x, ms_y_m);
    const auto j = closure_jacobian(c, s, x, ms_y_m);
    if (!f || !j || f->norm() < 1e-4) break;
    const Eigen::Vector2d step = bounded_step(*j, *f, x, c.opt.scan_max);
    if (!step.allFinite() || step.lpNorm<Eigen::Infinity>() < 1e-6) break;
    x = clamp_thresholds(x + step, c.opt);
  }
  return x;
}

// Jacobian of the Monte Carlo log errors: the closure's, or where it fails forward differences
// of the Monte Carlo means themselves (common random numbers), step 0.1.
Eigen::Matrix2d search_jacobian(const SubjectContext& c, Phase2Subject& s, const Eval2& at,
                                double ms_y_m) {
  if (const auto j = closure_jacobian(c, s, at.x, ms_y_m)) return *j;
  Eigen::Matrix2d j;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d x = at.x;
    const double h = x(k) + 0.1 <= c.opt.scan_max ? 0.1 : -0.1;
    x(k) += h;
    j.col(k) = (evaluate2(c, s, x, ms_y_m).f - at.f) / h;
  }
  return j;
}

// Damped Gauss-Newton steps on the Monte Carlo log errors (common random numbers) from `start`,
// the thresholds kept in [0, scan_max]; stops when both errors are within twice their Monte
// Carlo errors or no step lowers |f|. Returns the best candidate.
Eval2 two_target_search(const SubjectContext& c, Phase2Subject& s, const Eigen::Vector2d& start,
                        double ms_y_m) {
  Eval2 cur = evaluate2(c, s, start, ms_y_m);
  for (std::size_t k = 0; k < c.opt.newton_steps && !cur.within_noise(); ++k) {
    if (!cur.f.allFinite()) break;
    const Eigen::Matrix2d j = search_jacobian(c, s, cur, ms_y_m);
    const Eigen::Vector2d step = bounded_step(j, cur.f, cur.x, c.opt.scan_max);
    if (!step.allFinite()) break;
    bool improved = false;
    for (double t : {1.0, 0.5, 0.25}) {
      const Eigen::Vector2d x = clamp_thresholds(cur.x + t * step, c.opt);
      if ((x - cur.x).lpNorm<Eigen::Infinity>() < 1e-6) break;
      const Eval2 e = evaluate2(c, s, x, ms_y_m);
      if (e.norm() < cur.norm()) {
        cur = e;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  return cur;
}

// One threshold search at drift ms_y_m: sets the thresholds of s (r_y, r_psi, matched, search).
void search_thresholds(const SubjectContext& c, Phase2Subject& s, double ms_y_m) {
  s.scan.clear();
  if (c.opt.rule == ThresholdRule::two_targets) {
    const Eigen::Vector2d start =
        s.drift_iterations > 0 ? Eigen::Vector2d(s.r_y, s.r_psi) : closure_start(c, s, ms_y_m);
    const Eval2 best = two_target_search(c, s, start, ms_y_m);
    s.r_y = best.x(0);
    s.r_psi = best.x(1);
    s.matched = best.within_noise();
    s.search = best.m;
  } else {
    auto evaluate = [&](double r_y) {
      const engine::Driver d =
          threshold_driver(c.phase1, s, c.subject.ms_high, r_y, c.psi_per_y * r_y, ms_y_m);
      const McMeans m = c.monte_carlo(d, c.opt.search, kVariantSearch);
      const double ms_low = low_pass_measure(m, c.opt.reading);
      s.scan.push_back({r_y, ms_low});
      const double f = m.diverged == 0 ? std::log(ms_low / s.target_ms_delta_l)
                                       : std::numeric_limits<double>::infinity();
      return Eval{r_y, f, m};
    };
    bool bracketed = false;
    const Eval best = threshold_search(evaluate, c.opt, bracketed);
    s.matched = bracketed;
    s.r_y = best.r;
    s.r_psi = c.psi_per_y * best.r;
    s.search = best.m;
  }
  ++s.drift_iterations;
}

// The thresholds and drift of s as its driver, and the search's records.
void set_driver(const SubjectContext& c, Phase2Subject& s, double ms_y_m) {
  s.driver = threshold_driver(c.phase1, s, c.subject.ms_high, s.r_y, s.r_psi, ms_y_m);
  s.h_y = engine::threshold_gain_factor(s.r_y);
  s.h_psi = engine::threshold_gain_factor(s.r_psi);
  s.search_ms_delta_l = low_pass_measure(s.search, c.opt.reading);
  s.min_ms_delta_l = std::numeric_limits<double>::infinity();
  for (const auto& v : s.scan)
    if (std::isfinite(v[1])) s.min_ms_delta_l = std::min(s.min_ms_delta_l, v[1]);
}

bool lat_within_noise(const McMeans& m, double target) {
  return m.diverged == 0 && std::abs(m.ms_lat - target) <= 2 * m.se_lat;
}

// Eq. 30 iterated with the search: search at the current drift, run the model (final
// replicates), MS(y_m) += MS_subject(y) - MS_model(y), until MS y is the subject's within twice
// its Monte Carlo error (or the drift is clipped at 0 twice running, or the iterations end).
void fixed_point(const SubjectContext& c, Phase2Subject& s) {
  double ms_y_m = 0.0;
  for (std::size_t it = 0; it < c.opt.drift_iterations; ++it) {
    search_thresholds(c, s, ms_y_m);
    set_driver(c, s, ms_y_m);
    s.final = c.monte_carlo(s.driver, c.opt.final, kVariantFinal);
    if (it == 0) s.ms_lat_without_drift = s.final.ms_lat;
    s.drift_converged = lat_within_noise(s.final, c.subject.ms_lat);
    if (s.drift_converged || s.final.diverged > 0) break;
    const double next = std::max(0.0, ms_y_m + c.subject.ms_lat - s.final.ms_lat);
    if (next == 0.0 && ms_y_m == 0.0) break;
    ms_y_m = next;
  }
  s.y_m_clipped = !(s.driver.ms_y_m > 0);
}

// Eq. 30: MS(y_m) = MS_subject(y) - MS_model(y), from the final replicates without drift; then
// the final Monte Carlo run of s.driver with that drift.
void add_drift(const SubjectContext& c, Phase2Subject& s) {
  const McMeans no_drift = c.monte_carlo(s.driver, c.opt.final, kVariantFinal);
  s.ms_lat_without_drift = no_drift.ms_lat;
  const double ms_y_m = c.subject.ms_lat - no_drift.ms_lat;
  s.y_m_clipped = !(ms_y_m > 0);
  s.driver.ms_y_m = s.y_m_clipped ? 0.0 : ms_y_m;
  s.final = s.y_m_clipped ? no_drift : c.monte_carlo(s.driver, c.opt.final, kVariantFinal);
  s.drift_converged = lat_within_noise(s.final, c.subject.ms_lat);
}

// Subject i from its Phase-1 driver p: sigma_y and sigma_psi of the Phase-1 loop, the threshold
// search and the drift.
Phase2Subject fit_subject(const ThesisData& data, const engine::Driver& p, std::size_t i,
                          const engine::Vehicle& vehicle, const engine::Environment& env,
                          const Phase2Options& opt, const detail::McFunction& mc) {
  Phase2Subject s;
  const engine::StationaryMoments m1 =
      engine::ClosedLoop(vehicle, p, env, opt.search.sim).stationary_continuous();
  s.sigma_y = std::sqrt(m1.ms_lat);
  s.sigma_psi = std::sqrt(m1.ms_yaw);
  s.target_ms_delta_l = data.table1[i].ms_low;
  s.target_ms_yaw = data.table1[i].ms_yaw;
  // R_psi as a function of the search variable R_y (the ratio rules).
  double psi_per_y = 1.0;
  if (opt.rule == ThresholdRule::thesis_ratio && data.table4[i].y0 > 0)
    psi_per_y = (data.table4[i].psi0 / s.sigma_psi) / (data.table4[i].y0 / s.sigma_y);
  const SubjectContext c{vehicle, env, opt, p, data.table1[i], psi_per_y, i, mc};
  if (opt.drift == DriftMode::fixed_point) {
    fixed_point(c, s);
    return s;
  }
  search_thresholds(c, s, 0.0);
  set_driver(c, s, 0.0);
  add_drift(c, s);
  return s;
}

}  // namespace

std::array<ColumnMatch, 4> model_match(const McMeans& m, const MeanSquareRow& subject,
                                       LowPassReading reading) {
  const std::array<std::array<double, 3>, 4> v = {
      {{m.ms_steer, m.se_steer, subject.ms_steer},
       {low_pass_measure(m, reading), low_pass_se(m, reading), subject.ms_low},
       {m.ms_lat, m.se_lat, subject.ms_lat},
       {m.ms_yaw, m.se_yaw, subject.ms_yaw}}};
  std::array<ColumnMatch, 4> out{};
  for (std::size_t k = 0; k < 4; ++k) out[k] = {std::log(v[k][0] / v[k][2]), 2 * v[k][1] / v[k][0]};
  return out;
}

std::array<ColumnMatch, 4> phase2_match(const Phase2Subject& s, const MeanSquareRow& subject,
                                        LowPassReading reading) {
  std::array<ColumnMatch, 4> out = model_match(s.final, subject, reading);
  // The columns two_targets searches (the low-pass steering and the yaw; the ratio rules search
  // the first alone, so the yaw's tolerance is then a little wide): the search's error of its
  // root and the final run's, combined.
  const std::array<ColumnMatch, 4> search = model_match(s.search, subject, reading);
  for (std::size_t k : {std::size_t{1}, std::size_t{3}})
    out[k].tolerance = std::hypot(out[k].tolerance, search[k].tolerance);
  return out;
}

std::vector<Phase2Subject> fit_phase2(const ThesisData& data, const std::vector<Gains>& gains,
                                      const CalibrationParams& params, const Phase2Options& opt) {
  if (!(opt.scan_step > 0 && opt.scan_max >= opt.scan_step))
    throw std::invalid_argument("fit_phase2: scan_step = " + support::shortest(opt.scan_step) +
                                ", scan_max = " + support::shortest(opt.scan_max) +
                                " violate 0 < scan_step <= scan_max");
  const engine::Vehicle vehicle = thesis_vehicle(params);
  const engine::Environment env = thesis_environment(params);
  const std::vector<engine::Driver> phase1 = phase1_drivers(data, gains);
  std::vector<Phase2Subject> out(phase1.size());
  if (!opt.lockstep) {
    const detail::McFunction alone = [&](const McOptions& o, const McRequest& q) {
      return monte_carlo(vehicle, q.driver, env, o, q.variant, q.subject);
    };
    for (std::size_t i = 0; i < phase1.size(); ++i)
      out[i] = fit_subject(data, phase1[i], i, vehicle, env, opt, alone);
    return out;
  }
  std::vector<std::function<void(const detail::McFunction&)>> subjects;
  for (std::size_t i = 0; i < phase1.size(); ++i)
    subjects.emplace_back([&, i](const detail::McFunction& mc) {
      out[i] = fit_subject(data, phase1[i], i, vehicle, env, opt, mc);
    });
  detail::run_in_lockstep(vehicle, env, subjects);
  return out;
}

}  // namespace drivepop::analysis::thesis
