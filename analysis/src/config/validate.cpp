// Validating a configuration: the engine's rules on the values, keys that do nothing refused or
// warned about, each [[sensitivity.input]]'s range, messages prefixed with the key's origin.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "drivepop/analysis/config/vehicle.hpp"
#include "drivepop/support/format.hpp"
#include "keys.hpp"

namespace drivepop::analysis {

using config_detail::find_setting;

namespace {

void validate_engine_values(const Config& c) {
  try {
    engine::validate(c.simulation);
    engine::validate(c.environment);
    // The vehicle constructors check their parameters; the vehicle, the gust's entry.
    engine::validate(make_vehicle(c.vehicle), c.environment.gust);
  } catch (const engine::ParameterError& e) {
    throw KeyViolation(field_key(c, e.field()), parameter_message(c, e));
  }
}

void validate_values(const Config& c) {
  validate_engine_values(c);
  // An OpenDRIVE road is checked once its file is read (load_course_files: load_config,
  // study::resolve_study); before, only the course's keys are.
  const bool unread = c.course.kind == CourseKind::kOpenDrive && !c.course.opendrive_road;
  validate_course(c, unread ? nullptr : make_course(c).get());
  if (c.population.source == PopulationSource::kFile && c.population.file.empty())
    throw KeyViolation("population.file",
                       "population.file = \"\" violates: required when source = \"file\"");
  if (c.sweep_combine == SweepCombine::kZip)
    for (const auto& a : c.sweep_axes)
      if (a.size() != c.sweep_axes.front().size())
        throw KeyViolation(a.key(), "sweep.axis '" + std::string(a.key()) +
                                        "' violates: zipped axes need equal lengths (" +
                                        std::to_string(a.size()) + " values, the first axis has " +
                                        std::to_string(c.sweep_axes.front().size()) + ")");
}

// Each [[sensitivity.input]] acts in this configuration and both ends of its range are valid
// values of the key.
void validate_sensitivity(const Config& c) {
  for (const auto& in : c.sensitivity.inputs) {
    const std::string name(in.parameter.key());
    if (!key_is_active(c, name))
      throw std::invalid_argument(in.origin + ": sensitivity.input '" + name + "' violates: " +
                                  (in.parameter.section() == "vehicle"
                                       ? "not a parameter of vehicle.model = \"" +
                                             std::string(to_string(c.vehicle.model)) + "\""
                                       : inactive_rule(c, name)));
    for (const double v : {in.low, in.high}) {
      Config at = c;
      in.parameter.set(at, v);
      try {
        validate_values(at);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(in.origin + ": sensitivity.input '" + name + "' range [" +
                                    support::shortest(in.low) + ", " + support::shortest(in.high) +
                                    "] violates: at " + support::shortest(v) + ": " + e.what());
      }
    }
  }
}

void validate_active(const Config& c) {
  for (const auto& entry : c.origin) {
    const std::string& key = entry.first;  // (clang 14 cannot capture structured bindings)
    const std::string& where = entry.second;
    if (key_is_active(c, key) || key.rfind("population.", 0) == 0) continue;
    if (key.rfind("course.segment[", 0) == 0) continue;  // validate_course's
    const bool swept = std::any_of(c.sweep_axes.begin(), c.sweep_axes.end(),
                                   [&](const SweepAxis& a) { return a.key() == key; });
    if (swept) continue;  // the sweep's own check (validate_sweep) names the axis
    const std::string value = find_setting(key) ? find_setting(key)->write(c)
                                                : support::shortest(resolve_param(key).get(c));
    throw std::invalid_argument(where + ": " + key + " = " + value +
                                " violates: " + inactive_rule(c, key));
  }
  const engine::GustSpec& g = c.environment.gust;
  const std::string_view ms = gust_ms_key(g.entry);
  const bool ms_given = c.origin.count(ms) ||
                        std::any_of(c.sweep_axes.begin(), c.sweep_axes.end(),
                                    [&](const SweepAxis& a) { return a.key() == ms; }) ||
                        std::any_of(c.sensitivity.inputs.begin(), c.sensitivity.inputs.end(),
                                    [&](const auto& in) { return in.parameter.key() == ms; });
  if (g.kind == engine::GustKind::kNoise && g.entry != engine::GustEntry::kSteering && !ms_given)
    throw std::invalid_argument(
        origin_of(c, "gust.entry") + ": gust.entry = \"" + engine::to_string(g.entry) +
        "\" violates: needs " + std::string(gust_ms_key(g.entry)) + " (" +
        engine::ms_unit(g.entry) + "; the default gust.ms_deg2 is a steering's)");
  if (c.population.source == PopulationSource::kFit && c.origin.count("population.file"))
    throw std::invalid_argument(c.origin.find("population.file")->second +
                                ": population.file = \"" + c.population.file +
                                "\" violates: does nothing with population.source = \"fit\" "
                                "(set source = \"file\" to simulate the file's drivers)");
}

// The name of a field's key within its section: "ms_deg2", "width_ft".
std::string_view resolve_name(const Config& c, engine::Field f) {
  const std::string_view key = field_key(c, f);
  return key.substr(key.find('.') + 1);
}

}  // namespace

std::string origin_of(const Config& c, std::string_view key) {
  if (auto it = c.origin.find(key); it != c.origin.end()) return it->second;
  return c.source.empty() ? std::string("configuration") : c.source;
}

std::string located(const Config& c, const KeyViolation& e) {
  return origin_of(c, e.key()) + ": " + e.what();
}

void set_override_origin(Config& c, std::string_view key, std::string_view option) {
  c.origin[std::string(key)] = std::string(option);
}

void set_override(Config& c, std::string_view key, double value, std::string_view option) {
  resolve_param(key).set(c, value);
  set_override_origin(c, key, option);
}

std::string parameter_message(const Config& c, const engine::ParameterError& e) {
  const auto name = [&c](engine::Field f) { return std::string(resolve_name(c, f)); };
  return std::string(field_key(c, e.field())) + " = " + e.value_text() +
         (e.kind() == engine::ParameterError::RuleKind::kRequirement ? " violates: "
                                                                     : " violates ") +
         e.rule(name);
}

void validate(const Config& c) {
  try {
    validate_values(c);
  } catch (const KeyViolation& e) {
    throw std::invalid_argument(located(c, e));
  } catch (const std::invalid_argument& e) {  // about no key: the file is the origin
    throw std::invalid_argument(origin_of(c, "") + ": " + e.what());
  }
  validate_active(c);
  validate_sensitivity(c);
}

std::string inactive_rule(const Config& c, std::string_view key) {
  if (key.rfind("vehicle.", 0) == 0) {
    std::string rule = "not a parameter of vehicle.model = \"" +
                       std::string(to_string(c.vehicle.model)) + "\" (its keys:";
    for (const auto& k : vehicle_keys(c.vehicle.model)) rule += " " + k;
    return rule + ")";
  }
  if (key.rfind("course.", 0) == 0 || key.rfind("anticipation.", 0) == 0) {
    const std::vector<CourseKind> kinds = study_course_kinds(c);
    if (kinds.size() == 1 && kinds.front() == c.course.kind)
      return "does nothing with course.kind = \"" + std::string(to_string(c.course.kind)) + "\"";
    std::string list;
    for (const CourseKind k : kinds)
      list += (list.empty() ? "\"" : ", \"") + std::string(to_string(k)) + "\"";
    return "does nothing with any course of the sweep.axis 'course.kind' (" + list + ")";
  }
  const engine::GustSpec& g = c.environment.gust;
  if (g.kind == engine::GustKind::kNoise && key.rfind("gust.ms_", 0) == 0)
    return std::string("does nothing with gust.entry = \"") + engine::to_string(g.entry) +
           "\" (its mean square is " + std::string(gust_ms_key(g.entry)) + ")";
  if (g.kind == engine::GustKind::kNoise && key == "gust.damping")
    return "does nothing with gust.spectrum = \"first_order\"";
  return std::string("does nothing with gust.kind = \"") + engine::to_string(g.kind) + "\"";
}

bool key_is_active(const Config& c, std::string_view key) {
  // A course key acts when it acts on some variant's course: with a list of courses (a
  // course.kind axis), on any of them; each variant's own values are checked on its course.
  const std::vector<CourseKind> kinds = study_course_kinds(c);
  const bool curved = std::any_of(kinds.begin(), kinds.end(),
                                  [](CourseKind k) { return k != CourseKind::kStraight; });
  if (key == "vehicle.speed_ft_per_s" && curved) return true;
  if (key.rfind("course.", 0) == 0 && key != "course.kind") {
    return std::any_of(kinds.begin(), kinds.end(), [&](CourseKind k) {
      const auto keys = course_keys(k);
      return std::find(keys.begin(), keys.end(), key) != keys.end();
    });
  }
  // The feed-forward steers by the road's curvature: nothing to anticipate on the straight road
  // (which therefore writes no [anticipation], as files did before it).
  if (key.rfind("anticipation.", 0) == 0) return curved;
  if (key.rfind("vehicle.", 0) == 0 && key != "vehicle.model") {
    const auto keys = vehicle_keys(c.vehicle.model);
    return std::find(keys.begin(), keys.end(), key) != keys.end();
  }
  if (key.rfind("gust.", 0) == 0 && key != "gust.kind") {
    const engine::GustSpec& g = c.environment.gust;
    switch (g.kind) {
      case engine::GustKind::kNone:
        return false;
      case engine::GustKind::kNoise:
        if (key.rfind("gust.ms_", 0) == 0) return key == gust_ms_key(g.entry);
        if (key == "gust.damping") return g.spectrum != engine::GustSpectrum::kFirstOrder;
        return key == "gust.corner_rad_per_s" || key == "gust.spectrum" || key == "gust.entry";
      case engine::GustKind::kStep:
        return key == "gust.step_deg" || key == "gust.step_time_s";
      case engine::GustKind::kSine:
        return key == "gust.sine_amplitude_deg" || key == "gust.sine_freq_rad_per_s";
    }
  }
  if (key.rfind("sensitivity.", 0) == 0) return c.sensitivity.given;
  if (key == "population.file") return c.population.source == PopulationSource::kFile;
  if (key == "population.n" || key == "population.method")
    return c.population.source == PopulationSource::kFit;
  return true;
}

std::vector<std::string> config_warnings(const Config& c) {
  std::vector<std::string> out;
  for (const char* key : {"population.n", "population.method"})
    if (c.origin.count(key) && !key_is_active(c, key))
      out.push_back(origin_of(c, key) + ": warning: " + key +
                    " does nothing with population.source = \"file\" (every row of " +
                    c.population.file + " is simulated)");
  // The default noise gust's spectrum changed (first_order -> band_pass): a file
  // that sizes the gust without naming its spectrum may mean the former shape.
  if (c.environment.gust.kind == engine::GustKind::kNoise && !c.origin.count("gust.spectrum"))
    for (const char* key : {"gust.corner_rad_per_s", "gust.ms_deg2"})
      if (c.origin.count(key)) {
        out.push_back(origin_of(c, key) + ": warning: " + key +
                      " is set without gust.spectrum, whose default is now \"band_pass\" (it "
                      "was \"first_order\"; CHANGELOG.md); set gust.spectrum to say which");
        break;
      }
  return out;
}

}  // namespace drivepop::analysis
