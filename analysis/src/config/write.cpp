// Writing a configuration as TOML: every key that acts, defaults included, in the registry's
// order, so that the text reads back to the same Config.
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "drivepop/support/format.hpp"
#include "keys.hpp"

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

namespace config_detail {

std::string toml_number(double v) {
  // "-0" would read back as the TOML integer 0, i.e. +0.0 (a configuration fuzzer finding:
  // warmup_s = -0.0 did not round-trip); a negative zero is written as a float.
  if (v == 0.0 && std::signbit(v)) return "-0.0";
  return support::digits(v, 17);
}

std::string toml_list(const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + toml_quote(v[i]);
  return out + "]";
}

}  // namespace config_detail

using config_detail::find_setting;
using config_detail::registry;
using config_detail::settings;
using config_detail::toml_number;

std::string to_toml(const Config& c) {
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> sections;
  auto put = [&](std::string_view key, std::string value) {
    const auto dot = key.find('.');
    sections[std::string(key.substr(0, dot))].emplace_back(std::string(key.substr(dot + 1)),
                                                           std::move(value));
  };
  for (const auto& k : registry())
    if (key_is_active(c, k.key)) put(k.key, toml_number(k.ref(const_cast<Config&>(c))));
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
    os << "\n[[sweep.axis]]\nparameter = " << toml_quote(a.parameter.key()) << "\nvalues = [";
    for (std::size_t i = 0; i < a.values.size(); ++i)
      os << (i ? ", " : "") << toml_number(a.values[i]);
    os << "]\n";
  }
  for (const auto& in : c.sensitivity.inputs)
    os << "\n[[sensitivity.input]]\nparameter = " << toml_quote(in.parameter.key())
       << "\nlow = " << toml_number(in.low) << "\nhigh = " << toml_number(in.high) << "\n";
  return os.str();
}

}  // namespace drivepop::analysis
