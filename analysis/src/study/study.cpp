#include "drivepop/analysis/study/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/Dense>

#include "drivepop/analysis/study/adaptation.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/population/tables.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis::study {
namespace {

std::string num(double v) {
  return support::digits(v, 6);
}

// Which gust kind an axis of the gust section acts in ("" for any).
std::string_view gust_kind_of(Param p) {
  if (p.section() != "gust") return "";
  const std::string_view name = p.name();
  if (name.starts_with("ms_") || name == "corner_rad_per_s" || name == "damping") return "noise";
  if (name.starts_with("step_")) return "step";
  if (name.starts_with("sine_")) return "sine";
  return "";
}

std::string axis_where(const SweepAxis& a) {
  return "sweep.axis '" + std::string(a.key()) + "' violates: ";
}

// A factorial axis lists each value once: a repeated value would make variants that are not a
// grid.
void check_axis_distinct(const SweepAxis& a, const std::string& where) {
  const auto repeated = [](const auto& v, std::size_t i) {
    const auto end = v.begin() + static_cast<std::ptrdiff_t>(i);
    return std::find(v.begin(), end, v[i]) != end;
  };
  for (std::size_t i = 1; i < a.size(); ++i)
    if (a.course_kind ? repeated(a.kinds, i) : repeated(a.values, i))
      throw KeyViolation(a.key(), where + "value " +
                                      (a.course_kind ? "\"" + a.text(i) + "\"" : a.text(i)) +
                                      " is repeated (a factorial axis lists each "
                                      "value once; start = stop needs count = 1)");
}

// Where an axis acts: a vehicle key of the configured model, a gust key of its kind.
void check_axis_acts(const Config& base, const SweepAxis& a, const std::string& where) {
  if (a.course_kind) return;  // a list of courses acts in any configuration
  const std::vector<std::string> vkeys = vehicle_keys(base.vehicle.model);
  if (a.parameter.section() == "vehicle" && !key_is_active(base, a.parameter.key())) {
    std::string keys;
    for (const auto& k : vkeys) keys += (keys.empty() ? "" : ", ") + k;
    throw KeyViolation(a.parameter.key(), where + "not a parameter of vehicle.model = \"" +
                                              std::string(to_string(base.vehicle.model)) +
                                              "\" (its keys: " + keys + ")");
  }
  const std::string_view kind = gust_kind_of(a.parameter);
  if (!kind.empty() && kind != engine::to_string(base.environment.gust.kind))
    throw KeyViolation(a.parameter.key(), where + "acts only with gust.kind = \"" +
                                              std::string(kind) + "\" (the configuration has \"" +
                                              engine::to_string(base.environment.gust.kind) +
                                              "\")");
  if ((a.parameter.section() == "gust" || a.parameter.section() == "course") &&
      !key_is_active(base, a.parameter))
    throw KeyViolation(a.parameter.key(), where + inactive_rule(base, a.parameter));
}

// Variant i's index into each axis's values: i (zip) or its digits, last axis fastest.
std::vector<std::size_t> variant_indices(const Config& base, std::size_t i) {
  const auto& axes = base.sweep_axes;
  std::vector<std::size_t> at(axes.size());
  std::size_t rest = i;
  for (std::size_t k = axes.size(); k-- > 0;) {
    if (base.sweep_combine == SweepCombine::kZip) {
      at[k] = i;
    } else {
      at[k] = rest % axes[k].size();
      rest /= axes[k].size();
    }
  }
  return at;
}

Variant make_variant(const Config& base, std::size_t i) {
  const auto& axes = base.sweep_axes;
  const std::vector<std::size_t> at = variant_indices(base, i);
  std::vector<Delta> deltas;
  std::string label, desc;
  for (std::size_t k = 0; k < axes.size(); ++k) {
    const SweepAxis& a = axes[k];
    if (a.course_kind)
      deltas.push_back({Param{}, 0.0, a.kinds[at[k]]});
    else
      deltas.push_back({a.parameter, a.values[at[k]]});
    const std::string key(a.key()), text = a.text(at[k]);
    label += (k ? " " : "") + key + "=" + text;
    desc += (k ? ", " : "") + key + " = " + (a.course_kind ? "\"" + text + "\"" : text);
  }
  if (axes.empty()) label = "base";
  const Config config = apply_deltas(base, deltas);
  try {
    validate(config);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("sweep variant " + std::to_string(i) + " (" + desc +
                                "): " + e.what());
  }
  // The variant's course is built here, once (validate built one to check it).
  return Variant{std::move(deltas), std::move(label), make_vehicle(config.vehicle),
                 make_environment(config), config.simulation};
}

}  // namespace

void Delta::set(Config& c) const {
  if (kind)
    c.course.kind = *kind;
  else
    param.set(c, value);
}

Config apply_deltas(const Config& base, const std::vector<Delta>& deltas) {
  Config c = base;
  for (const Delta& d : deltas) d.set(c);
  return c;
}

Config apply(const Config& base, const Variant& v) {
  return apply_deltas(base, v.deltas);
}

namespace {

// validate_sweep's checks after validate(base).
void check_sweep(const Config& base) {
  (void)parse_adaptation(base.population.adaptation);
  std::set<std::size_t> seen;
  bool kind_seen = false;
  for (const auto& a : base.sweep_axes) {
    if (!a.parameter && !a.course_kind)
      throw std::invalid_argument("sweep.axis violates: each axis needs 'parameter'");
    const std::string where = axis_where(a);
    const auto fail = [&](const std::string& rule) { throw KeyViolation(a.key(), where + rule); };
    if (a.course_kind ? std::exchange(kind_seen, true) : !seen.insert(a.parameter.index()).second)
      fail("the key is swept by two axes");
    if (a.size() == 0) fail("no values");
    for (double v : a.values)
      if (!std::isfinite(v)) fail("value " + num(v) + " is not finite");
    check_axis_acts(base, a, where);
  }
  if (base.sweep_combine != SweepCombine::kZip)
    for (const auto& a : base.sweep_axes) check_axis_distinct(a, axis_where(a));
}

}  // namespace

void validate_sweep(const Config& base) {
  validate(base);  // includes sweep.combine and the zipped axes' lengths
  check_sweep(base);
}

std::size_t variant_count(const Config& base) {
  const auto& axes = base.sweep_axes;
  if (axes.empty()) return 1;
  if (base.sweep_combine == SweepCombine::kZip) return axes.front().size();
  std::size_t count = 1;
  std::string product;
  for (const auto& a : axes) {
    const std::size_t n = a.size();
    product += (product.empty() ? "" : " x ") + std::to_string(n);
    if (n != 0 && count > std::numeric_limits<std::size_t>::max() / n)
      throw KeyViolation(
          a.key(), "sweep.axis '" + std::string(a.key()) +
                       "' violates the size pre-flight: the factorial of the axes (" + product +
                       " ...) has more than 2^64 variants");
    count *= n;
  }
  return count;
}

namespace {
std::vector<Variant> expand_checked(const Config& base) {
  const std::size_t count = variant_count(base);
  std::vector<Variant> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) out.push_back(make_variant(base, i));
  return out;
}
}  // namespace

std::vector<Variant> expand_variants(const Config& base) {
  validate_sweep(base);
  return expand_checked(base);
}

Variants variants_table(const Config& base, const std::vector<Variant>& variants) {
  Variants t;
  for (std::size_t k = 0; k < base.sweep_axes.size(); ++k) {
    const SweepAxis& a = base.sweep_axes[k];
    if (a.course_kind) {  // a string scale: each variant's kind by name
      VariantParameter p{std::string(a.key()), {}, ""};
      for (const auto& v : variants) p.names.emplace_back(to_string(*v.deltas[k].kind));
      t.parameters.push_back(std::move(p));
      continue;
    }
    VariantParameter p{std::string(a.key()), {}, std::string(a.parameter.units())};
    for (const auto& v : variants) p.values.push_back(v.deltas[k].value);
    t.parameters.push_back(std::move(p));
  }
  for (const auto& v : variants) t.labels.push_back(v.label);
  return t;
}

std::vector<ParameterRow> base_parameters(const Config& cfg) {
  std::vector<Param> swept;
  for (const auto& a : cfg.sweep_axes)
    if (!a.course_kind) swept.push_back(a.parameter);
  std::vector<ParameterRow> rows;
  for (const Param p : params()) {
    if (std::find(swept.begin(), swept.end(), p) != swept.end()) continue;
    if (p.section() == "vehicle" && !key_is_active(cfg, p.key()))
      continue;  // a parameter of another vehicle model
    if (p.section() == "course" && !key_is_active(cfg, p.key()))
      continue;  // a parameter of another course kind (every one for the straight road)
    if (p.key().starts_with("gust.ms_") && p.key() != gust_ms_key(cfg.environment.gust.entry))
      continue;  // the gust's mean square under another entry's unit
    rows.push_back({std::string(p.key()), p.get(cfg), std::string(p.units())});
  }
  rows.push_back({"simulation.replicates", cfg.replicates, "1"});
  return rows;
}

namespace {
// Whether every variant of cfg drives the same course: no axis sets a key it is built from.
bool course_is_shared(const Config& cfg) {
  return std::none_of(cfg.sweep_axes.begin(), cfg.sweep_axes.end(), [&](const SweepAxis& a) {
    return a.key().starts_with("course.") || (study_has_course_kind(cfg, CourseKind::kIso3888_1) &&
                                              a.key() == "lane.vehicle_width_ft");
  });
}
}  // namespace

ResultsHeader results_header(const Config& cfg, std::string command) {
  ResultsHeader h{cfg.seed, to_toml(cfg), std::move(command), base_parameters(cfg)};
  if (course_is_shared(cfg)) h.course = make_course(cfg);
  return h;
}

ResultsHeader results_header(const Config& cfg, const std::vector<Variant>& variants,
                             std::string command) {
  ResultsHeader h = results_header(cfg, std::move(command));
  if (course_is_shared(cfg)) return h;
  for (const Variant& v : variants) h.variant_courses.push_back(v.environment.course);
  return h;
}

std::vector<engine::Driver> make_drivers(const Config& cfg, const std::string& base_dir) {
  if (cfg.population.source == PopulationSource::kFile) {
    std::filesystem::path p(cfg.population.file);
    if (p.is_relative() && !base_dir.empty()) p = std::filesystem::path(base_dir) / p;
    return population::read_driver_csv(p.string());
  }
  return population::sample_drivers(population_model(cfg), sample_options(cfg));
}

population::PopulationModel population_model(const Config& cfg) {
  population::FitOptions fo;
  fo.seed = cfg.seed;
  fo.bootstrap_resamples = 0;
  return population::fit_population(population::carson1975_subjects(), fo);
}

population::SampleOptions sample_options(const Config& cfg) {
  population::SampleOptions so;
  so.n = static_cast<std::size_t>(cfg.population.n);
  so.seed = cfg.seed;
  so.method = cfg.population.method;
  return so;
}

Config default_config() {
  Config c;
  c.seed = 1;
  c.population.source = PopulationSource::kFit;
  c.population.n = 1000;
  c.population.method = population::SampleMethod::kMonteCarlo;
  c.population.adaptation = "fixed";
  const double u = c.vehicle.speed_ft_per_s, g = c.vehicle.carson.gain_scale;
  SweepAxis speed{resolve_param("vehicle.speed_ft_per_s"), {}},
      gain{resolve_param("vehicle.gain_scale"), {}};
  for (double f : {0.5, 0.75, 1.0, 1.25, 1.5}) speed.values.push_back(f * u);
  for (double f : {0.5, 1.0, 1.5, 2.0, 2.5}) gain.values.push_back(f * g);
  c.sweep_axes = {speed, gain};
  c.sweep_combine = SweepCombine::kFactorial;
  return c;
}

TimeConstant fastest_time_constant(const Config& c, const std::vector<engine::Driver>& drivers) {
  return fastest_time_constant(make_vehicle(c.vehicle), drivers);
}

TimeConstant fastest_time_constant(const engine::Vehicle& v,
                                   const std::vector<engine::Driver>& drivers) {
  // Every driver, in chunks on the threads; each chunk's fastest, then the chunks' in order, so
  // the answer (the first driver of the fastest loop) does not depend on the thread count.
  constexpr std::size_t kChunk = 2048;
  std::vector<TimeConstant> best((drivers.size() + kChunk - 1) / kChunk,
                                 TimeConstant{std::numeric_limits<double>::infinity(), 0});
  engine::parallel_loop(std::size_t{0}, best.size(), [&](std::size_t k) {
    for (std::size_t i = k * kChunk; i < std::min(drivers.size(), (k + 1) * kChunk); ++i) {
      const Eigen::MatrixXd loop =
          engine::linear_loop_matrix(v, drivers[i].k_y, drivers[i].k_psi, drivers[i].tau);
      // The engine's solver balances badly scaled loops (an extreme gain) first; Eigen's
      // unbalanced one gave |lambda| = 1.6 at gain_scale 1e50, and the rule never fired.
      const double fastest = engine::loop_eigenvalues(loop).cwiseAbs().maxCoeff();
      if (fastest > 0.0 && 1.0 / fastest < best[k].seconds) best[k] = {1.0 / fastest, i};
    }
  });
  TimeConstant out{std::numeric_limits<double>::infinity(), 0};
  for (const TimeConstant& b : best)
    if (b.seconds < out.seconds) out = b;
  return out;
}

namespace {

// The time-step rule for one vehicle and time step of the study c (its origins, the vehicle
// model and allow_coarse_dt are the study's).
void check_time_step(const Config& c, const engine::Vehicle& vehicle, double dt_s,
                     const std::vector<engine::Driver>& drivers) {
  if (c.allow_coarse_dt || drivers.empty()) return;
  const TimeConstant t = fastest_time_constant(vehicle, drivers);
  if (dt_s <= 0.1 * t.seconds) return;
  std::ostringstream os;
  os << origin_of(c, "simulation.dt_s") << ": simulation.dt_s = " << dt_s
     << " violates dt_s <= T/10 = " << std::setprecision(3) << 0.1 * t.seconds
     << " s, T = " << t.seconds << " s being the loop's fastest time constant (driver "
     << t.driver + 1 << " on vehicle.model = \"" << to_string(c.vehicle.model)
     << "\"); set simulation.allow_coarse_dt = true to run anyway";
  throw std::invalid_argument(os.str());
}

}  // namespace

void check_time_step(const Config& c, const std::vector<engine::Driver>& drivers) {
  if (c.allow_coarse_dt || drivers.empty()) return;
  check_time_step(c, make_vehicle(c.vehicle), c.simulation.dt_s, drivers);
}

void check_time_steps(const Study& s) {
  for (const auto& v : s.variants)
    check_time_step(s.config, v.vehicle, v.simulation.dt_s, s.drivers);
}

std::vector<Config> variant_configs(const Study& s) {
  std::vector<Config> out;
  out.reserve(s.variants.size());
  for (const auto& v : s.variants) out.push_back(apply(s.config, v));
  return out;
}

Study resolve_study(Config config, std::string base_dir, const ResolveOptions& options) {
  Study s;
  s.config = std::move(config);
  try {
    load_course_files(s.config, base_dir);  // (once: load_config may have read them)
    validate(s.config);
    if (options.study_checks) options.study_checks(s.config);
    check_sweep(s.config);
    (void)variant_count(s.config);
  } catch (const KeyViolation& e) {
    throw std::invalid_argument(located(s.config, e));
  }
  s.base_dir = std::move(base_dir);
  if (s.config.population.source == PopulationSource::kFile)
    s.population_file = (std::filesystem::path(s.base_dir) / s.config.population.file).string();
  if (options.before_variants) options.before_variants(s);
  s.variants = expand_checked(s.config);  // its refusals are located (validate)
  if (options.before_drivers) options.before_drivers(s);
  if (!options.drivers) return s;
  s.drivers = make_drivers(s.config, s.base_dir);
  if (options.with_drivers) options.with_drivers(s);
  if (options.time_step) check_time_steps(s);
  return s;
}

}  // namespace drivepop::analysis::study
