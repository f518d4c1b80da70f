// Phase 2 of the thesis, automated: per subject, thresholds y0 and psi0 (with k_y and k_psi
// raised by H(R), eq. 26) such that the gated model's MS delta_L matches the subject's low-pass
// MS (Table 1), by Monte Carlo with common random numbers along one search variable; then MS
// y_m from eq. 30 and a final Monte Carlo run of the fitted model.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "drivepop/analysis/thesis/thesis.hpp"
#include "drivepop/engine/gain_compensation.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis::thesis {

const char* to_string(ThresholdRule r) {
  switch (r) {
    case ThresholdRule::equal_ratio:
      return "equal_ratio";
    case ThresholdRule::thesis_ratio:
      return "thesis_ratio";
  }
  return "?";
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

// The Phase-1 driver p with thresholds y0 = R_y sigma_y and psi0 = R_psi sigma_psi (R_psi =
// psi_per_y R_y), its gains raised by H(R), Table 1's high-pass MS and no drift.
engine::Driver candidate_driver(const engine::Driver& p, const Phase2Subject& s, double psi_per_y,
                                double ms_high, double r_y) {
  engine::Driver d = p;
  const double r_psi = psi_per_y * r_y;
  d.k_y *= engine::threshold_gain_factor(r_y);
  d.k_psi *= engine::threshold_gain_factor(r_psi);
  d.y0 = r_y * s.sigma_y;
  d.psi0 = r_psi * s.sigma_psi;
  d.ms_delta_h = ms_high;
  d.ms_y_m = 0.0;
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

// Eq. 30: MS(y_m) = MS_subject(y) - MS_model(y), from the final replicates without drift; then
// the final Monte Carlo run of s.driver with that drift.
void add_drift(const engine::Vehicle& vehicle, const engine::Environment& env,
               const Phase2Options& opt, double subject_ms_lat, std::size_t i, Phase2Subject& s) {
  const McMeans no_drift = monte_carlo(vehicle, s.driver, env, opt.final, kVariantFinal, i);
  s.ms_lat_without_drift = no_drift.ms_lat;
  const double ms_y_m = subject_ms_lat - no_drift.ms_lat;
  s.y_m_clipped = !(ms_y_m > 0);
  s.driver.ms_y_m = s.y_m_clipped ? 0.0 : ms_y_m;
  s.final =
      s.y_m_clipped ? no_drift : monte_carlo(vehicle, s.driver, env, opt.final, kVariantFinal, i);
}

// Subject i from its Phase-1 driver p: sigma_y and sigma_psi of the Phase-1 loop, the threshold
// search, then the drift.
Phase2Subject fit_subject(const ThesisData& data, const engine::Driver& p, std::size_t i,
                          const engine::Vehicle& vehicle, const engine::Environment& env,
                          const Phase2Options& opt) {
  Phase2Subject s;
  const engine::StationaryMoments m1 =
      engine::ClosedLoop(vehicle, p, env, opt.search.sim).stationary_continuous();
  s.sigma_y = std::sqrt(m1.ms_lat);
  s.sigma_psi = std::sqrt(m1.ms_yaw);
  s.target_ms_delta_l = data.table1[i].ms_low;
  // R_psi as a function of the search variable R_y.
  double psi_per_y = 1.0;
  if (opt.rule == ThresholdRule::thesis_ratio && data.table4[i].y0 > 0)
    psi_per_y = (data.table4[i].psi0 / s.sigma_psi) / (data.table4[i].y0 / s.sigma_y);
  const double ms_high = data.table1[i].ms_high;
  auto evaluate = [&](double r_y) {
    const McMeans m = monte_carlo(vehicle, candidate_driver(p, s, psi_per_y, ms_high, r_y), env,
                                  opt.search, kVariantSearch, i);
    const double ms_low = low_pass_measure(m, opt.reading);
    s.scan.push_back({r_y, ms_low});
    const double f = m.diverged == 0 ? std::log(ms_low / s.target_ms_delta_l)
                                     : std::numeric_limits<double>::infinity();
    return Eval{r_y, f, m};
  };
  bool bracketed = false;
  const Eval best = threshold_search(evaluate, opt, bracketed);
  s.matched = bracketed;
  s.driver = candidate_driver(p, s, psi_per_y, ms_high, best.r);
  s.r_y = best.r;
  s.r_psi = psi_per_y * best.r;
  s.h_y = engine::threshold_gain_factor(s.r_y);
  s.h_psi = engine::threshold_gain_factor(s.r_psi);
  s.search_ms_delta_l = low_pass_measure(best.m, opt.reading);
  s.min_ms_delta_l = std::numeric_limits<double>::infinity();
  for (const auto& c : s.scan)
    if (std::isfinite(c[1])) s.min_ms_delta_l = std::min(s.min_ms_delta_l, c[1]);
  add_drift(vehicle, env, opt, data.table1[i].ms_lat, i, s);
  return s;
}

}  // namespace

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
  for (std::size_t i = 0; i < phase1.size(); ++i)
    out[i] = fit_subject(data, phase1[i], i, vehicle, env, opt);
  return out;
}

}  // namespace drivepop::analysis::thesis
