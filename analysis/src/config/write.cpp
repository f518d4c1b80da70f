// Writing a configuration as TOML: every key that acts, defaults included, in the registry's
// order, so that the text reads back to the same Config.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "drivepop/support/toml_writer.hpp"
#include "keys.hpp"

namespace drivepop::analysis {

std::string toml_quote(std::string_view s) {
  return support::toml_string(s);
}

namespace config_detail {

std::string toml_number(double v) {
  // "-0" would read back as the TOML integer 0, i.e. +0.0 (a configuration fuzzer finding:
  // warmup_s = -0.0 did not round-trip); toml_digits17 writes a negative zero as a float.
  return support::toml_digits17(v);
}

std::string toml_list(const std::vector<std::string>& v) {
  std::vector<std::string> quoted;
  quoted.reserve(v.size());
  for (const auto& s : v) quoted.push_back(support::toml_string(s));
  return support::toml_array(quoted);
}

}  // namespace config_detail

using config_detail::find_setting;
using config_detail::registry;
using config_detail::settings;

std::string to_toml(const Config& c) {
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> sections;
  auto put = [&](std::string_view key, std::string value) {
    const auto dot = key.find('.');
    sections[std::string(key.substr(0, dot))].emplace_back(std::string(key.substr(dot + 1)),
                                                           std::move(value));
  };
  for (const auto& k : registry())
    if (key_is_active(c, k.key))
      put(k.key, config_detail::toml_number(k.ref(const_cast<Config&>(c))));
  for (const auto& k : settings())
    if (k.key != "seed" && key_is_active(c, k.key) &&
        !(k.key == "course.kind" && c.course.kind == CourseKind::kStraight))
      put(k.key, k.write(c));  // the straight road writes no [course] (files as before courses)
  support::TomlWriter w({.numbers = support::TomlNumbers::kDigits17});
  w.comment("drivepop configuration (every key that acts, defaults included)");
  w.value("seed", find_setting("seed")->write(c));
  for (const auto& [name, kv] : sections) {
    w.table(name);
    for (const auto& [k, v] : kv) w.value(k, v);
  }
  for (const auto& a : c.sweep_axes) {
    w.array_table("sweep.axis").string("parameter", a.key());
    if (!a.course_kind) {
      w.numbers("values", a.values);
      continue;
    }
    std::vector<std::string> names;
    for (const CourseKind k : a.kinds) names.emplace_back(to_string(k));
    w.strings("values", names);
  }
  for (const auto& s : c.course.segments)
    w.array_table("course.segment")
        .string("name", s.name)
        .number("length_ft", s.length_ft)
        .number("curvature_start_per_ft", s.curvature_start_per_ft)
        .number("curvature_end_per_ft", s.curvature_end_per_ft);
  for (const auto& in : c.sensitivity.inputs)
    w.array_table("sensitivity.input")
        .string("parameter", in.parameter.key())
        .number("low", in.low)
        .number("high", in.high);
  return w.text();
}

}  // namespace drivepop::analysis
