#pragma once
// A study: the base configuration, its variants (the sweep axes expanded), its drivers and the
// folder its relative paths resolve in, resolved once and checked as a whole before any work.
// sweep/, stability/ and sensitivity/ run studies; they stand above this folder and include
// nothing of each other. A command reads: parse options -> resolve_study -> run -> print.
//
// The checks, in order: the configuration (validate), the command's own (a sensitivity
// study's, ResolveOptions::study_checks), the sweep's (the adaptation rule, every axis as a
// grid axis: validate_sweep is validate and these), the caller's pre-flight of the variant
// count, every variant's configuration (expand_variants), the caller's pre-flight, the drivers
// (make_drivers), the caller's second pre-flight, the time-step check (check_time_steps).
// Messages name their origin (file:line, or the option).

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/vehicle.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/sampler.hpp"

namespace drivepop::analysis::study {

// One changed parameter of a variant: an axis's key and the variant's value of it (a numeric
// key's value, or for the axis of course.kind, `param` none, the variant's kind).
struct Delta {
  Param param;
  double value;
  std::optional<CourseKind> kind = std::nullopt;

  std::string_view key() const { return kind ? kCourseKindKey : param.key(); }
  void set(Config& c) const;  // the value into c
  friend bool operator==(const Delta&, const Delta&) = default;
};

// One variant: the parameters it changes from the base configuration (one per axis, in axis
// order; none for the base), its label, and what the runs read, built once from the base with
// the deltas set: the vehicle, the environment and the simulation options. Its whole
// configuration, where one is needed, is apply(base, variant).
struct Variant {
  std::vector<Delta> deltas;
  std::string label;  // e.g. "vehicle.speed_ft_per_s=80.67 vehicle.gain_scale=0.001"
  engine::Vehicle vehicle;
  engine::Environment environment;
  engine::SimulationOptions simulation;
};

// The variant's configuration: the base with the variant's deltas set (in axis order).
Config apply_deltas(const Config& base, const std::vector<Delta>& deltas);
Config apply(const Config& base, const Variant& v);

// Checks a sweep's configuration: validate(base) (which covers sweep.combine and the zipped
// axes' lengths), then that population.adaptation names a rule, every axis key is a numeric
// key that acts in this configuration (a vehicle key of the configured model), no key is
// swept twice, axis values are finite and, in a factorial sweep, distinct (the variants form a
// grid). Throws KeyViolation (config/key_violation.hpp: the axis's key, for its origin)
// "sweep.axis '<key>' violates: <rule>", and validate's refusals located.
void validate_sweep(const Config& base);

// The variants: the full factorial of the axes (last axis fastest) or, with sweep.combine =
// "zip", the i-th value of every axis. No axis: one variant, the base configuration (label
// "base"). Every variant's configuration is validated; the error names the variant's values:
// "sweep variant 3 (vehicle.speed_ft_per_s = -1): vehicle.speed_ft_per_s = -1 violates ...".
std::vector<Variant> expand_variants(const Config& base);
// How many variants expand_variants makes, from the axes alone (nothing allocated): the
// product of the axes' lengths (factorial) or the common length (zip), 1 without an axis.
// Throws KeyViolation naming the axis at which the product exceeds 2^64.
std::size_t variant_count(const Config& base);

// /variants: one parameter per axis (its units from the key registry) and the labels.
Variants variants_table(const Config& base, const std::vector<Variant>& variants);

// The base parameters of a results file of this study: every numeric key of cfg that is not swept
// (its values are in /variants), in the registry's order, with its value and units, then
// simulation.replicates (int64). Left out: a vehicle key of another vehicle model, a course key
// of another course kind (all of them for the straight road) and the gust's mean square under
// another entry's unit.
std::vector<ParameterRow> base_parameters(const Config& cfg);
// The header of a results file of this study: its seed, its TOML text (to_toml), the command line,
// base_parameters(cfg) and the course (make_course: none for the straight road, nor when a sweep
// axis sets a key the course is built from, each variant then driving its own).
ResultsHeader results_header(const Config& cfg, std::string command);
// The same with each variant's course (ResultsHeader::variant_courses) when the variants do not
// share one: what a sweep's file holds.
ResultsHeader results_header(const Config& cfg, const std::vector<Variant>& variants,
                             std::string command);

// The drivers of a study: population.source = "fit" fits the population model to the ten
// subjects of Table 4 (no bootstrap) and samples population.n drivers with population.method
// and the configuration's seed; "file" reads the driver CSV population.file (every row;
// population.n is ignored), a relative name being taken relative to base_dir when given.
std::vector<engine::Driver> make_drivers(const Config& cfg, const std::string& base_dir = "");
// The two halves of make_drivers' "fit" source, for analyses that need them apart: the model
// fitted to Table 4's subjects (the configuration's seed, no bootstrap), and the sampling
// options (population.n, population.method, the seed).
population::PopulationModel population_model(const Config& cfg);
population::SampleOptions sample_options(const Config& cfg);

// The built-in default study of `drivepop sweep` without a configuration (docs/guide/sweeps.md):
// seed 1, 1000 drivers fitted and sampled (mc), the thesis vehicle (carson) at the default
// options, speed_ft_per_s x gain_scale = {0.5, 0.75, 1, 1.25, 1.5} x 80.67 ft/s by
// {0.5, 1, 1.5, 2, 2.5} x the default gain_scale, factorial: 25 variants.
Config default_config();

// The loop's fastest time constant, 1 / max |lambda| over the linear loops (vehicle + driver
// lag) of the given drivers on the configured vehicle, and which driver (index) gives it.
struct TimeConstant {
  double seconds;
  std::size_t driver;
};
TimeConstant fastest_time_constant(const Config& c, const std::vector<engine::Driver>& drivers);
TimeConstant fastest_time_constant(const engine::Vehicle& v,
                                   const std::vector<engine::Driver>& drivers);
// Refuses (std::invalid_argument naming simulation.dt_s's origin, dt and the time constant)
// dt_s > T / 10, unless simulation.allow_coarse_dt = true.
void check_time_step(const Config& c, const std::vector<engine::Driver>& drivers);

struct Study {
  Config config;  // the base configuration (overrides applied)
  std::vector<Variant> variants;
  std::vector<engine::Driver> drivers;
  std::string base_dir;         // relative paths in the configuration are relative to it
  std::string population_file;  // population.file resolved against base_dir, or empty
};

// check_time_step on every variant with every driver: each (variant, driver) pair's loop, on
// the threads (about 1.5 us of CPU a pair).
void check_time_steps(const Study& s);
// Every variant's configuration, apply(s.config, v) in variant order (what the stability
// boundary's functions take).
std::vector<Config> variant_configs(const Study& s);

struct ResolveOptions {
  // Called once the configuration and the variants are checked, before the drivers are drawn
  // (output paths, a size estimate from population.n), then with the drivers.
  std::function<void(const Study&)> before_drivers, with_drivers;
  // Called once the configuration is checked, before the variants are expanded (output paths,
  // a size estimate from variant_count(config), before anything per variant is allocated);
  // the study has its configuration, base_dir and population_file, no variant, no driver.
  std::function<void(const Study&)> before_variants;
  // The command's own checks of the configuration (a sensitivity study's), after validate() and
  // before the sweep's checks of the axes and the adaptation rule; they throw located.
  std::function<void(const Config&)> study_checks;
  // Whether the study draws its drivers (population.n sampled, or population.file read); a
  // sensitivity study samples its own from the population model as it runs.
  bool drivers = true;
  // The time-step check, for studies that simulate (a stability map does not).
  bool time_step = true;
};

// Resolves the study of `config` (its overrides applied; base_dir: where population.file and
// other relative names resolve, "" for the working directory): validation (validate, the
// command's study_checks, the sweep's), the variants, the drivers, the time-step check, in
// that order, every refusal located (a KeyViolation
// prefixed with its key's origin, located()).
Study resolve_study(Config config, std::string base_dir, const ResolveOptions& options = {});

}  // namespace drivepop::analysis::study
