// The thesis pipeline: data, gain estimation (eqs. 12-13), the calibrated vehicle and gust,
// Monte Carlo means, Table 6's statistics (eqs. 31-32 and paired t-tests) and reproduce().
#include "drivepop/analysis/thesis/thesis.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/tables.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis::thesis {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

population::Table load_table(std::string_view stem, std::string_view id_column) {
  population::Table t = population::embedded_table(stem);
  const std::vector<double> ids = t.values(id_column);
  if (ids.size() != kSubjects)
    throw std::invalid_argument(t.source + ": expected " + std::to_string(kSubjects) +
                                " rows, found " + std::to_string(ids.size()));
  for (std::size_t i = 0; i < kSubjects; ++i)
    if (ids[i] != static_cast<double>(i + 1))
      throw std::invalid_argument(t.source + ":" + std::to_string(t.lines[i]) + ": " +
                                  std::string(id_column) + " = " + std::to_string(ids[i]) +
                                  " violates subjects 1..10 in order");
  return t;
}

std::vector<MeanSquareRow> mean_square_rows(const population::Table& t, std::string_view low,
                                            bool has_high) {
  std::vector<MeanSquareRow> rows(kSubjects);
  const auto steer = t.values("ms_steer_total"), lo = t.values(low), lat = t.values("ms_lat"),
             yaw = t.values("ms_yaw");
  const auto hi = has_high ? t.values("ms_steer_highpass") : std::vector<double>(kSubjects, kNaN);
  for (std::size_t i = 0; i < kSubjects; ++i) rows[i] = {steer[i], lo[i], hi[i], lat[i], yaw[i]};
  return rows;
}

// Table 6 has a text column: parsed here ("measure,b,r", rows rms_steer, rms_lat, rms_yaw).
void load_table6(ThesisData& d) {
  const std::string_view stem = "carson1975_table6_regression";
  std::istringstream in{std::string(population::embedded_table_text(stem))};
  std::string line;
  const std::array<std::string, 3> names = {"rms_steer", "rms_lat", "rms_yaw"};
  std::array<bool, 3> seen{};
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      if (line.rfind("measure,b,r", 0) != 0)
        throw std::invalid_argument(std::string(stem) + ": header '" + line +
                                    "' violates 'measure,b,r'");
      header = true;
      continue;
    }
    const auto c1 = line.find(','), c2 = line.find(',', c1 + 1);
    if (c1 == std::string::npos || c2 == std::string::npos)
      throw std::invalid_argument(std::string(stem) + ": malformed row '" + line + "'");
    const std::string name = line.substr(0, c1);
    for (std::size_t k = 0; k < 3; ++k)
      if (name == names[k]) {
        d.table6_b[k] = std::stod(line.substr(c1 + 1, c2 - c1 - 1));
        d.table6_r[k] = std::stod(line.substr(c2 + 1));
        seen[k] = true;
      }
  }
  for (std::size_t k = 0; k < 3; ++k)
    if (!seen[k]) throw std::invalid_argument(std::string(stem) + ": no row " + names[k]);
}

}  // namespace

ThesisData load_thesis_data() {
  ThesisData d;
  d.table1 = mean_square_rows(load_table("carson1975_table1_subjects", "subject"),
                              "ms_steer_lowpass", true);
  const population::Table t2 = load_table("carson1975_table2_gains", "subject");
  const auto ky = t2.values("k_y"), kpsi = t2.values("k_psi");
  for (std::size_t i = 0; i < kSubjects; ++i) d.table2.push_back({ky[i], kpsi[i]});
  d.table3 = mean_square_rows(load_table("carson1975_table3_phase1_models", "model"),
                              "ms_steer_lowpass", true);
  load_table("carson1975_table4_phase2_parameters", "model");  // checks the model numbers
  d.table4 = population::carson1975_phase2_drivers();
  d.table5 = mean_square_rows(load_table("carson1975_table5_phase2_models", "model"),
                              "ms_steer_lowpass", false);
  load_table6(d);
  return d;
}

Gains estimate_gains(const MeanSquareRow& s) {
  if (!(s.ms_low > 0 && s.ms_lat > 0 && s.ms_yaw > 0))
    throw std::invalid_argument(
        "estimate_gains: mean squares (low-pass " + support::digits(s.ms_low, 6) + ", lat " +
        support::digits(s.ms_lat, 6) + ", yaw " + support::digits(s.ms_yaw, 6) + ") violate > 0");
  return {std::sqrt(s.ms_low / s.ms_lat), std::sqrt(s.ms_low / s.ms_yaw)};
}

std::vector<Gains> estimate_gains(const std::vector<MeanSquareRow>& subjects) {
  std::vector<Gains> g;
  g.reserve(subjects.size());
  for (const auto& s : subjects) g.push_back(estimate_gains(s));
  return g;
}

engine::Vehicle thesis_vehicle(const CalibrationParams& p) {
  engine::CarsonParams c;
  c.gain_scale = p.gain_scale;
  return engine::Vehicle::carson(c);
}

CalibrationParams engine_default_params() {
  const engine::GustSpec g;
  return {engine::CarsonParams{}.gain_scale, g.ms, g.corner_rad_per_s, g.spectrum, g.entry};
}

CalibrationParams table3_fit_params() {
  return {9.0e-4, 2.59, 30.0, engine::GustSpectrum::kFirstOrder, engine::GustEntry::kSteering};
}

engine::Environment thesis_environment(const CalibrationParams& p) {
  engine::Environment env;
  env.gust.kind = engine::GustKind::kNoise;
  env.gust.ms = p.gust_ms;
  env.gust.spectrum = p.gust_spectrum;
  env.gust.entry = p.gust_entry;
  env.gust.corner_rad_per_s = p.gust_corner_rad_per_s;
  return env;
}

std::vector<engine::Driver> phase1_drivers(const ThesisData& data,
                                           const std::vector<Gains>& gains) {
  if (gains.size() != data.table3.size())
    throw std::invalid_argument("phase1_drivers: " + std::to_string(gains.size()) + " gains for " +
                                std::to_string(data.table3.size()) + " models");
  std::vector<engine::Driver> d(gains.size());
  for (std::size_t i = 0; i < gains.size(); ++i) {
    d[i].k_y = gains[i].k_y;
    d[i].k_psi = gains[i].k_psi;
    d[i].y0 = d[i].psi0 = 0.0;
    d[i].tau = 0.5;
    d[i].ms_delta_h = data.table3[i].ms_high;
    d[i].ms_y_m = 0.0;
  }
  return d;
}

namespace {

void check_replicates(const McOptions& opt) {
  if (opt.replicates < 2)
    throw std::invalid_argument("monte_carlo: replicates = " + std::to_string(opt.replicates) +
                                " violates replicates >= 2");
}

// The means and standard errors of one driver's replicates (diverged runs counted, left out).
McMeans means_of(std::span<const engine::RunMeasures> out) {
  McMeans m;
  m.runs = out.size();
  std::array<double, 5> sum{}, sum2{};
  std::size_t n = 0;
  for (const auto& r : out) {
    if (r.diverged) {
      ++m.diverged;
      continue;
    }
    const std::array<double, 5> v = {r.ms_steer, r.ms_steer_lp, r.ms_delta_l, r.ms_lat, r.ms_yaw};
    for (std::size_t k = 0; k < 5; ++k) {
      sum[k] += v[k];
      sum2[k] += v[k] * v[k];
    }
    ++n;
  }
  std::array<double, 5> mean{}, se{};
  for (std::size_t k = 0; k < 5; ++k) {
    if (n == 0) {
      mean[k] = se[k] = kNaN;
      continue;
    }
    const double nn = static_cast<double>(n);
    mean[k] = sum[k] / nn;
    se[k] =
        n > 1 ? std::sqrt(std::max(0.0, (sum2[k] - nn * mean[k] * mean[k]) / (nn - 1)) / nn) : kNaN;
  }
  m.ms_steer = mean[0];
  m.ms_steer_lp = mean[1];
  m.ms_delta_l = mean[2];
  m.ms_lat = mean[3];
  m.ms_yaw = mean[4];
  m.se_steer = se[0];
  m.se_steer_lp = se[1];
  m.se_delta_l = se[2];
  m.se_lat = se[3];
  m.se_yaw = se[4];
  return m;
}

}  // namespace

std::vector<McMeans> monte_carlo(const engine::Vehicle& vehicle, const engine::Environment& env,
                                 const McOptions& opt, std::span<const McRequest> requests) {
  check_replicates(opt);
  const std::size_t nr = opt.replicates;
  std::vector<engine::RunKey> keys;
  std::vector<engine::Driver> drivers;
  keys.reserve(requests.size() * nr);
  drivers.reserve(requests.size() * nr);
  for (const McRequest& q : requests)
    for (std::size_t r = 0; r < nr; ++r) {
      keys.push_back({opt.seed, q.variant, q.subject, r});
      drivers.push_back(q.driver);
    }
  std::vector<engine::RunMeasures> out(keys.size());
  if (!keys.empty()) engine::default_kernel().run({vehicle, env, opt.sim, drivers, keys}, out);
  std::vector<McMeans> means;
  means.reserve(requests.size());
  for (std::size_t i = 0; i < requests.size(); ++i)
    means.push_back(means_of(std::span<const engine::RunMeasures>(out).subspan(i * nr, nr)));
  return means;
}

McMeans monte_carlo(const engine::Vehicle& vehicle, const engine::Driver& driver,
                    const engine::Environment& env, const McOptions& opt, std::uint64_t variant,
                    std::uint64_t subject) {
  const McRequest q{driver, variant, subject};
  return monte_carlo(vehicle, env, opt, std::span<const McRequest>(&q, 1)).front();
}

Comparison compare_rms(const std::vector<double>& model_ms, const std::vector<double>& subject_ms) {
  const std::size_t n = model_ms.size();
  if (n < 3 || subject_ms.size() != n)
    throw std::invalid_argument("compare_rms: " + std::to_string(n) + " model and " +
                                std::to_string(subject_ms.size()) +
                                " subject values violate equal sizes >= 3");
  std::vector<double> x(n), y(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(model_ms[i] >= 0 && subject_ms[i] >= 0))
      throw std::invalid_argument("compare_rms: mean square " + std::to_string(i) +
                                  " violates finite and >= 0");
    x[i] = std::sqrt(model_ms[i]);
    y[i] = std::sqrt(subject_ms[i]);
  }
  const double nn = static_cast<double>(n);
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += x[i] / nn;
    my += y[i] / nn;
  }
  double sxx = 0, syy = 0, sxy = 0, md = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
    sxy += (x[i] - mx) * (y[i] - my);
    md += (x[i] - y[i]) / nn;
  }
  double sdd = 0;
  for (std::size_t i = 0; i < n; ++i) sdd += (x[i] - y[i] - md) * (x[i] - y[i] - md);
  sdd = std::sqrt(sdd / (nn - 1));
  Comparison c;
  c.b = sxy / sxx;
  c.b_reverse = sxy / syy;
  c.r = sxy / std::sqrt(sxx * syy);
  const boost::math::students_t paired(nn - 1), slope(nn - 2);
  if (sdd > 0) {
    c.t = md / (sdd / std::sqrt(nn));
    c.p = 2 * boost::math::cdf(boost::math::complement(paired, std::abs(c.t)));
  } else {
    c.t = md == 0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), md);
    c.p = md == 0 ? 1.0 : 0.0;
  }
  if (std::abs(c.r) < 1) {
    c.t_slope = c.r * std::sqrt(nn - 2) / std::sqrt(1 - c.r * c.r);
    c.p_slope = 2 * boost::math::cdf(boost::math::complement(slope, std::abs(c.t_slope)));
  } else {
    c.t_slope = std::copysign(std::numeric_limits<double>::infinity(), c.r);
    c.p_slope = 0.0;
  }
  return c;
}

Table6 table6(const std::vector<MeanSquareRow>& subjects, const std::vector<double>& model_steer,
              const std::vector<double>& model_lat, const std::vector<double>& model_yaw) {
  std::vector<double> s_steer, s_lat, s_yaw;
  for (const auto& s : subjects) {
    s_steer.push_back(s.ms_steer);
    s_lat.push_back(s.ms_lat);
    s_yaw.push_back(s.ms_yaw);
  }
  return {{compare_rms(model_steer, s_steer), compare_rms(model_lat, s_lat),
           compare_rms(model_yaw, s_yaw)}};
}

const char* to_string(ReproduceEnvironment e) {
  return e == ReproduceEnvironment::table3_fit ? "table3" : "default";
}

ReproduceEnvironment parse_reproduce_environment(const std::string& s) {
  if (s == "default") return ReproduceEnvironment::engine_default;
  if (s == "table3") return ReproduceEnvironment::table3_fit;
  throw std::invalid_argument("environment = \"" + s +
                              "\" violates one of \"default\", \"table3\"");
}

Reproduction reproduce(ReproduceOptions opt) {
  using clock = std::chrono::steady_clock;
  const auto seconds = [](clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  opt.phase1_mc.seed = opt.phase2.search.seed = opt.phase2.final.seed = opt.seed;
  const bool table3 = opt.environment == ReproduceEnvironment::table3_fit;
  opt.phase2.reading = table3 ? LowPassReading::delta_l : LowPassReading::steer_lp;
  Reproduction r;
  r.options = opt;
  const auto t0 = clock::now();
  r.data = load_thesis_data();
  r.gains = estimate_gains(r.data.table1);
  // The models are run with the thesis's printed gains (Table 2), as the thesis did.
  r.calibration = calibrate(r.data, r.data.table2, opt.calibration);
  const auto t1 = clock::now();

  r.environment = table3 ? r.calibration.params : engine_default_params();
  const CalibrationParams& p = r.environment;
  const engine::Vehicle vehicle = thesis_vehicle(p);
  const engine::Environment env = thesis_environment(p);
  const std::vector<engine::Driver> drivers = phase1_drivers(r.data, r.data.table2);
  // Phase 1's models (variant 1) and Table 4's (variant 4), every run in one batch.
  std::vector<McRequest> requests;
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    const engine::ClosedLoop loop(vehicle, drivers[i], env, opt.phase1_mc.sim);
    r.phase1.push_back(loop.stationary_continuous());
    r.phase1_discrete.push_back(loop.stationary_discrete());
    requests.push_back({drivers[i], 1, i});
    requests.push_back({r.data.table4[i], 4, i});
  }
  const std::vector<McMeans> mc = monte_carlo(vehicle, env, opt.phase1_mc, requests);
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    r.phase1_mc.push_back(mc[2 * i]);
    r.table4_models.push_back(mc[2 * i + 1]);
  }
  const auto t2 = clock::now();

  r.phase2 = fit_phase2(r.data, r.data.table2, p, opt.phase2);
  const auto t3 = clock::now();

  std::vector<double> t5_steer, t5_lat, t5_yaw, p2_steer, p2_lat, p2_yaw;
  for (std::size_t i = 0; i < kSubjects; ++i) {
    t5_steer.push_back(r.data.table5[i].ms_steer);
    t5_lat.push_back(r.data.table5[i].ms_lat);
    t5_yaw.push_back(r.data.table5[i].ms_yaw);
    p2_steer.push_back(r.phase2[i].final.ms_steer);
    p2_lat.push_back(r.phase2[i].final.ms_lat);
    p2_yaw.push_back(r.phase2[i].final.ms_yaw);
  }
  r.table6_thesis = table6(r.data.table1, t5_steer, t5_lat, t5_yaw);
  r.table6_drivepop = table6(r.data.table1, p2_steer, p2_lat, p2_yaw);
  r.seconds = {seconds(t0, t1), seconds(t1, t2), seconds(t2, t3), seconds(t0, clock::now())};
  return r;
}

}  // namespace drivepop::analysis::thesis
