#pragma once
// The configured course ([course], [[course.segment]]): a built-in or a list of segments, and the
// factory that builds the engine's Course from it (docs/guide/configuration.md, "Courses").
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/course.hpp"

namespace drivepop::analysis {

struct Config;

// course.kind: "straight" (today's road, the default) | "constant_radius" | "clothoid_curve" |
// "iso3888_1" | "segments" ([[course.segment]] tables) | "opendrive" (a road of an OpenDRIVE
// file: course.opendrive_file, course.road_id; config/opendrive.hpp).
enum class CourseKind {
  kStraight,
  kConstantRadius,
  kClothoidCurve,
  kIso3888_1,
  kSegments,
  kOpenDrive
};
std::string_view to_string(CourseKind k);
// The key of the kind, the one string key a sweep axis sets (a list of courses).
inline constexpr std::string_view kCourseKindKey = "course.kind";
CourseKind parse_course_kind(std::string_view s);  // one of the names above

// Lengths in ft along the path, curvatures in 1/ft, radius_ft signed (> 0 bends to the left,
// +y). The ISO 3888-1 cone lanes' vehicle width is lane.vehicle_width_ft.
struct CourseConfig {
  CourseKind kind = CourseKind::kStraight;
  double lead_in_ft = 0.0;         // constant_radius, clothoid_curve, iso3888_1: a line first
  double radius_ft = 1000.0;       // constant_radius, clothoid_curve
  double arc_length_ft = 1000.0;   // constant_radius, clothoid_curve
  double entry_length_ft = 250.0;  // clothoid_curve: the clothoid 0 -> 1/radius_ft
  double exit_length_ft = 250.0;   // clothoid_curve: the clothoid 1/radius_ft -> 0
  double run_out_ft = 0.0;         // constant_radius, clothoid_curve, iso3888_1: a line last
  double iso_offset_ft = engine::kIso3888OffsetFt;  // iso3888_1: centre line to centre line
  std::vector<engine::CourseSegment> segments;      // segments: the [[course.segment]] tables
  // opendrive: the file (relative to the configuration's directory, as population.file) and the
  // road's id (empty: the file's only road), and the road once read (load_course_files).
  std::string opendrive_file;
  std::string road_id;
  std::shared_ptr<const engine::Course> opendrive_road;
};

// The course keys that act with a kind (course.lead_in_ft, ..., course.opendrive_file), in the
// registry's order.
std::vector<std::string> course_keys(CourseKind k);

// Reads the files a course names (course.kind = "opendrive": the road of course.opendrive_file,
// a relative path resolved in base_dir) into c.course.opendrive_road, once; nothing for other
// kinds. load_config and study::resolve_study call it. A refusal is a KeyViolation naming
// course.opendrive_file (its message the reader's, which names the file, the element and s).
void load_course_files(Config& c, const std::string& base_dir);

// The course of c, built once (null for course.kind = "straight"). The engine's refusals are
// KeyViolations naming the key ("course.radius_ft = 0 violates radius_ft != 0 and finite"; a
// segment's: "course.segment.length_ft = -1 violates length_ft > 0 and finite (segment 2,
// \"arc\")", its key "course.segment[2]" for its table's origin).
std::shared_ptr<const engine::Course> make_course(const Config& c);
// c.environment with its course (make_course(c)): what a run of c reads.
engine::Environment make_environment(const Config& c);
// The course's checks beyond its values: course.kind = "segments" needs a [[course.segment]]
// table and other kinds none; the course is driven at vehicle.speed_ft_per_s > 0; the measurement
// window covers it (simulation.duration_s >= length / speed). Throws KeyViolation.
void validate_course(const Config& c, const engine::Course* course);

}  // namespace drivepop::analysis
