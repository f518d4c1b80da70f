#pragma once
// The key registry as the reader, the writer and the validation see it (internal to the library):
// every numeric key with its units and field, every other key with how it is read and written.
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/support/toml_reader.hpp"

namespace drivepop::analysis::config_detail {

// The typed TOML reader (support/toml_reader.hpp): a value as its key's type, refusals with
// file:line.
using NodeReader = support::TomlReader;

struct NumericKey {
  std::string_view key;
  std::string_view units;
  std::function<double&(Config&)> ref;
  // The engine's field the key sets, for naming the key in the engine's refusals
  // (engine::ParameterError); none for the vehicle's keys.
  std::optional<engine::Field> field = std::nullopt;
  // The vehicle models' parameters the key sets, for naming the key in the vehicle constructors'
  // refusals (engine::VehicleParameterError): vehicle.speed_ft_per_s sets the carson's and the
  // bicycle's speed, vehicle.k1 the carson's and the double integrator's k1.
  std::vector<engine::VehicleField> vehicle_fields = {};
};

// The numeric keys in to_toml's order (registry.cpp).
const std::vector<NumericKey>& registry();
const NumericKey* find_numeric(std::string_view key);

// A key that is not a plain number: how it is read from TOML and written back by to_toml, in one
// place, so that a key cannot be parsed but not stored (or the other way round). The order is
// to_toml's order within a section.
struct SettingKey {
  std::string_view key;
  std::function<void(const NodeReader&, const toml::node&, const std::string&, Config&)> read;
  std::function<std::string(const Config&)> write;
  std::optional<engine::Field> field = std::nullopt;  // as NumericKey::field
};

// The other keys in to_toml's order within a section (registry.cpp).
const std::vector<SettingKey>& settings();
const SettingKey* find_setting(std::string_view key);

// A value as TOML text (write.cpp): 17 significant digits, a negative zero as "-0.0"; a list of
// strings.
std::string toml_number(double v);
std::string toml_list(const std::vector<std::string>& v);

}  // namespace drivepop::analysis::config_detail
