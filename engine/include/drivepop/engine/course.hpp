#pragma once
// A course: the path the driver aims at, as an ordered sequence of segments whose curvature is
// linear in the distance along the path (line, constant-radius arc, clothoid), and optional
// cone lanes (ISO 3888) as data relative to that path.
//
// Units and signs, everywhere in this header:
//   s          distance along the path in ft, s = 0 at the course's start;
//   kappa      curvature in 1/ft; kappa > 0 bends towards +y (to the left, counter-clockwise,
//              OpenDRIVE's convention); the lateral error y is positive to the left of the path;
//   x, y       plane coordinates in ft, the course starting at (0, 0) heading along +x;
//   heading    angle of the path's tangent from +x in rad, counter-clockwise positive.
// Mirror: negating every curvature negates y and the heading at every s (x unchanged).
// Outside [0, length_ft()] the path is a straight line: curvature 0, the pose continued along the
// tangent at the nearer end.

#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace drivepop::engine {

inline constexpr double kMetresPerFoot = 0.3048;  // exactly

// One piece of a course: curvature linear in s from curvature_start_per_ft at its start to
// curvature_end_per_ft at its end. A line has both 0, an arc both equal (radius 1/kappa ft),
// a clothoid (Euler spiral) any other pair.
struct CourseSegment {
  std::string name;  // e.g. "lead_in", "arc", "entry"; need not be unique
  double length_ft = 0.0;
  double curvature_start_per_ft = 0.0;
  double curvature_end_per_ft = 0.0;
};

// A cone lane (ISO 3888 gate): over s in [s_start_ft, s_end_ft] the lane's right and left edges
// lie at these lateral offsets (ft, positive left) from the course's path, measured along the
// path's normal; the edges are the cone bases' inner tangents.
struct ConeLane {
  std::string name;
  double s_start_ft = 0.0;
  double s_end_ft = 0.0;
  double right_edge_ft = 0.0;  // < left_edge_ft
  double left_edge_ft = 0.0;
};

// What a course's validation refuses: which item (a segment or cone lane by index, or a built-in's
// parameter), which member, its value and the rule, in the engine's own words (the member names
// of CourseSegment, ConeLane or the built-in's parameter names; no configuration key). what() is
// "<context>::<member> = <value> violates <rule>", context "CourseSegment[i]", "ConeLane[i]" or
// the built-in's function name.
class CourseError : public std::invalid_argument {
 public:
  enum class Item { kSegment, kConeLane, kParameter };
  CourseError(Item item, std::size_t index, std::string context, std::string member, double value,
              std::string rule);

  Item item() const { return item_; }
  std::size_t index() const { return index_; }  // kSegment, kConeLane: 0-based; kParameter: 0
  const std::string& context() const { return context_; }
  const std::string& member() const { return member_; }
  double value() const { return value_; }
  const std::string& rule() const { return rule_; }  // e.g. "length_ft > 0 and finite"

 private:
  Item item_;
  std::size_t index_;
  std::string context_;
  std::string member_;
  double value_;
  std::string rule_;
};

class Course {
 public:
  // Immutable after construction. Throws CourseError unless every segment's length is > 0 and
  // finite, every curvature is finite, and every cone lane has finite values with
  // 0 <= s_start_ft < s_end_ft <= length_ft() and right_edge_ft < left_edge_ft.
  explicit Course(std::vector<CourseSegment> segments = {}, std::vector<ConeLane> cone_lanes = {});

  // No segment with a non-zero curvature and no cone lane: the straight road of today.
  bool straight() const;
  double length_ft() const { return length_ft_; }  // sum of the segments' lengths

  // kappa(s) in 1/ft; 0 outside [0, length_ft()]. At a boundary between segments, the value of
  // the segment that starts there (at s = length_ft(), the last segment's end value).
  double curvature_at(double s_ft) const;

  struct Pose {
    double x_ft = 0.0;
    double y_ft = 0.0;
    double heading_rad = 0.0;
  };
  // The path's point and tangent at s: line and arc in closed form, a clothoid by Gauss-Legendre
  // quadrature of cos and sin of its quadratic heading (relative error ~1e-13 or better).
  Pose pose_at(double s_ft) const;
  // The heading alone (exact: the integral of the piecewise-linear curvature), rad.
  double heading_at(double s_ft) const;

  std::span<const CourseSegment> segments() const { return segments_; }
  std::span<const ConeLane> cone_lanes() const { return cone_lanes_; }
  double segment_start_ft(std::size_t i) const { return starts_[i]; }  // i <= segments().size()

 private:
  std::vector<CourseSegment> segments_;
  std::vector<ConeLane> cone_lanes_;
  std::vector<double> starts_;  // s at each segment's start, then length_ft_
  std::vector<Pose> start_poses_;
  double length_ft_ = 0.0;
};

// Built-ins. Lengths in ft (>= 0, finite; a zero-length piece is left out), radii in ft, signed:
// radius_ft > 0 bends to the left (kappa = 1/radius_ft > 0), < 0 to the right; |radius_ft| > 0.
// Each throws CourseError (Item::kParameter, member = the parameter's name) on a refused value.

// No segment: length 0, straight() true.
Course straight_course();
// "lead_in" (line), "arc" (kappa 1/radius_ft over arc_length_ft > 0), "run_out" (line).
Course constant_radius_course(double lead_in_ft, double radius_ft, double arc_length_ft,
                              double run_out_ft);
// "lead_in" (line), "entry" (clothoid 0 -> 1/radius_ft), "arc", "exit" (clothoid 1/radius_ft -> 0),
// "run_out" (line); entry_length_ft + arc_length_ft + exit_length_ft > 0.
Course clothoid_curve_course(double lead_in_ft, double entry_length_ft, double radius_ft,
                             double arc_length_ft, double exit_length_ft, double run_out_ft);

// ISO 3888-1 double lane change. Sections along the road (x): entry 15 m, change 30 m, offset
// 25 m, change_back 25 m, exit 15 m, exit_end 15 m. Cone lanes over the entry, offset, exit and
// exit_end sections, widths 1.1 W + 0.25 m, 1.2 W + 0.25 m, 1.3 W + 0.25 m, 1.3 W + 0.25 m (W the
// vehicle's width). offset_ft is the lateral distance from the entry lane's centre line to the
// offset lane's centre line (> 0: the offset lane lies to the left, +y); the exit lanes share the
// entry lane's centre line. The aimed path: the entry lane's centre line, an S of four clothoids
// (curvature 0 -> k -> 0 -> -k -> 0, equal lengths, heading back to 0) whose end lies exactly
// 30 m further along x and offset_ft to the side, the offset lane's centre line, the mirrored S
// over 25 m along x, the exit lanes' centre line. The S's arc length is therefore a little over
// its section's length; the cone lanes' s ranges are those of the path. Segment names: "lead_in"
// (if lead_in_ft > 0), "entry", "change_1".."change_4", "offset", "change_back_1".."change_back_4",
// "exit", "exit_end", "run_out" (if run_out_ft > 0). Cone lanes: "entry", "offset", "exit",
// "exit_end".
inline constexpr double kIso3888VehicleWidthFt = 6.0;  // the thesis's car
inline constexpr double kIso3888OffsetFt = 3.5 / kMetresPerFoot;
Course iso3888_1_course(double vehicle_width_ft = kIso3888VehicleWidthFt,
                        double offset_ft = kIso3888OffsetFt, double lead_in_ft = 0.0,
                        double run_out_ft = 0.0);

// A run's path input: entry k (0 <= k < steps) is the mean curvature (1/ft) over the step's
// stretch of path [s_k, s_k + speed dt], s_k = speed dt (k - first_course_step): the exact
// integral of the piecewise-linear curvature divided by the stretch's length (exactly kappa
// inside an arc). Entries before first_course_step and past the course's end are 0. Throws
// std::invalid_argument unless speed_ft_per_s > 0, dt_s > 0 (finite), steps >= 0 and
// first_course_step >= 0.
std::vector<double> curvature_per_step(const Course& course, double speed_ft_per_s, double dt_s,
                                       std::int64_t steps, std::int64_t first_course_step);

}  // namespace drivepop::engine
