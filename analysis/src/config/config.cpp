#include "drivepop/analysis/config/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "drivepop/support/format.hpp"

namespace drivepop::analysis {

std::string toml_quote(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04X", static_cast<unsigned>(u));
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + '"';
}

namespace {

struct NumericKey {
  std::string_view key;
  std::string_view units;
  std::function<double&(Config&)> ref;
};

const std::vector<NumericKey>& registry() {
  static const std::vector<NumericKey> keys = {
      {"simulation.dt_s", "s", [](Config& c) -> double& { return c.simulation.dt_s; }},
      {"simulation.warmup_s", "s", [](Config& c) -> double& { return c.simulation.warmup_s; }},
      {"simulation.duration_s", "s", [](Config& c) -> double& { return c.simulation.duration_s; }},
      {"simulation.divergence_bound_ft", "ft",
       [](Config& c) -> double& { return c.simulation.divergence_bound_ft; }},
      {"vehicle.speed_ft_per_s", "ft/s",
       [](Config& c) -> double& { return c.vehicle.speed_ft_per_s; }},
      {"vehicle.gain_scale", "1", [](Config& c) -> double& { return c.vehicle.carson.gain_scale; }},
      {"vehicle.a", "1/s", [](Config& c) -> double& { return c.vehicle.carson.a; }},
      {"vehicle.b", "1/s", [](Config& c) -> double& { return c.vehicle.carson.b; }},
      {"vehicle.c", "1/s^2", [](Config& c) -> double& { return c.vehicle.carson.c; }},
      {"vehicle.k1", "deg/(ft/s)", [](Config& c) -> double& { return c.vehicle.carson.k1; }},
      {"vehicle.k_ft_per_s2_per_deg", "ft/s^2/deg",
       [](Config& c) -> double& { return c.vehicle.double_integrator.k_ft_per_s2_per_deg; }},
      {"vehicle.mass_kg", "kg", [](Config& c) -> double& { return c.vehicle.bicycle.mass_kg; }},
      {"vehicle.yaw_inertia_kg_m2", "kg m^2",
       [](Config& c) -> double& { return c.vehicle.bicycle.yaw_inertia_kg_m2; }},
      {"vehicle.front_axle_m", "m",
       [](Config& c) -> double& { return c.vehicle.bicycle.front_axle_m; }},
      {"vehicle.rear_axle_m", "m",
       [](Config& c) -> double& { return c.vehicle.bicycle.rear_axle_m; }},
      {"vehicle.cornering_front_n_per_rad", "N/rad",
       [](Config& c) -> double& { return c.vehicle.bicycle.cornering_front_n_per_rad; }},
      {"vehicle.cornering_rear_n_per_rad", "N/rad",
       [](Config& c) -> double& { return c.vehicle.bicycle.cornering_rear_n_per_rad; }},
      {"vehicle.steering_ratio", "1",
       [](Config& c) -> double& { return c.vehicle.bicycle.steering_ratio; }},
      // One mean square, in the unit of gust.entry: the key that names it acts (key_is_active).
      {"gust.ms_deg2", "deg^2", [](Config& c) -> double& { return c.environment.gust.ms; }},
      {"gust.ms_ft2_per_s4", "ft^2/s^4",
       [](Config& c) -> double& { return c.environment.gust.ms; }},
      {"gust.ms_ft2_per_s2", "ft^2/s^2",
       [](Config& c) -> double& { return c.environment.gust.ms; }},
      {"gust.damping", "1", [](Config& c) -> double& { return c.environment.gust.damping; }},
      {"gust.corner_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.gust.corner_rad_per_s; }},
      {"gust.step_deg", "deg", [](Config& c) -> double& { return c.environment.gust.step_deg; }},
      {"gust.step_time_s", "s",
       [](Config& c) -> double& { return c.environment.gust.step_time_s; }},
      {"gust.sine_amplitude_deg", "deg",
       [](Config& c) -> double& { return c.environment.gust.sine_amplitude_deg; }},
      {"gust.sine_freq_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.gust.sine_freq_rad_per_s; }},
      {"make_work.low_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.make_work.low_rad_per_s; }},
      {"make_work.high_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.make_work.high_rad_per_s; }},
      {"reference_drift.corner_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.drift.corner_rad_per_s; }},
      {"lane.margin_ft", "ft", [](Config& c) -> double& { return c.simulation.lane_margin_ft; }},
      {"lane.width_ft", "ft", [](Config& c) -> double& { return c.simulation.lane_width_ft; }},
      {"lane.vehicle_width_ft", "ft",
       [](Config& c) -> double& { return c.simulation.vehicle_width_ft; }},
      {"measures.reversal_gap_deg", "deg",
       [](Config& c) -> double& { return c.simulation.reversal_gap_deg; }},
      {"measures.reversal_lowpass_hz", "Hz",
       [](Config& c) -> double& { return c.simulation.reversal_lowpass_hz; }},
  };
  return keys;
}

const NumericKey* find_numeric(std::string_view key) {
  for (const auto& k : registry())
    if (k.key == key) return &k;
  return nullptr;
}

std::string fmt(double v) {
  // "-0" would read back as the TOML integer 0, i.e. +0.0 (a configuration fuzzer finding:
  // warmup_s = -0.0 did not round-trip); a negative zero is written as a float.
  if (v == 0.0 && std::signbit(v)) return "-0.0";
  return support::digits(v, 17);
}

constexpr std::int64_t kMaxAxisValues = 1000000;  // values of one sweep axis

// Reads one TOML value as the type its key needs; every refusal names where the value was written
// (file:line), the key, the value and the rule.
class NodeReader {
 public:
  explicit NodeReader(std::string_view source) : source_(source) {}

  std::string loc(const toml::node& n) const {
    std::ostringstream os;
    os << source_;
    if (n.source().begin.line) os << ":" << n.source().begin.line;
    return os.str();
  }

  [[noreturn]] void fail(const toml::node& n, const std::string& why) const {
    throw std::invalid_argument(loc(n) + ": " + why);
  }

  static std::string describe(const toml::node& n) {
    std::ostringstream os;
    if (n.is_string())
      os << '"' << n.as_string()->get() << '"';
    else if (n.is_table())
      os << "(table)";
    else if (n.is_array())
      os << "(array)";
    else
      n.visit([&](auto&& v) { os << v; });
    return os.str();
  }

  double number(const toml::node& n, const std::string& key) const {
    if (auto i = n.as_integer()) return static_cast<double>(i->get());
    if (auto f = n.as_floating_point()) return f->get();
    fail(n, key + " = " + describe(n) + " violates type number");
  }

  double finite_number(const toml::node& n, const std::string& key) const {
    const double v = number(n, key);
    if (!std::isfinite(v)) fail(n, key + " = " + describe(n) + " violates finite value");
    return v;
  }

  std::int64_t integer(const toml::node& n, const std::string& key, std::int64_t min) const {
    auto i = n.as_integer();
    if (!i) fail(n, key + " = " + describe(n) + " violates type integer");
    if (i->get() < min)
      fail(n, key + " = " + describe(n) + " violates " + key + " >= " + std::to_string(min));
    return i->get();
  }

  std::string string(const toml::node& n, const std::string& key) const {
    auto s = n.as_string();
    if (!s) fail(n, key + " = " + describe(n) + " violates type string");
    return s->get();
  }

  std::string choice(const toml::node& n, const std::string& key,
                     std::initializer_list<std::string_view> allowed) const {
    std::string s = string(n, key);
    for (auto a : allowed)
      if (s == a) return s;
    std::string rule = "one of";
    for (auto a : allowed) rule += " \"" + std::string(a) + "\"";
    fail(n, key + " = \"" + s + "\" violates " + rule);
  }

  // A non-empty array of distinct strings, each one of `allowed`.
  std::vector<std::string> choices(const toml::node& n, const std::string& key,
                                   const std::vector<std::string_view>& allowed) const {
    auto arr = n.as_array();
    if (!arr || arr->empty()) fail(n, key + " = " + describe(n) + " violates non-empty array");
    std::vector<std::string> out;
    for (const auto& e : *arr) {
      std::string v = string(e, key);
      if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
        std::string rule = "one of";
        for (auto a : allowed) rule += " \"" + std::string(a) + "\"";
        fail(e, key + " = \"" + v + "\" violates " + rule);
      }
      if (std::find(out.begin(), out.end(), v) != out.end())
        fail(e, key + " = \"" + v + "\" violates: each name at most once");
      out.push_back(std::move(v));
    }
    return out;
  }

  bool boolean(const toml::node& n, const std::string& key) const {
    auto b = n.as_boolean();
    if (!b) fail(n, key + " = " + describe(n) + " violates type boolean");
    return b->get();
  }

 private:
  std::string source_;
};

// A key that is not a plain number: how it is read from TOML and written back by to_toml, in one
// place, so that a key cannot be parsed but not stored (or the other way round). The order is
// to_toml's order within a section.
struct SettingKey {
  std::string_view key;
  std::function<void(const NodeReader&, const toml::node&, const std::string&, Config&)> read;
  std::function<std::string(const Config&)> write;
};

VehicleModel parse_vehicle_model(std::string_view m) {
  return m == "carson"    ? VehicleModel::kCarson
         : m == "bicycle" ? VehicleModel::kBicycle
                          : VehicleModel::kDoubleIntegrator;
}

std::string toml_list(const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + toml_quote(v[i]);
  return out + "]";
}

SettingKey sensitivity_integer(std::string_view key, std::int64_t SensitivityConfig::*field,
                               std::int64_t min) {
  return {key,
          [field, min](const NodeReader& r, const toml::node& n, const std::string& k, Config& c) {
            c.sensitivity.*field = r.integer(n, k, min);
          },
          [field](const Config& c) { return std::to_string(c.sensitivity.*field); }};
}

const std::vector<SettingKey>& settings() {
  using R = NodeReader;
  using N = toml::node;
  static const std::vector<SettingKey> keys = {
      {"seed",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.seed = static_cast<std::uint64_t>(r.integer(n, k, 0));
       },
       [](const Config& c) { return std::to_string(c.seed); }},
      {"simulation.replicates",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.replicates = r.integer(n, k, 1);
       },
       [](const Config& c) { return std::to_string(c.replicates); }},
      {"vehicle.model",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.vehicle.model =
             parse_vehicle_model(r.choice(n, k, {"carson", "bicycle", "double_integrator"}));
       },
       [](const Config& c) { return toml_quote(to_string(c.vehicle.model)); }},
      {"gust.kind",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.environment.gust.kind =
             engine::parse_gust_kind(r.choice(n, k, {"noise", "step", "sine", "none"}));
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.kind)); }},
      {"gust.spectrum",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.environment.gust.spectrum = engine::parse_gust_spectrum(
             r.choice(n, k, {"first_order", "second_order", "band_pass"}));
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.spectrum)); }},
      {"gust.entry",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.environment.gust.entry =
             engine::parse_gust_entry(r.choice(n, k, {"steering", "lateral_force", "side_slip"}));
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.entry)); }},
      {"population.source",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.source = r.choice(n, k, {"fit", "file"});
       },
       [](const Config& c) { return toml_quote(c.population.source); }},
      {"population.file",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.file = r.string(n, k);
       },
       [](const Config& c) { return toml_quote(c.population.file); }},
      {"population.n",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.n = r.integer(n, k, 1);
       },
       [](const Config& c) { return std::to_string(c.population.n); }},
      {"population.method",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.method = r.choice(n, k, {"mc", "lhs", "sobol"});
       },
       [](const Config& c) { return toml_quote(c.population.method); }},
      {"simulation.allow_coarse_dt",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.allow_coarse_dt = r.boolean(n, k);
       },
       [](const Config& c) { return std::string(c.allow_coarse_dt ? "true" : "false"); }},
      {"simulation.precision",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.simulation.precision = engine::parse_precision(r.choice(n, k, {"double", "float"}));
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.simulation.precision)); }},
      {"population.adaptation",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.adaptation = r.string(n, k);
       },
       [](const Config& c) { return toml_quote(c.population.adaptation); }},
      {"sweep.combine",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sweep_combine = r.choice(n, k, {"factorial", "zip"});
       },
       [](const Config& c) { return toml_quote(c.sweep_combine); }},
      {"sensitivity.outputs",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sensitivity.outputs = r.choices(n, k, sensitivity_output_names());
       },
       [](const Config& c) { return toml_list(c.sensitivity.outputs); }},
      {"sensitivity.drivers",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sensitivity.drivers = r.choices(n, k, sensitivity_driver_names());
       },
       [](const Config& c) { return toml_list(c.sensitivity.drivers); }},
      sensitivity_integer("sensitivity.permutations", &SensitivityConfig::permutations, 2),
      sensitivity_integer("sensitivity.outer", &SensitivityConfig::outer, 1),
      sensitivity_integer("sensitivity.inner", &SensitivityConfig::inner, 2),
      sensitivity_integer("sensitivity.variance_samples", &SensitivityConfig::variance_samples, 2),
      sensitivity_integer("sensitivity.sobol_samples", &SensitivityConfig::sobol_samples, 2),
      sensitivity_integer("sensitivity.replicates", &SensitivityConfig::replicates, 2),
      {"sensitivity.target_width",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         const double v = r.finite_number(n, k);
         if (!(v > 0.0)) r.fail(n, k + " = " + NodeReader::describe(n) + " violates > 0");
         c.sensitivity.target_width = v;
       },
       [](const Config& c) { return fmt(c.sensitivity.target_width); }},
      sensitivity_integer("sensitivity.max_runs", &SensitivityConfig::max_runs, 1),
      sensitivity_integer("sensitivity.bootstrap", &SensitivityConfig::bootstrap, 10),
  };
  return keys;
}

const SettingKey* find_setting(std::string_view key) {
  for (const auto& k : settings())
    if (k.key == key) return &k;
  return nullptr;
}

// The values of an axis given as start/stop/count (count already bounded): evenly spaced, both
// ends included.
std::vector<double> range_values(double start, double stop, std::int64_t count) {
  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(count));
  for (std::int64_t i = 0; i < count; ++i)
    values.push_back(count == 1 ? start
                                : start + (stop - start) * static_cast<double>(i) /
                                              static_cast<double>(count - 1));
  return values;
}

// Walks a TOML document into a Config: sections, leaves (numeric or setting keys) and the
// [[sweep.axis]] tables, recording where each key was given (Config::origin).
class Parser {
 public:
  explicit Parser(std::string_view source) : r_(source) {}

  // Where each sweep axis was given: the axis sets its key, so it is the key's origin.
  std::vector<std::pair<std::string, std::string>> axis_origins;

  void table(Config& c, const toml::table& t, const std::string& prefix) {
    for (const auto& [k, v] : t) {
      const std::string key =
          prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (key == "sweep.axis") {
        auto arr = v.as_array();
        if (!arr || !arr->is_array_of_tables())
          r_.fail(v, "sweep.axis violates: use [[sweep.axis]] tables");
        for (const auto& e : *arr) c.sweep_axes.push_back(axis(*e.as_table()));
      } else if (key == "sensitivity.input") {
        auto arr = v.as_array();
        if (!arr || !arr->is_array_of_tables())
          r_.fail(v, "sensitivity.input violates: use [[sensitivity.input]] tables");
        for (const auto& e : *arr) c.sensitivity.inputs.push_back(input(c, *e.as_table()));
      } else if (auto sub = v.as_table()) {
        if (!prefix.empty() || !is_section(key)) r_.fail(v, "unknown key '" + key + "'");
        if (key == "sensitivity") c.sensitivity.given = true;
        table(c, *sub, key);
      } else {
        leaf(c, key, v);
      }
    }
  }

 private:
  static bool is_section(std::string_view key) {
    for (std::string_view s : {"simulation", "vehicle", "gust", "make_work", "reference_drift",
                               "lane", "population", "sweep", "measures", "sensitivity"})
      if (key == s) return true;
    return false;
  }

  void leaf(Config& c, const std::string& key, const toml::node& n) {
    if (const NumericKey* k = find_numeric(key)) {
      k->ref(c) = r_.finite_number(n, key);
    } else if (const SettingKey* s = find_setting(key)) {
      s->read(r_, n, key, c);
    } else {
      r_.fail(n, "unknown key '" + key + "'");
    }
    c.origin[key] = r_.loc(n);
  }

  SweepAxis axis(const toml::table& t) {
    SweepAxis a;
    bool have_values = false, have_range = false;
    double start = 0, stop = 0;
    std::int64_t count = 0;
    for (const auto& [k, v] : t) {
      const std::string key = "sweep.axis." + std::string(k.str());
      if (k == "parameter") {
        a.parameter = r_.string(v, key);
        if (!find_numeric(a.parameter))
          r_.fail(v, key + " = \"" + a.parameter + "\" violates: not a numeric configuration key");
      } else if (k == "values") {
        auto arr = v.as_array();
        if (!arr || arr->empty())
          r_.fail(v, key + " = " + NodeReader::describe(v) + " violates non-empty array");
        for (const auto& e : *arr) a.values.push_back(r_.number(e, key));
        have_values = true;
      } else if (k == "start" || k == "stop") {
        (k == "start" ? start : stop) = r_.number(v, key), have_range = true;
      } else if (k == "count") {
        count = r_.integer(v, key, 1), have_range = true;
      } else {
        r_.fail(v, "unknown key '" + key + "'");
      }
    }
    if (a.parameter.empty()) r_.fail(t, "sweep.axis violates: each axis needs 'parameter'");
    axis_origins.emplace_back(a.parameter, r_.loc(t));
    if (have_values == have_range)
      r_.fail(
          t, "sweep.axis '" + a.parameter + "' violates: give either 'values' or start/stop/count");
    if (have_range) {
      if (count < 1) r_.fail(t, "sweep.axis.count violates count >= 1");
      // Bounded before the values are made: a huge count must be refused, not allocated (a
      // case found by the configuration fuzzer, tests/fuzz/regressions/config/).
      if (count > kMaxAxisValues)
        r_.fail(t, "sweep.axis.count = " + std::to_string(count) +
                       " violates count <= " + std::to_string(kMaxAxisValues) + " values per axis");
      a.values = range_values(start, stop, count);
    }
    return a;
  }

  // One [[sensitivity.input]]: parameter (a numeric vehicle.* or gust.* key), low < high.
  SensitivityInput input(const Config& c, const toml::table& t) {
    SensitivityInput in;
    bool have_low = false, have_high = false;
    for (const auto& [k, v] : t) {
      const std::string key = "sensitivity.input." + std::string(k.str());
      if (k == "parameter") {
        in.parameter = r_.string(v, key);
        const bool physical =
            in.parameter.rfind("vehicle.", 0) == 0 || in.parameter.rfind("gust.", 0) == 0;
        if (!find_numeric(in.parameter) || !physical)
          r_.fail(v, key + " = \"" + in.parameter +
                         "\" violates: a numeric vehicle.* or gust.* configuration key");
      } else if (k == "low") {
        in.low = r_.finite_number(v, key), have_low = true;
      } else if (k == "high") {
        in.high = r_.finite_number(v, key), have_high = true;
      } else {
        r_.fail(v, "unknown key '" + key + "'");
      }
    }
    if (in.parameter.empty())
      r_.fail(t, "sensitivity.input violates: each input needs 'parameter'");
    if (!have_low || !have_high)
      r_.fail(t, "sensitivity.input '" + in.parameter + "' violates: needs 'low' and 'high'");
    if (!(in.low < in.high))
      r_.fail(t, "sensitivity.input '" + in.parameter + "' low = " + fmt(in.low) +
                     ", high = " + fmt(in.high) + " violates low < high");
    for (const auto& other : c.sensitivity.inputs)
      if (other.parameter == in.parameter)
        r_.fail(t,
                "sensitivity.input '" + in.parameter + "' violates: each parameter at most once");
    in.origin = r_.loc(t);
    return in;
  }

  NodeReader r_;
};

}  // namespace

std::vector<std::string_view> sensitivity_output_names() {
  return {"sdlp",
          "lane_exceed_frac",
          "ms_steer",
          "ms_lat",
          "ms_yaw",
          "ms_delta_l",
          "max_abs_lat",
          "srr",
          "srr_unfiltered",
          "tlc_p50",
          "tlc_p05",
          "tlc_below_1s_frac",
          "lane_departures",
          "lane_departure_mean_s",
          "lin_max_real",
          "phase_margin_deg",
          "gain_margin_db",
          "delay_margin_s"};
}

std::vector<std::string_view> sensitivity_driver_names() {
  return {"k_y", "k_psi", "y0", "psi0", "ms_delta_h", "ms_y_m"};
}

Config parse_config(std::string_view text, std::string_view source) {
  toml::table t;
  try {
    t = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
       << e.description();
    throw std::invalid_argument(os.str());
  }
  Config c;
  c.source = std::string(source);
  Parser parser(source);
  parser.table(c, t, "");
  for (const auto& [key, where] : parser.axis_origins) c.origin[key] = where;
  validate(c);
  return c;
}

Config load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open configuration file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

std::vector<std::string> numeric_keys() {
  std::vector<std::string> out;
  for (const auto& k : registry()) out.emplace_back(k.key);
  return out;
}

void set_numeric(Config& c, std::string_view key, double value) {
  const NumericKey* k = find_numeric(key);
  if (!k) throw std::invalid_argument("unknown numeric key '" + std::string(key) + "'");
  k->ref(c) = value;
}

double get_numeric(const Config& c, std::string_view key) {
  const NumericKey* k = find_numeric(key);
  if (!k) throw std::invalid_argument("unknown numeric key '" + std::string(key) + "'");
  return k->ref(const_cast<Config&>(c));
}

std::string_view numeric_key_units(std::string_view key) {
  const NumericKey* k = find_numeric(key);
  if (!k) throw std::invalid_argument("unknown numeric key '" + std::string(key) + "'");
  return k->units;
}

std::vector<std::string> vehicle_keys(VehicleModel m) {
  switch (m) {
    case VehicleModel::kCarson:
      return {"vehicle.speed_ft_per_s",
              "vehicle.gain_scale",
              "vehicle.a",
              "vehicle.b",
              "vehicle.c",
              "vehicle.k1"};
    case VehicleModel::kBicycle:
      return {"vehicle.speed_ft_per_s",
              "vehicle.mass_kg",
              "vehicle.yaw_inertia_kg_m2",
              "vehicle.front_axle_m",
              "vehicle.rear_axle_m",
              "vehicle.cornering_front_n_per_rad",
              "vehicle.cornering_rear_n_per_rad",
              "vehicle.steering_ratio"};
    case VehicleModel::kDoubleIntegrator:
      return {"vehicle.k_ft_per_s2_per_deg", "vehicle.k1"};
  }
  return {};
}

std::string_view to_string(VehicleModel m) {
  switch (m) {
    case VehicleModel::kCarson:
      return "carson";
    case VehicleModel::kBicycle:
      return "bicycle";
    case VehicleModel::kDoubleIntegrator:
      return "double_integrator";
  }
  return "?";
}

engine::Vehicle make_vehicle(const VehicleConfig& v) {
  switch (v.model) {
    case VehicleModel::kCarson: {
      engine::CarsonParams p = v.carson;
      p.speed_ft_per_s = v.speed_ft_per_s;
      return engine::Vehicle::carson(p);
    }
    case VehicleModel::kBicycle: {
      engine::BicycleParams p = v.bicycle;
      p.speed_ft_per_s = v.speed_ft_per_s;
      return engine::Vehicle::bicycle(p);
    }
    case VehicleModel::kDoubleIntegrator: {
      engine::DoubleIntegratorParams p = v.double_integrator;
      p.k1 = v.carson.k1;  // vehicle.k1 is shared by the carson and double_integrator models
      return engine::Vehicle::double_integrator(p);
    }
  }
  throw std::logic_error("make_vehicle: unknown model");
}

namespace {

void validate_values(const Config& c) {
  engine::validate(c.simulation);
  engine::validate(c.environment);
  // The vehicle constructors check their parameters; the vehicle, the gust's entry.
  engine::validate(make_vehicle(c.vehicle), c.environment.gust);
  if (c.population.source == "file" && c.population.file.empty())
    throw std::invalid_argument("population.file = \"\" violates: required when source = \"file\"");
  if (c.sweep_combine != "zip" && c.sweep_combine != "factorial")
    throw std::invalid_argument("sweep.combine = \"" + c.sweep_combine +
                                "\" violates one of \"factorial\" \"zip\"");
  if (c.sweep_combine == "zip")
    for (const auto& a : c.sweep_axes)
      if (a.values.size() != c.sweep_axes.front().values.size())
        throw std::invalid_argument(
            "sweep.axis '" + a.parameter + "' violates: zipped axes need equal lengths (" +
            std::to_string(a.values.size()) + " values, the first axis has " +
            std::to_string(c.sweep_axes.front().values.size()) + ")");
}

// Each [[sensitivity.input]] acts in this configuration and both ends of its range are valid
// values of the key.
void validate_sensitivity(const Config& c) {
  for (const auto& in : c.sensitivity.inputs) {
    if (!key_is_active(c, in.parameter))
      throw std::invalid_argument(in.origin + ": sensitivity.input '" + in.parameter +
                                  "' violates: " +
                                  (in.parameter.rfind("vehicle.", 0) == 0
                                       ? "not a parameter of vehicle.model = \"" +
                                             std::string(to_string(c.vehicle.model)) + "\""
                                       : inactive_rule(c, in.parameter)));
    for (const double v : {in.low, in.high}) {
      Config at = c;
      set_numeric(at, in.parameter, v);
      try {
        validate_values(at);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(in.origin + ": sensitivity.input '" + in.parameter +
                                    "' range [" + fmt(in.low) + ", " + fmt(in.high) +
                                    "] violates: at " + fmt(v) + ": " + e.what());
      }
    }
  }
}

void validate_active(const Config& c) {
  for (const auto& entry : c.origin) {
    const std::string& key = entry.first;  // (clang 14 cannot capture structured bindings)
    const std::string& where = entry.second;
    if (key_is_active(c, key) || key.rfind("population.", 0) == 0) continue;
    const bool swept = std::any_of(c.sweep_axes.begin(), c.sweep_axes.end(),
                                   [&](const SweepAxis& a) { return a.parameter == key; });
    if (swept) continue;  // the sweep's own check (validate_sweep) names the axis
    const std::string value = key == "gust.spectrum" || key == "gust.entry"
                                  ? find_setting(key)->write(c)
                                  : fmt(get_numeric(c, key));
    throw std::invalid_argument(where + ": " + key + " = " + value +
                                " violates: " + inactive_rule(c, key));
  }
  const engine::GustSpec& g = c.environment.gust;
  const std::string ms = engine::ms_key(g.entry);
  const bool ms_given = c.origin.count(ms) ||
                        std::any_of(c.sweep_axes.begin(), c.sweep_axes.end(),
                                    [&](const SweepAxis& a) { return a.parameter == ms; }) ||
                        std::any_of(c.sensitivity.inputs.begin(), c.sensitivity.inputs.end(),
                                    [&](const auto& in) { return in.parameter == ms; });
  if (g.kind == engine::GustKind::kNoise && g.entry != engine::GustEntry::kSteering && !ms_given)
    throw std::invalid_argument(origin_of(c, "gust.entry") + ": gust.entry = \"" +
                                engine::to_string(g.entry) + "\" violates: needs " +
                                engine::ms_key(g.entry) + " (" + engine::ms_unit(g.entry) +
                                "; the default gust.ms_deg2 is a steering's)");
  if (c.population.source == "fit" && c.origin.count("population.file"))
    throw std::invalid_argument(c.origin.find("population.file")->second +
                                ": population.file = \"" + c.population.file +
                                "\" violates: does nothing with population.source = \"fit\" "
                                "(set source = \"file\" to simulate the file's drivers)");
}

// The configuration key a validation message is about: its first word.
std::string_view message_key(std::string_view msg) {
  return msg.substr(0, std::min(msg.find(' '), msg.size()));
}

}  // namespace

std::string origin_of(const Config& c, std::string_view key) {
  if (auto it = c.origin.find(key); it != c.origin.end()) return it->second;
  return c.source.empty() ? std::string("configuration") : c.source;
}

std::string locate(const Config& c, const std::string& message) {
  std::string key(message_key(message));
  if (key == "sweep.axis") {
    const auto a = message.find('\''), b = message.find('\'', a + 1);
    if (a == std::string::npos || b == std::string::npos) return origin_of(c, "") + ": " + message;
    key = message.substr(a + 1, b - a - 1);
  }
  const bool is_key = find_numeric(key) != nullptr || find_setting(key) != nullptr;
  return is_key ? origin_of(c, key) + ": " + message : message;
}

void set_override_origin(Config& c, std::string_view key, std::string_view option) {
  c.origin[std::string(key)] = std::string(option);
}

void set_override(Config& c, std::string_view key, double value, std::string_view option) {
  set_numeric(c, key, value);
  set_override_origin(c, key, option);
}

void validate(const Config& c) {
  try {
    validate_values(c);
  } catch (const std::invalid_argument& e) {
    const std::string located = locate(c, e.what());
    throw std::invalid_argument(located == e.what() ? origin_of(c, "") + ": " + located : located);
  }
  validate_active(c);
  validate_sensitivity(c);
}

std::string inactive_rule(const Config& c, std::string_view key) {
  if (key.rfind("vehicle.", 0) == 0) {
    std::string rule = "not a parameter of vehicle.model = \"" +
                       std::string(to_string(c.vehicle.model)) + "\" (its keys:";
    for (const auto& k : vehicle_keys(c.vehicle.model)) rule += " " + k;
    return rule + ")";
  }
  const engine::GustSpec& g = c.environment.gust;
  if (g.kind == engine::GustKind::kNoise && key.rfind("gust.ms_", 0) == 0)
    return std::string("does nothing with gust.entry = \"") + engine::to_string(g.entry) +
           "\" (its mean square is " + engine::ms_key(g.entry) + ")";
  if (g.kind == engine::GustKind::kNoise && key == "gust.damping")
    return "does nothing with gust.spectrum = \"first_order\"";
  return std::string("does nothing with gust.kind = \"") + engine::to_string(g.kind) + "\"";
}

bool key_is_active(const Config& c, std::string_view key) {
  if (key.rfind("vehicle.", 0) == 0 && key != "vehicle.model") {
    const auto keys = vehicle_keys(c.vehicle.model);
    return std::find(keys.begin(), keys.end(), key) != keys.end();
  }
  if (key.rfind("gust.", 0) == 0 && key != "gust.kind") {
    const engine::GustSpec& g = c.environment.gust;
    switch (g.kind) {
      case engine::GustKind::kNone:
        return false;
      case engine::GustKind::kNoise:
        if (key.rfind("gust.ms_", 0) == 0) return key == engine::ms_key(g.entry);
        if (key == "gust.damping") return g.spectrum != engine::GustSpectrum::kFirstOrder;
        return key == "gust.corner_rad_per_s" || key == "gust.spectrum" || key == "gust.entry";
      case engine::GustKind::kStep:
        return key == "gust.step_deg" || key == "gust.step_time_s";
      case engine::GustKind::kSine:
        return key == "gust.sine_amplitude_deg" || key == "gust.sine_freq_rad_per_s";
    }
  }
  if (key.rfind("sensitivity.", 0) == 0) return c.sensitivity.given;
  if (key == "population.file") return c.population.source == "file";
  if (key == "population.n" || key == "population.method") return c.population.source == "fit";
  return true;
}

std::vector<std::string> config_warnings(const Config& c) {
  std::vector<std::string> out;
  for (const char* key : {"population.n", "population.method"})
    if (c.origin.count(key) && !key_is_active(c, key))
      out.push_back(origin_of(c, key) + ": warning: " + key +
                    " does nothing with population.source = \"file\" (every row of " +
                    c.population.file + " is simulated)");
  // The default noise gust's spectrum changed (first_order -> band_pass): a file
  // that sizes the gust without naming its spectrum may mean the former shape.
  if (c.environment.gust.kind == engine::GustKind::kNoise && !c.origin.count("gust.spectrum"))
    for (const char* key : {"gust.corner_rad_per_s", "gust.ms_deg2"})
      if (c.origin.count(key)) {
        out.push_back(origin_of(c, key) + ": warning: " + key +
                      " is set without gust.spectrum, whose default is \"band_pass\" since 21 "
                      "Dec 2026 (it was \"first_order\"); set gust.spectrum to say which");
        break;
      }
  return out;
}

std::string to_toml(const Config& c) {
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> sections;
  auto put = [&](std::string_view key, std::string value) {
    const auto dot = key.find('.');
    sections[std::string(key.substr(0, dot))].emplace_back(std::string(key.substr(dot + 1)),
                                                           std::move(value));
  };
  for (const auto& k : registry())
    if (key_is_active(c, k.key)) put(k.key, fmt(k.ref(const_cast<Config&>(c))));
  for (const auto& k : settings())
    if (k.key != "seed" && key_is_active(c, k.key)) put(k.key, k.write(c));
  std::ostringstream os;
  os << "# drivepop configuration (every key that acts, defaults included)\n";
  os << "seed = " << find_setting("seed")->write(c) << "\n";
  for (const auto& [name, kv] : sections) {
    os << "\n[" << name << "]\n";
    for (const auto& [k, v] : kv) os << k << " = " << v << "\n";
  }
  for (const auto& a : c.sweep_axes) {
    os << "\n[[sweep.axis]]\nparameter = " << toml_quote(a.parameter) << "\nvalues = [";
    for (std::size_t i = 0; i < a.values.size(); ++i) os << (i ? ", " : "") << fmt(a.values[i]);
    os << "]\n";
  }
  for (const auto& in : c.sensitivity.inputs)
    os << "\n[[sensitivity.input]]\nparameter = " << toml_quote(in.parameter)
       << "\nlow = " << fmt(in.low) << "\nhigh = " << fmt(in.high) << "\n";
  return os.str();
}

}  // namespace drivepop::analysis
