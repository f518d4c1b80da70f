// The key registry: every configuration key once, with its units, its field and how it is read
// and written; the key lists and names the rest of the library asks for.
#include <stdexcept>
#include <utility>

#include "drivepop/engine/measure_catalogue.hpp"
#include "keys.hpp"

namespace drivepop::analysis::config_detail {

namespace {

// A vehicle key: it sets the models' parameters `fields` (NumericKey::vehicle_fields).
NumericKey vehicle_key(std::string_view key, std::string_view units,
                       std::function<double&(Config&)> ref,
                       std::vector<engine::VehicleField> fields) {
  return {key, units, std::move(ref), std::nullopt, std::move(fields)};
}

// [course]'s numeric keys (config/course.hpp), after the others.
std::vector<NumericKey> course_numeric_keys() {
  return {
      {"course.lead_in_ft", "ft", [](Config& c) -> double& { return c.course.lead_in_ft; }},
      {"course.radius_ft", "ft", [](Config& c) -> double& { return c.course.radius_ft; }},
      {"course.arc_length_ft", "ft", [](Config& c) -> double& { return c.course.arc_length_ft; }},
      {"course.entry_length_ft", "ft",
       [](Config& c) -> double& { return c.course.entry_length_ft; }},
      {"course.exit_length_ft", "ft", [](Config& c) -> double& { return c.course.exit_length_ft; }},
      {"course.run_out_ft", "ft", [](Config& c) -> double& { return c.course.run_out_ft; }},
      {"course.iso_offset_ft", "ft", [](Config& c) -> double& { return c.course.iso_offset_ft; }},
  };
}

std::vector<NumericKey> base_numeric_keys() {
  using V = engine::VehicleField;
  return {
      {"simulation.dt_s", "s", [](Config& c) -> double& { return c.simulation.dt_s; },
       engine::Field::kDtS},
      {"simulation.warmup_s", "s", [](Config& c) -> double& { return c.simulation.warmup_s; },
       engine::Field::kWarmupS},
      {"simulation.duration_s", "s", [](Config& c) -> double& { return c.simulation.duration_s; },
       engine::Field::kDurationS},
      {"simulation.divergence_bound_ft", "ft",
       [](Config& c) -> double& { return c.simulation.divergence_bound_ft; },
       engine::Field::kDivergenceBoundFt},
      vehicle_key("vehicle.speed_ft_per_s", "ft/s",
                  [](Config& c) -> double& { return c.vehicle.speed_ft_per_s; },
                  {V::kCarsonSpeedFtPerS, V::kBicycleSpeedFtPerS, V::kDoubleIntegratorSpeedFtPerS}),
      vehicle_key("vehicle.gain_scale", "1",
                  [](Config& c) -> double& { return c.vehicle.carson.gain_scale; },
                  {V::kCarsonGainScale}),
      vehicle_key("vehicle.a", "1/s", [](Config& c) -> double& { return c.vehicle.carson.a; },
                  {V::kCarsonA}),
      vehicle_key("vehicle.b", "1/s", [](Config& c) -> double& { return c.vehicle.carson.b; },
                  {V::kCarsonB}),
      vehicle_key("vehicle.c", "1/s^2", [](Config& c) -> double& { return c.vehicle.carson.c; },
                  {V::kCarsonC}),
      vehicle_key("vehicle.k1", "deg/(ft/s)",
                  [](Config& c) -> double& { return c.vehicle.carson.k1; },
                  {V::kCarsonK1, V::kDoubleIntegratorK1}),
      vehicle_key(
          "vehicle.k_ft_per_s2_per_deg", "ft/s^2/deg",
          [](Config& c) -> double& { return c.vehicle.double_integrator.k_ft_per_s2_per_deg; },
          {V::kDoubleIntegratorK}),
      vehicle_key("vehicle.mass_kg", "kg",
                  [](Config& c) -> double& { return c.vehicle.bicycle.mass_kg; },
                  {V::kBicycleMassKg}),
      vehicle_key("vehicle.yaw_inertia_kg_m2", "kg m^2",
                  [](Config& c) -> double& { return c.vehicle.bicycle.yaw_inertia_kg_m2; },
                  {V::kBicycleYawInertiaKgM2}),
      vehicle_key("vehicle.front_axle_m", "m",
                  [](Config& c) -> double& { return c.vehicle.bicycle.front_axle_m; },
                  {V::kBicycleFrontAxleM}),
      vehicle_key("vehicle.rear_axle_m", "m",
                  [](Config& c) -> double& { return c.vehicle.bicycle.rear_axle_m; },
                  {V::kBicycleRearAxleM}),
      vehicle_key("vehicle.cornering_front_n_per_rad", "N/rad",
                  [](Config& c) -> double& { return c.vehicle.bicycle.cornering_front_n_per_rad; },
                  {V::kBicycleCorneringFrontNPerRad}),
      vehicle_key("vehicle.cornering_rear_n_per_rad", "N/rad",
                  [](Config& c) -> double& { return c.vehicle.bicycle.cornering_rear_n_per_rad; },
                  {V::kBicycleCorneringRearNPerRad}),
      vehicle_key("vehicle.steering_ratio", "1",
                  [](Config& c) -> double& { return c.vehicle.bicycle.steering_ratio; },
                  {V::kBicycleSteeringRatio}),
      // One mean square, in the unit of gust.entry: the key that names it acts (key_is_active).
      {"gust.ms_deg2", "deg^2", [](Config& c) -> double& { return c.environment.gust.ms; },
       engine::Field::kGustMs},
      {"gust.ms_ft2_per_s4", "ft^2/s^4", [](Config& c) -> double& { return c.environment.gust.ms; },
       engine::Field::kGustMs},
      {"gust.ms_ft2_per_s2", "ft^2/s^2", [](Config& c) -> double& { return c.environment.gust.ms; },
       engine::Field::kGustMs},
      {"gust.damping", "1", [](Config& c) -> double& { return c.environment.gust.damping; },
       engine::Field::kGustDamping},
      {"gust.corner_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.gust.corner_rad_per_s; },
       engine::Field::kGustCornerRadPerS},
      {"gust.step_deg", "deg", [](Config& c) -> double& { return c.environment.gust.step_deg; },
       engine::Field::kGustStepDeg},
      {"gust.step_time_s", "s", [](Config& c) -> double& { return c.environment.gust.step_time_s; },
       engine::Field::kGustStepTimeS},
      {"gust.sine_amplitude_deg", "deg",
       [](Config& c) -> double& { return c.environment.gust.sine_amplitude_deg; },
       engine::Field::kGustSineAmplitudeDeg},
      {"gust.sine_freq_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.gust.sine_freq_rad_per_s; },
       engine::Field::kGustSineFreqRadPerS},
      {"make_work.low_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.make_work.low_rad_per_s; },
       engine::Field::kMakeWorkLowRadPerS},
      {"make_work.high_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.make_work.high_rad_per_s; },
       engine::Field::kMakeWorkHighRadPerS},
      {"reference_drift.corner_rad_per_s", "rad/s",
       [](Config& c) -> double& { return c.environment.drift.corner_rad_per_s; },
       engine::Field::kDriftCornerRadPerS},
      {"anticipation.gain", "1",
       [](Config& c) -> double& { return c.environment.anticipation.gain; },
       engine::Field::kAnticipationGain},
      {"anticipation.preview_s", "s",
       [](Config& c) -> double& { return c.environment.anticipation.preview_s; },
       engine::Field::kAnticipationPreviewS},
      {"lane.margin_ft", "ft", [](Config& c) -> double& { return c.simulation.lane_margin_ft; },
       engine::Field::kLaneMarginFt},
      {"lane.width_ft", "ft", [](Config& c) -> double& { return c.simulation.lane_width_ft; },
       engine::Field::kLaneWidthFt},
      {"lane.vehicle_width_ft", "ft",
       [](Config& c) -> double& { return c.simulation.vehicle_width_ft; },
       engine::Field::kVehicleWidthFt},
      {"measures.reversal_gap_deg", "deg",
       [](Config& c) -> double& { return c.simulation.reversal_gap_deg; },
       engine::Field::kReversalGapDeg},
      {"measures.reversal_lowpass_hz", "Hz",
       [](Config& c) -> double& { return c.simulation.reversal_lowpass_hz; },
       engine::Field::kReversalLowpassHz},
  };
}

}  // namespace

const std::vector<NumericKey>& registry() {
  static const std::vector<NumericKey> keys = [] {
    std::vector<NumericKey> k = base_numeric_keys();
    for (NumericKey& c : course_numeric_keys()) k.push_back(std::move(c));
    return k;
  }();
  return keys;
}

const NumericKey* find_numeric(std::string_view key) {
  for (const auto& k : registry())
    if (k.key == key) return &k;
  return nullptr;
}

namespace {

// A setting naming one of an enum's values, read as the enum: each value named as to_toml writes
// it (`name`, by default its to_string), the refusal listing them in the order given.
template <class E, class Name>
E read_enum(const NodeReader& r, const toml::node& n, const std::string& k,
            std::initializer_list<E> values, Name name) {
  std::vector<std::string_view> names;
  for (const E v : values) names.emplace_back(name(v));
  const std::string s = r.choice(n, k, names);
  for (const E v : values)
    if (s == name(v)) return v;
  throw std::logic_error("read_enum: a name of no value");
}

template <class E>
E read_enum(const NodeReader& r, const toml::node& n, const std::string& k,
            std::initializer_list<E> values) {
  return read_enum(r, n, k, values, [](E v) { return std::string_view(to_string(v)); });
}

SettingKey sensitivity_integer(std::string_view key, std::int64_t SensitivityConfig::*field,
                               std::int64_t min) {
  return {key,
          [field, min](const NodeReader& r, const toml::node& n, const std::string& k, Config& c) {
            c.sensitivity.*field = r.integer(n, k, min);
          },
          [field](const Config& c) { return std::to_string(c.sensitivity.*field); }};
}

SettingKey course_kind_setting() {
  return {"course.kind",
          [](const NodeReader& r, const toml::node& n, const std::string& k, Config& c) {
            using K = CourseKind;
            c.course.kind = read_enum(r, n, k,
                                      {K::kStraight, K::kConstantRadius, K::kClothoidCurve,
                                       K::kIso3888_1, K::kSegments, K::kOpenDrive});
          },
          [](const Config& c) { return toml_quote(to_string(c.course.kind)); }};
}

// A string of [course] (course.opendrive_file, course.road_id).
SettingKey course_string(std::string_view key, std::string CourseConfig::*field) {
  return {key,
          [field](const NodeReader& r, const toml::node& n, const std::string& k, Config& c) {
            c.course.*field = r.string(n, k);
          },
          [field](const Config& c) { return toml_quote(c.course.*field); }};
}

}  // namespace

const std::vector<SettingKey>& settings() {
  using R = NodeReader;
  using N = toml::node;
  static const std::vector<SettingKey> keys = {
      {"seed",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.seed = static_cast<std::uint64_t>(r.integer(n, k, 0));
       },
       [](const Config& c) { return std::to_string(c.seed); }},
      {"simulation.replicates",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.replicates = r.integer(n, k, 1);
       },
       [](const Config& c) { return std::to_string(c.replicates); }},
      {"vehicle.model",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.vehicle.model = read_enum(
             r, n, k,
             {VehicleModel::kCarson, VehicleModel::kBicycle, VehicleModel::kDoubleIntegrator});
       },
       [](const Config& c) { return toml_quote(to_string(c.vehicle.model)); }},
      {"gust.kind",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         using G = engine::GustKind;
         c.environment.gust.kind = read_enum(r, n, k, {G::kNoise, G::kStep, G::kSine, G::kNone});
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.kind)); }},
      {"gust.spectrum",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         using S = engine::GustSpectrum;
         c.environment.gust.spectrum =
             read_enum(r, n, k, {S::kFirstOrder, S::kSecondOrder, S::kBandPass});
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.spectrum)); }},
      {"gust.entry",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         using E = engine::GustEntry;
         c.environment.gust.entry =
             read_enum(r, n, k, {E::kSteering, E::kLateralForce, E::kSideSlip});
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.environment.gust.entry)); },
       engine::Field::kGustEntry},
      course_kind_setting(),
      course_string("course.opendrive_file", &CourseConfig::opendrive_file),
      course_string("course.road_id", &CourseConfig::road_id),
      {"population.source",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.source =
             read_enum(r, n, k, {PopulationSource::kFit, PopulationSource::kFile});
       },
       [](const Config& c) { return toml_quote(to_string(c.population.source)); }},
      {"population.file",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.file = r.string(n, k);
       },
       [](const Config& c) { return toml_quote(c.population.file); }},
      {"population.n",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.n = r.integer(n, k, 1);
       },
       [](const Config& c) { return std::to_string(c.population.n); }},
      {"population.method",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         using M = population::SampleMethod;
         c.population.method =
             read_enum(r, n, k, {M::kMonteCarlo, M::kLatinHypercube, M::kSobol},
                       [](M m) { return std::string_view(population::sample_method_name(m)); });
       },
       [](const Config& c) {
         return toml_quote(population::sample_method_name(c.population.method));
       }},
      {"simulation.allow_coarse_dt",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.allow_coarse_dt = r.boolean(n, k);
       },
       [](const Config& c) { return std::string(c.allow_coarse_dt ? "true" : "false"); }},
      {"simulation.precision",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         using P = engine::Precision;
         c.simulation.precision = read_enum(r, n, k, {P::kDouble, P::kFloat});
       },
       [](const Config& c) { return toml_quote(engine::to_string(c.simulation.precision)); }},
      {"population.adaptation",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.population.adaptation = r.string(n, k);
       },
       [](const Config& c) { return toml_quote(c.population.adaptation); }},
      {"sweep.combine",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sweep_combine = read_enum(r, n, k, {SweepCombine::kFactorial, SweepCombine::kZip});
       },
       [](const Config& c) { return toml_quote(to_string(c.sweep_combine)); }},
      {"sensitivity.outputs",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sensitivity.outputs = r.choices(n, k, sensitivity_output_names());
       },
       [](const Config& c) { return toml_list(c.sensitivity.outputs); }},
      {"sensitivity.drivers",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         c.sensitivity.drivers = r.choices(n, k, sensitivity_driver_names());
       },
       [](const Config& c) { return toml_list(c.sensitivity.drivers); }},
      sensitivity_integer("sensitivity.permutations", &SensitivityConfig::permutations, 2),
      sensitivity_integer("sensitivity.outer", &SensitivityConfig::outer, 1),
      sensitivity_integer("sensitivity.inner", &SensitivityConfig::inner, 2),
      sensitivity_integer("sensitivity.variance_samples", &SensitivityConfig::variance_samples, 2),
      sensitivity_integer("sensitivity.sobol_samples", &SensitivityConfig::sobol_samples, 2),
      sensitivity_integer("sensitivity.replicates", &SensitivityConfig::replicates, 2),
      {"sensitivity.target_width",
       [](const R& r, const N& n, const std::string& k, Config& c) {
         const double v = r.finite_number(n, k);
         if (!(v > 0.0)) r.fail(n, k + " = " + NodeReader::describe(n) + " violates > 0");
         c.sensitivity.target_width = v;
       },
       [](const Config& c) { return toml_number(c.sensitivity.target_width); }},
      sensitivity_integer("sensitivity.max_runs", &SensitivityConfig::max_runs, 1),
      sensitivity_integer("sensitivity.bootstrap", &SensitivityConfig::bootstrap, 10),
  };
  return keys;
}

const SettingKey* find_setting(std::string_view key) {
  for (const auto& k : settings())
    if (k.key == key) return &k;
  return nullptr;
}

}  // namespace drivepop::analysis::config_detail

namespace drivepop::analysis {

using config_detail::find_numeric;
using config_detail::NumericKey;
using config_detail::registry;

std::string_view to_string(PopulationSource s) {
  return s == PopulationSource::kFile ? "file" : "fit";
}

std::string_view to_string(SweepCombine c) {
  return c == SweepCombine::kZip ? "zip" : "factorial";
}

std::vector<std::string_view> sensitivity_output_names() {
  std::vector<std::string_view> names;
  names.reserve(engine::kSensitivityOutputs.size());
  for (const auto& o : engine::kSensitivityOutputs) names.push_back(o.name);
  return names;
}

std::vector<std::string_view> sensitivity_driver_names() {
  return {"k_y", "k_psi", "y0", "psi0", "ms_delta_h", "ms_y_m"};
}

std::vector<std::string> numeric_keys() {
  std::vector<std::string> out;
  for (const auto& k : registry()) out.emplace_back(k.key);
  return out;
}

std::vector<std::string> setting_keys() {
  std::vector<std::string> out;
  for (const auto& k : config_detail::settings()) out.emplace_back(k.key);
  return out;
}

namespace {
const NumericKey& entry(std::size_t index) {
  if (index >= registry().size()) throw std::logic_error("a parameter handle with no key");
  return registry()[index];
}
}  // namespace

std::size_t Param::index() const {
  (void)entry(index_);
  return index_;
}
std::string_view Param::key() const {
  return entry(index_).key;
}
std::string_view Param::units() const {
  return entry(index_).units;
}
std::string_view Param::section() const {
  const std::string_view k = key();
  return k.substr(0, k.find('.'));
}
std::string_view Param::name() const {
  const std::string_view k = key();
  return k.substr(k.find('.') + 1);
}
double Param::get(const Config& c) const {
  return entry(index_).ref(const_cast<Config&>(c));
}
void Param::set(Config& c, double value) const {
  entry(index_).ref(c) = value;
}

std::optional<Param> find_param(std::string_view key) {
  const NumericKey* k = find_numeric(key);
  if (!k) return std::nullopt;
  return Param(static_cast<std::size_t>(k - registry().data()));
}

Param resolve_param(std::string_view key) {
  const std::optional<Param> p = find_param(key);
  if (!p) throw std::invalid_argument("unknown numeric key '" + std::string(key) + "'");
  return *p;
}

std::vector<Param> params() {
  std::vector<Param> out;
  out.reserve(registry().size());
  for (std::size_t i = 0; i < registry().size(); ++i) out.push_back(Param(i));
  return out;
}

std::string_view gust_ms_key(engine::GustEntry e) {
  for (const auto& k : config_detail::registry())
    if (k.field == engine::Field::kGustMs && k.units == engine::ms_unit(e)) return k.key;
  throw std::logic_error("no gust mean-square key in the unit of the entry");
}

std::string_view field_key(const Config& c, engine::Field f) {
  if (f == engine::Field::kGustMs) return gust_ms_key(c.environment.gust.entry);
  for (const auto& k : config_detail::registry())
    if (k.field == f) return k.key;
  for (const auto& k : config_detail::settings())
    if (k.field == f) return k.key;
  throw std::logic_error(std::string("no configuration key sets ") + engine::struct_name(f) +
                         "::" + engine::member_name(f));
}

std::string_view vehicle_field_key(engine::VehicleField f) {
  for (const auto& k : config_detail::registry())
    for (const engine::VehicleField v : k.vehicle_fields)
      if (v == f) return k.key;
  throw std::logic_error(std::string("no configuration key sets ") + engine::struct_name(f) +
                         "::" + engine::member_name(f));
}

std::string_view numeric_key_units(std::string_view key) {
  return resolve_param(key).units();
}

std::vector<std::string> vehicle_keys(VehicleModel m) {
  switch (m) {
    case VehicleModel::kCarson:
      return {"vehicle.speed_ft_per_s",
              "vehicle.gain_scale",
              "vehicle.a",
              "vehicle.b",
              "vehicle.c",
              "vehicle.k1"};
    case VehicleModel::kBicycle:
      return {"vehicle.speed_ft_per_s",
              "vehicle.mass_kg",
              "vehicle.yaw_inertia_kg_m2",
              "vehicle.front_axle_m",
              "vehicle.rear_axle_m",
              "vehicle.cornering_front_n_per_rad",
              "vehicle.cornering_rear_n_per_rad",
              "vehicle.steering_ratio"};
    case VehicleModel::kDoubleIntegrator:
      return {"vehicle.k_ft_per_s2_per_deg", "vehicle.k1"};
  }
  return {};
}

std::vector<Param> vehicle_params(VehicleModel m) {
  std::vector<Param> out;
  for (const auto& key : vehicle_keys(m)) out.push_back(resolve_param(key));
  return out;
}

}  // namespace drivepop::analysis
