// Reading a configuration: the TOML document walked into a Config (sections, keys, the
// [[sweep.axis]] and [[sensitivity.input]] tables), each key's origin recorded, then validated.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "drivepop/support/format.hpp"
#include "drivepop/support/toml_reader.hpp"
#include "keys.hpp"

namespace drivepop::analysis {
namespace {

using config_detail::find_numeric;
using config_detail::find_setting;
using config_detail::NodeReader;
using config_detail::NumericKey;
using config_detail::SettingKey;

constexpr std::int64_t kMaxAxisValues = 1000000;  // values of one sweep axis

// The names a table of the configuration allows ("" the top level: its keys and sections), in
// the registry's order: the keys under `table`, its arrays of tables ([[sweep.axis]],
// [[course.segment]], [[sensitivity.input]]) last. An unknown key's refusal lists them.
std::vector<std::string> allowed_in(std::string_view table) {
  std::vector<std::string> names;
  const auto add = [&](std::string_view key) {
    if (!table.empty()) {
      if (key.size() <= table.size() + 1 || key.substr(0, table.size()) != table ||
          key[table.size()] != '.')
        return;
      key.remove_prefix(table.size() + 1);
    }
    std::string name(key.substr(0, key.find('.')));
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  };
  for (const auto& k : config_detail::settings())
    if (k.key.find('.') == std::string_view::npos) add(k.key);
  for (const auto& k : config_detail::registry()) add(k.key);
  for (const auto& k : config_detail::settings()) add(k.key);
  for (const std::string_view k : {"sweep.axis", "course.segment", "sensitivity.input"}) add(k);
  return names;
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
      } else if (key == "course.segment") {
        auto arr = v.as_array();
        if (!arr || !arr->is_array_of_tables())
          r_.fail(v, "course.segment violates: use [[course.segment]] tables");
        for (const auto& e : *arr) segment(c, *e.as_table());
      } else if (key == "sensitivity.input") {
        auto arr = v.as_array();
        if (!arr || !arr->is_array_of_tables())
          r_.fail(v, "sensitivity.input violates: use [[sensitivity.input]] tables");
        for (const auto& e : *arr) c.sensitivity.inputs.push_back(input(c, *e.as_table()));
      } else if (auto sub = v.as_table()) {
        if (!prefix.empty() || !is_section(key)) r_.unknown_key(v, key, allowed_in(prefix));
        if (key == "sensitivity") c.sensitivity.given = true;
        table(c, *sub, key);
      } else {
        leaf(c, key, v);
      }
    }
  }

 private:
  static bool is_section(std::string_view key) {
    for (std::string_view s :
         {"simulation", "vehicle", "gust", "make_work", "reference_drift", "lane", "population",
          "sweep", "measures", "sensitivity", "course", "anticipation"})
      if (key == s) return true;
    return false;
  }

  void leaf(Config& c, const std::string& key, const toml::node& n) {
    if (const NumericKey* k = find_numeric(key)) {
      k->ref(c) = r_.finite_number(n, key);
    } else if (const SettingKey* s = find_setting(key)) {
      s->read(r_, n, key, c);
    } else {
      const std::size_t dot = key.rfind('.');
      r_.unknown_key(n, key, allowed_in(dot == std::string::npos ? "" : key.substr(0, dot)));
    }
    c.origin[key] = r_.origin(n);
  }

  // An axis's values: numbers, or for course.kind its kinds, each read as the key reads it (a
  // name of no kind refused as "course.kind = ... violates one of ...", at its line).
  void axis_values(SweepAxis& a, const toml::node& v, const std::string& key) {
    auto arr = v.as_array();
    if (!arr || arr->empty()) r_.violates(v, key, "non-empty array");
    for (const auto& e : *arr) {
      if (!a.course_kind) {
        a.values.push_back(r_.number(e, key));
        continue;
      }
      Config scratch;
      find_setting(kCourseKindKey)->read(r_, e, std::string(kCourseKindKey), scratch);
      a.kinds.push_back(scratch.course.kind);
    }
  }

  SweepAxis axis(const toml::table& t) {
    SweepAxis a;
    const toml::node* values = nullptr;
    bool have_range = false;
    double start = 0, stop = 0;
    std::int64_t count = 0;
    for (const auto& [k, v] : t) {
      const std::string key = "sweep.axis." + std::string(k.str());
      if (k == "parameter") {
        const std::string name = r_.string(v, key);
        const std::optional<Param> p = find_param(name);
        a.course_kind = name == kCourseKindKey;  // a list of courses
        if (!p && !a.course_kind)
          r_.fail(v,
                  key + " = \"" + name + "\" violates: a numeric configuration key or course.kind");
        if (p) a.parameter = *p;
      } else if (k == "values") {
        values = &v;
      } else if (k == "start" || k == "stop") {
        (k == "start" ? start : stop) = r_.number(v, key), have_range = true;
      } else if (k == "count") {
        count = r_.integer(v, key, 1), have_range = true;
      } else {
        r_.unknown_key(v, key, {"parameter", "values", "start", "stop", "count"});
      }
    }
    if (values) axis_values(a, *values, "sweep.axis.values");
    if (!a.parameter && !a.course_kind)
      r_.fail(t, "sweep.axis violates: each axis needs 'parameter'");
    const std::string name(a.key());
    axis_origins.emplace_back(name, r_.origin(t));
    if ((values != nullptr) == have_range)
      r_.fail(t, "sweep.axis '" + name + "' violates: give either 'values' or start/stop/count");
    if (have_range && a.course_kind)
      r_.fail(t,
              "sweep.axis 'course.kind' violates: a list of courses gives 'values' (names), "
              "not start/stop/count");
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

  // One [[course.segment]]: length_ft (required), name (default "segment_<n>", n from 1),
  // curvature_start_per_ft (default 0), curvature_end_per_ft (default: the start's, an arc). Its
  // table's origin is that of the key "course.segment[<n>]".
  void segment(Config& c, const toml::table& t) {
    engine::CourseSegment s;
    bool have_length = false, have_end = false;
    const std::string n = std::to_string(c.course.segments.size() + 1);
    for (const auto& [k, v] : t) {
      const std::string key = "course.segment." + std::string(k.str());
      if (k == "name") {
        s.name = r_.string(v, key);
      } else if (k == "length_ft") {
        s.length_ft = r_.finite_number(v, key), have_length = true;
      } else if (k == "curvature_start_per_ft") {
        s.curvature_start_per_ft = r_.finite_number(v, key);
      } else if (k == "curvature_end_per_ft") {
        s.curvature_end_per_ft = r_.finite_number(v, key), have_end = true;
      } else {
        r_.unknown_key(v, key,
                       {"name", "length_ft", "curvature_start_per_ft", "curvature_end_per_ft"});
      }
    }
    if (!have_length)
      r_.fail(t, "course.segment violates: each segment needs 'length_ft' (segment " + n + ")");
    if (!have_end) s.curvature_end_per_ft = s.curvature_start_per_ft;
    if (s.name.empty()) s.name = "segment_" + n;
    c.course.segments.push_back(std::move(s));
    c.origin["course.segment[" + n + "]"] = r_.origin(t);
  }

  // One [[sensitivity.input]]: parameter (a numeric vehicle.* or gust.* key), low < high.
  SensitivityInput input(const Config& c, const toml::table& t) {
    SensitivityInput in;
    bool have_low = false, have_high = false;
    for (const auto& [k, v] : t) {
      const std::string key = "sensitivity.input." + std::string(k.str());
      if (k == "parameter") {
        const std::string name = r_.string(v, key);
        const std::optional<Param> p = find_param(name);
        if (!p || (p->section() != "vehicle" && p->section() != "gust"))
          r_.fail(v, key + " = \"" + name +
                         "\" violates: a numeric vehicle.* or gust.* configuration key");
        in.parameter = *p;
      } else if (k == "low") {
        in.low = r_.finite_number(v, key), have_low = true;
      } else if (k == "high") {
        in.high = r_.finite_number(v, key), have_high = true;
      } else {
        r_.unknown_key(v, key, {"parameter", "low", "high"});
      }
    }
    if (!in.parameter) r_.fail(t, "sensitivity.input violates: each input needs 'parameter'");
    const std::string name(in.parameter.key());
    if (!have_low || !have_high)
      r_.fail(t, "sensitivity.input '" + name + "' violates: needs 'low' and 'high'");
    if (!(in.low < in.high))
      r_.fail(t, "sensitivity.input '" + name + "' low = " + support::shortest(in.low) +
                     ", high = " + support::shortest(in.high) + " violates low < high");
    for (const auto& other : c.sensitivity.inputs)
      if (other.parameter == in.parameter)
        r_.fail(t, "sensitivity.input '" + name + "' violates: each parameter at most once");
    in.origin = r_.origin(t);
    return in;
  }

  NodeReader r_;
};

}  // namespace

Config parse_config(std::string_view text, std::string_view source) {
  const toml::table t = support::parse_toml(text, source);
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
  Config c = parse_config(ss.str(), path);
  try {
    if (study_has_course_kind(c, CourseKind::kOpenDrive)) {
      load_course_files(c, std::filesystem::path(path).parent_path().string());
      validate(c);  // the road against the window
    }
  } catch (const KeyViolation& e) {
    throw std::invalid_argument(located(c, e));
  }
  return c;
}

}  // namespace drivepop::analysis
