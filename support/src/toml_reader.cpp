#include "drivepop/support/toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace drivepop::support {
namespace {

std::string one_of(const auto& allowed) {
  std::string rule = "one of";
  for (std::string_view a : allowed) rule += " \"" + std::string(a) + "\"";
  return rule;
}

}  // namespace

toml::table parse_toml(std::string_view text, std::string_view source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": TOML syntax error: " << e.description();
    throw std::invalid_argument(os.str());
  }
}

std::string toml_key(std::string_view path, std::string_view key) {
  return path.empty() ? std::string(key) : std::string(path) + "." + std::string(key);
}

// ---------- TomlReader ----------

std::string TomlReader::origin(const toml::node& n) const {
  const auto line = n.source().begin.line;
  return line > 0 ? source_ + ":" + std::to_string(line) : source_;
}

std::string TomlReader::describe(const toml::node& n) {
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

void TomlReader::fail(const toml::node& n, std::string_view message) const {
  throw std::invalid_argument(origin(n) + ": " + std::string(message));
}

void TomlReader::violates(const toml::node& n, std::string_view key, std::string_view rule) const {
  fail(n, std::string(key) + " = " + describe(n) + " violates " + std::string(rule));
}

void TomlReader::unknown_key(const toml::node& n, std::string_view key,
                             const std::vector<std::string>& allowed) const {
  std::string text = std::string(key) + ": unknown key (allowed here: ";
  for (std::size_t i = 0; i < allowed.size(); ++i) text += (i ? ", " : "") + allowed[i];
  fail(n, text + ")");
}

double TomlReader::number(const toml::node& n, std::string_view key) const {
  if (auto i = n.as_integer()) return static_cast<double>(i->get());
  if (auto f = n.as_floating_point()) return f->get();
  violates(n, key, "type number");
}

double TomlReader::finite_number(const toml::node& n, std::string_view key) const {
  const double v = number(n, key);
  if (!std::isfinite(v)) violates(n, key, "finite value");
  return v;
}

std::int64_t TomlReader::integer(const toml::node& n, std::string_view key) const {
  auto i = n.as_integer();
  if (!i) violates(n, key, "type integer");
  return i->get();
}

std::int64_t TomlReader::integer(const toml::node& n, std::string_view key,
                                 std::int64_t min) const {
  const std::int64_t v = integer(n, key);
  if (v < min) violates(n, key, std::string(key) + " >= " + std::to_string(min));
  return v;
}

bool TomlReader::boolean(const toml::node& n, std::string_view key) const {
  auto b = n.as_boolean();
  if (!b) violates(n, key, "type boolean");
  return b->get();
}

std::string TomlReader::string(const toml::node& n, std::string_view key) const {
  auto s = n.as_string();
  if (!s) violates(n, key, "type string");
  return s->get();
}

const toml::table& TomlReader::table(const toml::node& n, std::string_view key) const {
  auto t = n.as_table();
  if (!t) violates(n, key, "type table");
  return *t;
}

const toml::array& TomlReader::array(const toml::node& n, std::string_view key) const {
  auto a = n.as_array();
  if (!a) violates(n, key, "type array");
  return *a;
}

std::vector<double> TomlReader::numbers(const toml::node& n, std::string_view key) const {
  std::vector<double> out;
  for (const auto& e : array(n, key)) out.push_back(number(e, key));
  return out;
}

std::vector<std::string> TomlReader::strings(const toml::node& n, std::string_view key) const {
  std::vector<std::string> out;
  for (const auto& e : array(n, key)) out.push_back(string(e, key));
  return out;
}

std::string TomlReader::choice(const toml::node& n, std::string_view key,
                               std::initializer_list<std::string_view> allowed) const {
  std::string s = string(n, key);
  if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
    violates(n, key, one_of(allowed));
  return s;
}

std::string TomlReader::choice(const toml::node& n, std::string_view key,
                               const std::vector<std::string_view>& allowed) const {
  std::string s = string(n, key);
  if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
    violates(n, key, one_of(allowed));
  return s;
}

std::vector<std::string> TomlReader::choices(const toml::node& n, std::string_view key,
                                             const std::vector<std::string_view>& allowed) const {
  auto arr = n.as_array();
  if (!arr || arr->empty()) violates(n, key, "non-empty array");
  std::vector<std::string> out;
  for (const auto& e : *arr) {
    std::string v = string(e, key);
    if (std::find(allowed.begin(), allowed.end(), v) == allowed.end())
      violates(e, key, one_of(allowed));
    if (std::find(out.begin(), out.end(), v) != out.end())
      fail(e, std::string(key) + " = " + describe(e) + " violates: each name at most once");
    out.push_back(std::move(v));
  }
  return out;
}

const toml::node& TomlReader::required(const toml::table& t, std::string_view path,
                                       std::string_view key) const {
  const toml::node* n = t.get(key);
  if (!n) fail(t, toml_key(path, key) + ": missing key");
  return *n;
}

void TomlReader::only_keys(const toml::table& t, std::string_view path,
                           const std::vector<std::string>& allowed, std::string_view why) const {
  for (auto&& [k, v] : t) {
    if (std::find(allowed.begin(), allowed.end(), k.str()) != allowed.end()) continue;
    if (why.empty()) unknown_key(v, toml_key(path, k.str()), allowed);
    fail(v, toml_key(path, k.str()) + ": " + std::string(why));
  }
}

// ---------- TomlTable ----------

std::string TomlTable::key(std::string_view key) const {
  return toml_key(path_, key);
}

const toml::node& TomlTable::node(std::string_view key) const {
  return r_->required(*t_, path_, key);
}

double TomlTable::number(std::string_view k) const {
  return r_->number(node(k), key(k));
}

std::int64_t TomlTable::integer(std::string_view k) const {
  return r_->integer(node(k), key(k));
}

std::int64_t TomlTable::integer(std::string_view k, std::int64_t min) const {
  return r_->integer(node(k), key(k), min);
}

bool TomlTable::boolean(std::string_view k) const {
  return r_->boolean(node(k), key(k));
}

std::string TomlTable::string(std::string_view k) const {
  return r_->string(node(k), key(k));
}

std::vector<std::string> TomlTable::strings(std::string_view k) const {
  return r_->strings(node(k), key(k));
}

std::vector<double> TomlTable::numbers(std::string_view k) const {
  return r_->numbers(node(k), key(k));
}

std::vector<double> TomlTable::numbers(std::string_view k, std::size_t size) const {
  const toml::array& a = r_->array(node(k), key(k));
  if (a.size() != size)
    fail(k, "has " + std::to_string(a.size()) + " elements, expected " + std::to_string(size));
  return r_->numbers(a, key(k));
}

TomlTable TomlTable::table(std::string_view k) const {
  return TomlTable(*r_, r_->table(node(k), key(k)), key(k));
}

void TomlTable::only_keys(const std::vector<std::string>& allowed, std::string_view why) const {
  r_->only_keys(*t_, path_, allowed, why);
}

void TomlTable::fail(std::string_view k, std::string_view why) const {
  const toml::node* n = t_->get(k);
  r_->fail(n ? *n : *t_, key(k) + ": " + std::string(why));
}

void TomlTable::fail_table(std::string_view why) const {
  r_->fail(*t_, path_ + ": " + std::string(why));
}

}  // namespace drivepop::support
