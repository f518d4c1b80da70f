#pragma once
// The typed TOML reader every file of drivepop is read with (configurations, population model
// files): a TOML value as the type its key needs, each refusal naming where the value was
// written. The wordings, one each:
//
//   <source>:<line>:<column>: TOML syntax error: <what toml++ says>   (parse_toml)
//   <source>:<line>: <key> = <value> violates <rule>                  (a value: its type, its rule)
//   <source>:<line>: <key>: <why>                                     (a key: missing, or
//                                                                      unknown here)
//
// An unknown key reads "<key>: unknown key (allowed here: <the table's keys>)" wherever it is
// refused (only_keys, unknown_key).
//
// <line> is the line of the value (of the table, for a missing key), left out when toml++ knows
// none; <value> is the value as written (a string quoted, "(table)" or "(array)" for those).
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

namespace drivepop::support {

// The document of `text`; a syntax error becomes std::invalid_argument in the wording above.
toml::table parse_toml(std::string_view text, std::string_view source);

class TomlReader {
 public:
  explicit TomlReader(std::string_view source) : source_(source) {}

  const std::string& source() const { return source_; }

  // "<source>:<line>" of a value, "<source>" when its line is unknown.
  std::string origin(const toml::node& n) const;
  // The value as a refusal shows it: a string quoted, "(table)", "(array)", else as written.
  static std::string describe(const toml::node& n);

  // std::invalid_argument("<origin>: <message>").
  [[noreturn]] void fail(const toml::node& n, std::string_view message) const;
  // "<origin>: <key> = <value> violates <rule>".
  [[noreturn]] void violates(const toml::node& n, std::string_view key,
                             std::string_view rule) const;
  // "<origin>: <key>: unknown key (allowed here: a, b)", `allowed` the keys of its table.
  [[noreturn]] void unknown_key(const toml::node& n, std::string_view key,
                                const std::vector<std::string>& allowed) const;

  // A value as a type; anything else is refused as "violates type <number|integer|...>".
  double number(const toml::node& n, std::string_view key) const;         // an integer or a float
  double finite_number(const toml::node& n, std::string_view key) const;  // "violates finite value"
  std::int64_t integer(const toml::node& n, std::string_view key) const;
  std::int64_t integer(const toml::node& n, std::string_view key,
                       std::int64_t min) const;  // "violates <key> >= <min>"
  bool boolean(const toml::node& n, std::string_view key) const;
  std::string string(const toml::node& n, std::string_view key) const;
  const toml::table& table(const toml::node& n, std::string_view key) const;
  const toml::array& array(const toml::node& n, std::string_view key) const;
  std::vector<double> numbers(const toml::node& n, std::string_view key) const;
  std::vector<std::string> strings(const toml::node& n, std::string_view key) const;

  // A string among `allowed` ("violates one of "a" "b"").
  std::string choice(const toml::node& n, std::string_view key,
                     std::initializer_list<std::string_view> allowed) const;
  std::string choice(const toml::node& n, std::string_view key,
                     const std::vector<std::string_view>& allowed) const;
  // A non-empty array of distinct strings, each among `allowed`.
  std::vector<std::string> choices(const toml::node& n, std::string_view key,
                                   const std::vector<std::string_view>& allowed) const;

  // The key `key` of table `t` named `path` ("" at the top); refused, at the table's line, as
  // "<path>.<key>: missing key" when absent.
  const toml::node& required(const toml::table& t, std::string_view path,
                             std::string_view key) const;
  // Refuses a key of table `t` outside `allowed`: "<path>.<key>: unknown key (allowed here: a,
  // b)", or "<path>.<key>: <why>" when `why` is given.
  void only_keys(const toml::table& t, std::string_view path,
                 const std::vector<std::string>& allowed, std::string_view why = {}) const;

 private:
  std::string source_;
};

// A table whose keys are all required (a file written by drivepop, such as a population model):
// each getter reads the key `key` of the table as the type it names, refusing a missing key and a
// value of another type in the wordings above, the key named in full ("<path>.<key>").
class TomlTable {
 public:
  TomlTable(const TomlReader& reader, const toml::table& table, std::string path)
      : r_(&reader), t_(&table), path_(std::move(path)) {}

  const toml::table& get() const { return *t_; }
  const std::string& path() const { return path_; }
  const TomlReader& reader() const { return *r_; }
  std::string key(std::string_view key) const;  // "<path>.<key>"

  const toml::node* find(std::string_view key) const { return t_->get(key); }
  const toml::node& node(std::string_view key) const;
  double number(std::string_view key) const;
  std::int64_t integer(std::string_view key) const;
  std::int64_t integer(std::string_view key, std::int64_t min) const;
  bool boolean(std::string_view key) const;
  std::string string(std::string_view key) const;
  std::vector<std::string> strings(std::string_view key) const;
  std::vector<double> numbers(std::string_view key) const;
  // `size` numbers ("<path>.<key>: has 3 elements, expected 2" otherwise).
  std::vector<double> numbers(std::string_view key, std::size_t size) const;
  TomlTable table(std::string_view key) const;

  void only_keys(const std::vector<std::string>& allowed, std::string_view why = {}) const;
  // "<origin>: <path>.<key>: <why>", at the key's value (the table's line if it is absent).
  [[noreturn]] void fail(std::string_view key, std::string_view why) const;
  // "<origin>: <path>: <why>", at the table.
  [[noreturn]] void fail_table(std::string_view why) const;

 private:
  const TomlReader* r_;
  const toml::table* t_;
  std::string path_;
};

// "<path>.<key>", or "<key>" at the top (path "").
std::string toml_key(std::string_view path, std::string_view key);

}  // namespace drivepop::support
