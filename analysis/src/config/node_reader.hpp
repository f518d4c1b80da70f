#pragma once
// The configuration's typed TOML reader (internal to the library): one TOML value as the type its
// key needs.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace drivepop::analysis::config_detail {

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

}  // namespace drivepop::analysis::config_detail
