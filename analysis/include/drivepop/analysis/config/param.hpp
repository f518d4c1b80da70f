#pragma once
// A numeric configuration key resolved once, where it enters (a [[sweep.axis]] or
// [[sensitivity.input]] table, `--boundary KEY`, a caller of the library): an index into the key
// registry, with the key's units and the section that owns it. Setting or reading a value through
// a handle looks nothing up by name; the dotted key is kept for messages and files.

#include <cstddef>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

namespace drivepop::analysis {

struct Config;

class Param {
 public:
  // No key: what a table holds before its `parameter` is read (`!p`); every accessor below but
  // operator bool throws std::logic_error on it.
  Param() = default;

  std::size_t index() const;       // the key's place in the registry (to_toml's order)
  std::string_view key() const;    // "vehicle.gain_scale"
  std::string_view units() const;  // "1"
  // The section that owns the key and the key's name in it: "vehicle" and "gain_scale".
  std::string_view section() const;
  std::string_view name() const;

  double get(const Config& c) const;
  void set(Config& c, double value) const;

  explicit operator bool() const noexcept { return index_ != kNone; }
  // A handle reads as its key, in messages and in the files that store the key.
  operator std::string_view() const { return key(); }  // NOLINT(google-explicit-constructor)
  friend bool operator==(const Param& a, const Param& b) noexcept = default;

 private:
  friend std::optional<Param> find_param(std::string_view key);
  friend std::vector<Param> params();
  explicit Param(std::size_t index) : index_(index) {}
  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::size_t index_ = kNone;
};

// The handle of a numeric key, or nullopt when `key` is not one.
std::optional<Param> find_param(std::string_view key);
// The handle of a numeric key; throws std::invalid_argument "unknown numeric key '<key>'".
Param resolve_param(std::string_view key);
// Every numeric key, in the registry's order.
std::vector<Param> params();

}  // namespace drivepop::analysis
