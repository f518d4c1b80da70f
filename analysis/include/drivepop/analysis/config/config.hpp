#pragma once
// The study configuration (TOML, docs/configuration.md): a plain struct with defaults, loaded and
// saved through one key registry, so every key is documented once, unknown keys are rejected by
// name, and a sweep can set any numeric key by its dotted name.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::analysis {

enum class VehicleModel { kCarson, kBicycle, kDoubleIntegrator };

struct VehicleConfig {
  VehicleModel model = VehicleModel::kCarson;
  double speed_ft_per_s = 80.67;
  engine::CarsonParams carson;    // its speed is taken from speed_ft_per_s
  engine::BicycleParams bicycle;  // its speed is taken from speed_ft_per_s
  engine::DoubleIntegratorParams double_integrator;
};

struct PopulationConfig {
  std::string source = "fit";  // "fit" (the ten subjects) | "file"
  std::string file;            // driver CSV when source = "file"
  std::int64_t n = 1000;
  std::string method = "mc";  // "mc" | "lhs" | "sobol"
  std::string adaptation = "fixed";
};

struct SweepAxis {
  std::string parameter;       // a numeric key, e.g. "vehicle.speed_ft_per_s"
  std::vector<double> values;  // listed, or expanded from {start, stop, count}
};

struct Config {
  std::uint64_t seed = 1;
  engine::SimulationOptions simulation;
  std::int64_t replicates = 1;
  VehicleConfig vehicle;
  engine::Environment environment;
  PopulationConfig population;
  std::vector<SweepAxis> sweep_axes;
  std::string sweep_combine = "factorial";  // "factorial" | "zip"
};

// Parses TOML text; `source` names the file in messages ("<source>:<line>: <key> = <value>
// violates <rule>", "<source>: unknown key 'x'"). Throws std::invalid_argument.
Config parse_config(std::string_view toml_text, std::string_view source);
Config load_config(const std::string& path);

// The whole configuration, every key with its value, as TOML (what results files store).
std::string to_toml(const Config& c);

// Numeric keys that a sweep axis may set, and access to them by dotted name.
std::vector<std::string> numeric_keys();
void set_numeric(Config& c, std::string_view key, double value);  // throws on unknown key
double get_numeric(const Config& c, std::string_view key);
std::string_view numeric_key_units(std::string_view key);

// Validates every value; throws std::invalid_argument "<key> = <value> violates <rule>".
void validate(const Config& c);

engine::Vehicle make_vehicle(const VehicleConfig& v);
// The numeric keys that parameterise the given vehicle model.
std::vector<std::string> vehicle_keys(VehicleModel m);
std::string_view to_string(VehicleModel m);

}  // namespace drivepop::analysis
