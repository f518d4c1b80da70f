#pragma once
// The study configuration (TOML, docs/guide/configuration.md): a plain struct with defaults, loaded
// and saved through one key registry, so every key is documented once, unknown keys are rejected by
// name, and a sweep can set any numeric key by its dotted name.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/analysis/config/course.hpp"
#include "drivepop/analysis/config/key_violation.hpp"
#include "drivepop/analysis/config/param.hpp"
#include "drivepop/analysis/config/vehicle.hpp"
#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/vehicle.hpp"
#include "drivepop/population/sampler.hpp"

namespace drivepop::analysis {

// population.source: the ten subjects' fitted model ("fit") or a driver file ("file").
enum class PopulationSource { kFit, kFile };
std::string_view to_string(PopulationSource s);
// sweep.combine: every combination of the axes' values ("factorial") or their i-th values
// ("zip").
enum class SweepCombine { kFactorial, kZip };
std::string_view to_string(SweepCombine c);

struct PopulationConfig {
  PopulationSource source = PopulationSource::kFit;
  std::string file;  // driver CSV when source = "file"
  std::int64_t n = 1000;
  population::SampleMethod method =
      population::SampleMethod::kMonteCarlo;  // "mc" | "lhs" | "sobol"
  std::string adaptation = "fixed";  // a rule's name, checked by the study (study/adaptation.hpp)
};

struct SweepAxis {
  Param parameter;             // a numeric key, e.g. vehicle.speed_ft_per_s
  std::vector<double> values;  // listed, or expanded from {start, stop, count}
  // A list of courses instead: the axis of course.kind (`parameter` none), its values read as
  // kinds where they enter (the TOML reader refuses any other name) and typed afterwards.
  bool course_kind = false;
  std::vector<CourseKind> kinds = {};

  // The axis's key ("course.kind" for a list of courses), for messages and files.
  std::string_view key() const { return course_kind ? kCourseKindKey : parameter.key(); }
  // How many values it has (values or kinds).
  std::size_t size() const { return course_kind ? kinds.size() : values.size(); }
  // Value i as text: a number's 6 significant digits, a kind's name.
  std::string text(std::size_t i) const;
};

// The course kinds a study's variants drive: a course.kind axis's, else the configuration's.
std::vector<CourseKind> study_course_kinds(const Config& c);
// Whether some variant of c drives a course of kind k.
bool study_has_course_kind(const Config& c, CourseKind k);

// A study's simulation options: the engine's, but float state by default (simulation.precision;
// docs/guide/configuration.md says why).
inline engine::SimulationOptions study_simulation_defaults() {
  engine::SimulationOptions o;
  o.precision = engine::Precision::kFloat;
  return o;
}

// A vehicle or gust input of a sensitivity study: uniform on [low, high], independent of the
// drivers ([[sensitivity.input]]).
struct SensitivityInput {
  Param parameter;  // a numeric vehicle.* or gust.* key that acts
  double low = 0.0, high = 0.0;
  std::string origin;  // "<file>:<line>" of its table, for messages
};

// The names [sensitivity] accepts: outputs and driver inputs.
std::vector<std::string_view> sensitivity_output_names();
std::vector<std::string_view> sensitivity_driver_names();

// The [sensitivity] section (docs/guide/configuration.md, docs/science/sensitivity.md): what
// `drivepop sensitivity` estimates and how long it runs. Written back by to_toml only when the
// configuration has the section (`given`).
struct SensitivityConfig {
  bool given = false;
  // Outputs, /runs dataset names ("sdlp", "lane_exceed_frac", "ms_steer", ...) or the
  // stability columns "lin_max_real", "phase_margin_deg", "gain_margin_db", "delay_margin_s".
  std::vector<std::string> outputs = {"sdlp", "lane_exceed_frac", "ms_steer", "lin_max_real",
                                      "phase_margin_deg"};
  // Driver inputs: population parameters (engine::kDriverColumns names other than tau); the
  // others are held at their marginal medians.
  std::vector<std::string> drivers = {"k_y", "k_psi", "y0", "psi0", "ms_delta_h", "ms_y_m"};
  std::vector<SensitivityInput> inputs;
  std::int64_t permutations = 100;      // random orders per batch
  std::int64_t outer = 1;               // complement points per conditional variance
  std::int64_t inner = 3;               // conditional points per complement point
  std::int64_t variance_samples = 500;  // independent points per batch (output variance)
  std::int64_t sobol_samples = 200;     // Sobol rows per batch (N: N (d + 2) evaluations)
  std::int64_t replicates = 2;          // runs per evaluation (their mean; noise variance)
  double target_width = 0.05;           // every 95 % interval of a normalised index narrower
  std::int64_t max_runs = 200000;       // closed-loop runs (all evaluations x replicates)
  std::int64_t bootstrap = 200;         // resamples per interval
};

struct Config {
  std::uint64_t seed = 1;
  engine::SimulationOptions simulation = study_simulation_defaults();
  std::int64_t replicates = 1;
  VehicleConfig vehicle;
  engine::Environment environment;  // its course: make_environment(config) builds it
  CourseConfig course;
  PopulationConfig population;
  std::vector<SweepAxis> sweep_axes;
  SweepCombine sweep_combine = SweepCombine::kFactorial;
  SensitivityConfig sensitivity;
  // simulation.allow_coarse_dt: run although dt_s exceeds a tenth of the loop's fastest time
  // constant (study::check_time_step).
  bool allow_coarse_dt = false;

  // Provenance, for messages: where each explicitly given key came from, "<file>:<line>" or a
  // command-line option ("--duration"); keys at their defaults are absent. `source` names the
  // configuration file (empty: built in).
  std::map<std::string, std::string, std::less<>> origin;
  std::string source;
};

// Parses TOML text; `source` names the file in messages ("<source>:<line>: <key> = <value>
// violates <rule>", "<source>:<line>: <key>: unknown key (allowed here: ...)",
// support/toml_reader.hpp). Throws
// std::invalid_argument.
Config parse_config(std::string_view toml_text, std::string_view source);
Config load_config(const std::string& path);

// The whole configuration, every key with its value, as TOML (what results files store).
std::string to_toml(const Config& c);
// A TOML basic string holding `s` exactly: quote, backslash and control characters escaped (TOML
// 1.0 forbids them raw); everything else, UTF-8 included, is written as it is
// (support::toml_string).
std::string toml_quote(std::string_view s);

// Numeric keys that a sweep axis may set (their handles: params(), resolve_param()), and the
// units of one by its dotted name (throws on an unknown key).
std::vector<std::string> numeric_keys();
std::string_view numeric_key_units(std::string_view key);
// The other keys (strings, booleans, lists, integers), in to_toml's order.
std::vector<std::string> setting_keys();

// Validates every value; throws std::invalid_argument "<where>: <key> = <value> violates
// <rule>", <where> being the key's origin (file:line or option), else the file. Refuses keys
// given explicitly that do nothing in this configuration (key_is_active); see
// docs/guide/configuration.md "Keys that do nothing".
void validate(const Config& c);

// The key that sets an engine field in c (gust.ms: the key in the unit of c's gust.entry), from
// the registry: how an engine::ParameterError is told in configuration terms.
std::string_view field_key(const Config& c, engine::Field f);
// The key that sets a vehicle model's parameter ("vehicle.gain_scale"; the carson's and the
// bicycle's speed_ft_per_s are both "vehicle.speed_ft_per_s"), from the registry: how an
// engine::VehicleParameterError is told in configuration terms (make_vehicle).
std::string_view vehicle_field_key(engine::VehicleField f);
// The mean square's key in the unit of a gust entry: "gust.ms_deg2", "gust.ms_ft2_per_s4",
// "gust.ms_ft2_per_s2".
std::string_view gust_ms_key(engine::GustEntry e);
// An engine refusal in configuration terms, "<key> = <value> violates <rule>", each field of the
// rule named by its key's name in its section ("ms_deg2 >= 0", "0 < vehicle_width_ft <
// width_ft").
std::string parameter_message(const Config& c, const engine::ParameterError& e);

// Sets a key from the command line: the value, and the option as its origin.
void set_override(Config& c, std::string_view key, double value, std::string_view option);
void set_override_origin(Config& c, std::string_view key, std::string_view option);
// "<file>:<line>", "--option", or the file (or "configuration") when the key was not given.
std::string origin_of(const Config& c, std::string_view key);
// A refusal about a key prefixed with that key's origin: "<origin_of(c, e.key())>: <e.what()>".
std::string located(const Config& c, const KeyViolation& e);

// Whether a key acts in this configuration: vehicle keys of the chosen vehicle.model (and
// vehicle.speed_ft_per_s with any course but the straight road), gust keys of the chosen
// gust.kind, course keys of the chosen course.kind (course_keys), population.file only with
// source = "file", population.n and population.method only with source = "fit". Every other key
// always acts.
bool key_is_active(const Config& c, std::string_view key);
// Why an inactive vehicle.* or gust.* key does nothing in c ("does nothing with gust.kind =
// \"none\"", "not a parameter of vehicle.model = ..."): the rule of the refusal.
std::string inactive_rule(const Config& c, std::string_view key);
// One line per key given explicitly that does nothing but that a user may reasonably leave in
// place (population.n / population.method with source = "file"): warned about, not refused.
std::vector<std::string> config_warnings(const Config& c);

// Every key of the registry with its units and default, as a Markdown table (the generated part
// of docs/guide/configuration.md).
std::string registry_markdown();

// The numeric keys that parameterise the given vehicle model, and their handles.
std::vector<std::string> vehicle_keys(VehicleModel m);
std::vector<Param> vehicle_params(VehicleModel m);

}  // namespace drivepop::analysis
