// The configured course: its kind's names, the keys that act with each kind, the factory that
// builds the engine's Course (its refusals named by key) and the course's checks against the
// vehicle's speed and the measurement window.
#include "drivepop/analysis/config/course.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/config/opendrive.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis {

namespace {

constexpr std::pair<CourseKind, std::string_view> kKindNames[] = {
    {CourseKind::kStraight, "straight"},
    {CourseKind::kConstantRadius, "constant_radius"},
    {CourseKind::kClothoidCurve, "clothoid_curve"},
    {CourseKind::kIso3888_1, "iso3888_1"},
    {CourseKind::kSegments, "segments"},
    {CourseKind::kOpenDrive, "opendrive"},
};

// A built-in's parameter (engine/course.hpp) and the key that sets it.
constexpr std::pair<std::string_view, std::string_view> kParameterKeys[] = {
    {"lead_in_ft", "course.lead_in_ft"},         {"radius_ft", "course.radius_ft"},
    {"arc_length_ft", "course.arc_length_ft"},   {"entry_length_ft", "course.entry_length_ft"},
    {"exit_length_ft", "course.exit_length_ft"}, {"run_out_ft", "course.run_out_ft"},
    {"offset_ft", "course.iso_offset_ft"},       {"vehicle_width_ft", "lane.vehicle_width_ft"},
};

// `text` with every whole-word `from` replaced by `to` (a rule's parameter by its key's name).
std::string replace_word(std::string text, std::string_view from, std::string_view to) {
  const auto is_word = [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
  };
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at)) {
    const bool starts = at == 0 || !is_word(text[at - 1]);
    const bool ends = at + from.size() == text.size() || !is_word(text[at + from.size()]);
    if (starts && ends) {
      text.replace(at, from.size(), to);
      at += to.size();
    } else {
      at += from.size();
    }
  }
  return text;
}

KeyViolation course_violation(const Config& c, const engine::CourseError& e) {
  const std::string value = support::shortest(e.value());
  if (e.item() == engine::CourseError::Item::kParameter) {
    for (const auto& [member, key] : kParameterKeys)
      if (e.member() == member) {
        const std::string_view name = key.substr(key.find('.') + 1);
        return KeyViolation(key, std::string(key) + " = " + value + " violates " +
                                     replace_word(e.rule(), member, name));
      }
  }
  // A segment's member: the table is numbered from 1 in the file's order.
  const std::size_t n = e.index() + 1;
  const std::string name =
      e.index() < c.course.segments.size() ? c.course.segments[e.index()].name : "";
  return KeyViolation("course.segment[" + std::to_string(n) + "]",
                      "course.segment." + e.member() + " = " + value + " violates " + e.rule() +
                          " (segment " + std::to_string(n) + ", \"" + name + "\")");
}

engine::Course build(const Config& c) {
  const CourseConfig& k = c.course;
  switch (k.kind) {
    case CourseKind::kStraight:
      return engine::straight_course();
    case CourseKind::kConstantRadius:
      return engine::constant_radius_course(k.lead_in_ft, k.radius_ft, k.arc_length_ft,
                                            k.run_out_ft);
    case CourseKind::kClothoidCurve:
      return engine::clothoid_curve_course(k.lead_in_ft, k.entry_length_ft, k.radius_ft,
                                           k.arc_length_ft, k.exit_length_ft, k.run_out_ft);
    case CourseKind::kIso3888_1:
      return engine::iso3888_1_course(c.simulation.vehicle_width_ft, k.iso_offset_ft, k.lead_in_ft,
                                      k.run_out_ft);
    case CourseKind::kSegments:
      return engine::Course(k.segments);
    case CourseKind::kOpenDrive:
      break;  // read by load_course_files
  }
  return engine::straight_course();
}

}  // namespace

std::string_view to_string(CourseKind k) {
  for (const auto& [kind, name] : kKindNames)
    if (kind == k) return name;
  return "straight";
}

CourseKind parse_course_kind(std::string_view s) {
  for (const auto& [kind, name] : kKindNames)
    if (name == s) return kind;
  throw std::invalid_argument("unknown course kind '" + std::string(s) + "'");
}

std::string SweepAxis::text(std::size_t i) const {
  return course_kind ? std::string(to_string(kinds.at(i))) : support::digits(values.at(i), 6);
}

std::vector<CourseKind> study_course_kinds(const Config& c) {
  for (const SweepAxis& a : c.sweep_axes)
    if (a.course_kind) return a.kinds;
  return {c.course.kind};
}

bool study_has_course_kind(const Config& c, CourseKind k) {
  const std::vector<CourseKind> kinds = study_course_kinds(c);
  return std::find(kinds.begin(), kinds.end(), k) != kinds.end();
}

std::vector<std::string> course_keys(CourseKind k) {
  switch (k) {
    case CourseKind::kConstantRadius:
      return {"course.lead_in_ft", "course.radius_ft", "course.arc_length_ft", "course.run_out_ft"};
    case CourseKind::kClothoidCurve:
      return {"course.lead_in_ft",      "course.radius_ft",      "course.arc_length_ft",
              "course.entry_length_ft", "course.exit_length_ft", "course.run_out_ft"};
    case CourseKind::kIso3888_1:
      return {"course.lead_in_ft", "course.run_out_ft", "course.iso_offset_ft"};
    case CourseKind::kOpenDrive:
      return {"course.opendrive_file", "course.road_id"};
    case CourseKind::kStraight:
    case CourseKind::kSegments:
      return {};
  }
  return {};
}

void load_course_files(Config& c, const std::string& base_dir) {
  CourseConfig& k = c.course;
  if (!study_has_course_kind(c, CourseKind::kOpenDrive) || k.opendrive_road) return;
  if (k.opendrive_file.empty())
    throw KeyViolation("course.kind",
                       "course.kind = \"opendrive\" violates: needs course.opendrive_file");
  std::filesystem::path p(k.opendrive_file);
  if (p.is_relative() && !base_dir.empty()) p = std::filesystem::path(base_dir) / p;
  try {
    const std::optional<std::string> id =
        k.road_id.empty() ? std::nullopt : std::optional<std::string>(k.road_id);
    k.opendrive_road = std::make_shared<const engine::Course>(read_opendrive_road(p, id).course);
  } catch (const KeyViolation&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw KeyViolation("course.opendrive_file", "course.opendrive_file = \"" + k.opendrive_file +
                                                    "\" violates: " + e.what());
  }
}

std::shared_ptr<const engine::Course> make_course(const Config& c) {
  if (c.course.kind == CourseKind::kStraight) return nullptr;
  if (c.course.kind == CourseKind::kOpenDrive) {
    if (!c.course.opendrive_road)
      throw KeyViolation("course.opendrive_file",
                         "course.opendrive_file = \"" + c.course.opendrive_file +
                             "\" violates: read with the configuration (load_course_files)");
    return c.course.opendrive_road;
  }
  try {
    return std::make_shared<const engine::Course>(build(c));
  } catch (const engine::CourseError& e) {
    throw course_violation(c, e);
  }
}

engine::Environment make_environment(const Config& c) {
  engine::Environment env = c.environment;
  env.course = make_course(c);
  return env;
}

void validate_course(const Config& c, const engine::Course* course) {
  const CourseConfig& k = c.course;
  if (k.kind == CourseKind::kSegments && k.segments.empty())
    throw KeyViolation("course.kind",
                       "course.kind = \"segments\" violates: needs [[course.segment]] tables");
  // Segments that no variant drives do nothing (a list of courses may drive them in another).
  if (!study_has_course_kind(c, CourseKind::kSegments) && !k.segments.empty())
    throw KeyViolation("course.segment[1]",
                       "course.segment violates: does nothing with "
                       "course.kind = \"" +
                           std::string(to_string(k.kind)) +
                           "\" (segments are read with kind = \"segments\")");
  if (!course) return;
  const double u = c.vehicle.speed_ft_per_s;
  if (!(u > 0.0))
    throw KeyViolation("vehicle.speed_ft_per_s",
                       "vehicle.speed_ft_per_s = " + support::shortest(u) +
                           " violates speed_ft_per_s > 0 (the speed "
                           "along the course)");
  const double needed_s = course->length_ft() / u;
  if (!(c.simulation.duration_s >= needed_s))
    throw KeyViolation("simulation.duration_s",
                       "simulation.duration_s = " + support::shortest(c.simulation.duration_s) +
                           " violates duration_s >= the course's length / speed (" +
                           support::digits(course->length_ft(), 6) + " ft / " +
                           support::digits(u, 6) + " ft/s = " + support::digits(needed_s, 6) +
                           " s): the measurement window must cover the course");
}

}  // namespace drivepop::analysis
