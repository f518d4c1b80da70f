#include "drivepop/engine/course.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

namespace drivepop::engine {

namespace {

std::string error_text(const std::string& context, const std::string& member, double value,
                       const std::string& rule) {
  std::ostringstream os;
  os << context << "::" << member << " = " << value << " violates " << rule;
  return os.str();
}

// Gauss-Legendre nodes and weights on [-1, 1], from Newton's iteration on P_n (the textbook
// three-term recurrence), computed once.
constexpr int kGaussPoints = 10;
struct GaussLegendre {
  std::array<double, kGaussPoints> x{}, w{};
};
GaussLegendre make_gauss_legendre() {
  GaussLegendre g;
  const int n = kGaussPoints;
  for (int i = 0; i < n; ++i) {
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 1.0;
    for (int iter = 0; iter < 100; ++iter) {
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1.0);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    g.x[static_cast<std::size_t>(i)] = z;
    g.w[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
  return g;
}
const GaussLegendre& gauss_legendre() {
  static const GaussLegendre g = make_gauss_legendre();
  return g;
}

// Below this change of curvature over a segment (1/ft times ft: the quadratic term's share of the
// heading, rad) a clothoid is evaluated as an arc of its mean curvature.
constexpr double kArcSlopeThreshold = 1e-14;
// Largest heading change (rad) over one quadrature panel.
constexpr double kPanelHeadingRad = 0.5;

// The pose a distance t along a piece of path from `start`, curvature k0 + slope * tau.
Course::Pose advance(const Course::Pose& start, double k0, double slope, double t) {
  Course::Pose p;
  if (std::abs(slope) * t * t <= kArcSlopeThreshold) {
    const double k = k0 + 0.5 * slope * t;
    const double half = 0.5 * k * t;
    const double chord = half == 0.0 ? t : std::sin(half) / half * t;
    const double dir = start.heading_rad + half;
    p.x_ft = start.x_ft + chord * std::cos(dir);
    p.y_ft = start.y_ft + chord * std::sin(dir);
    p.heading_rad = start.heading_rad + k * t;
    return p;
  }
  const GaussLegendre& g = gauss_legendre();
  const double kmax = std::max(std::abs(k0), std::abs(k0 + slope * t));
  const int panels = std::max(1, static_cast<int>(std::ceil(kmax * t / kPanelHeadingRad)));
  const double width = t / panels;
  double sx = 0.0, sy = 0.0;
  for (int j = 0; j < panels; ++j) {
    const double mid = (j + 0.5) * width;
    for (int i = 0; i < kGaussPoints; ++i) {
      const double tau = mid + 0.5 * width * g.x[static_cast<std::size_t>(i)];
      const double h = start.heading_rad + k0 * tau + 0.5 * slope * tau * tau;
      sx += g.w[static_cast<std::size_t>(i)] * std::cos(h);
      sy += g.w[static_cast<std::size_t>(i)] * std::sin(h);
    }
  }
  p.x_ft = start.x_ft + 0.5 * width * sx;
  p.y_ft = start.y_ft + 0.5 * width * sy;
  p.heading_rad = start.heading_rad + k0 * t + 0.5 * slope * t * t;
  return p;
}

double slope_of(const CourseSegment& seg) {
  return (seg.curvature_end_per_ft - seg.curvature_start_per_ft) / seg.length_ft;
}

// The curvature at t in [0, length] along a segment (exactly the start value on an arc).
double curvature_in(const CourseSegment& seg, double t) {
  const double k0 = seg.curvature_start_per_ft;
  if (seg.curvature_end_per_ft == k0) return k0;
  return k0 + (seg.curvature_end_per_ft - k0) * (t / seg.length_ft);
}

void validate_segment(const CourseSegment& seg, std::size_t i) {
  const std::string context = "CourseSegment[" + std::to_string(i) + "]";
  if (!(std::isfinite(seg.length_ft) && seg.length_ft > 0.0))
    throw CourseError(CourseError::Item::kSegment, i, context, "length_ft", seg.length_ft,
                      "length_ft > 0 and finite");
  if (!std::isfinite(seg.curvature_start_per_ft))
    throw CourseError(CourseError::Item::kSegment, i, context, "curvature_start_per_ft",
                      seg.curvature_start_per_ft, "curvature_start_per_ft finite");
  if (!std::isfinite(seg.curvature_end_per_ft))
    throw CourseError(CourseError::Item::kSegment, i, context, "curvature_end_per_ft",
                      seg.curvature_end_per_ft, "curvature_end_per_ft finite");
}

void validate_cone_lane(const ConeLane& lane, std::size_t i, double length_ft) {
  const std::string context = "ConeLane[" + std::to_string(i) + "]";
  const auto fail = [&](const char* member, double value, const std::string& rule) {
    throw CourseError(CourseError::Item::kConeLane, i, context, member, value, rule);
  };
  if (!(std::isfinite(lane.s_start_ft) && lane.s_start_ft >= 0.0))
    fail("s_start_ft", lane.s_start_ft, "s_start_ft >= 0 and finite");
  if (!(std::isfinite(lane.s_end_ft) && lane.s_end_ft > lane.s_start_ft))
    fail("s_end_ft", lane.s_end_ft, "s_end_ft > s_start_ft and finite");
  if (!(lane.s_end_ft <= length_ft))
    fail("s_end_ft", lane.s_end_ft, "s_end_ft <= the course's length");
  if (!std::isfinite(lane.right_edge_ft))
    fail("right_edge_ft", lane.right_edge_ft, "right_edge_ft finite");
  if (!(std::isfinite(lane.left_edge_ft) && lane.left_edge_ft > lane.right_edge_ft))
    fail("left_edge_ft", lane.left_edge_ft, "left_edge_ft > right_edge_ft and finite");
}

}  // namespace

CourseError::CourseError(Item item, std::size_t index, std::string context, std::string member,
                         double value, std::string rule)
    : std::invalid_argument(error_text(context, member, value, rule)),
      item_(item),
      index_(index),
      context_(std::move(context)),
      member_(std::move(member)),
      value_(value),
      rule_(std::move(rule)) {}

Course::Course(std::vector<CourseSegment> segments, std::vector<ConeLane> cone_lanes)
    : segments_(std::move(segments)), cone_lanes_(std::move(cone_lanes)) {
  starts_.reserve(segments_.size() + 1);
  start_poses_.reserve(segments_.size() + 1);
  Pose pose;
  double s = 0.0;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const CourseSegment& seg = segments_[i];
    validate_segment(seg, i);
    starts_.push_back(s);
    start_poses_.push_back(pose);
    pose = advance(pose, seg.curvature_start_per_ft, slope_of(seg), seg.length_ft);
    s += seg.length_ft;
  }
  starts_.push_back(s);
  start_poses_.push_back(pose);
  length_ft_ = s;
  for (std::size_t i = 0; i < cone_lanes_.size(); ++i)
    validate_cone_lane(cone_lanes_[i], i, length_ft_);
}

bool Course::straight() const {
  if (!cone_lanes_.empty()) return false;
  return std::all_of(segments_.begin(), segments_.end(), [](const CourseSegment& seg) {
    return seg.curvature_start_per_ft == 0.0 && seg.curvature_end_per_ft == 0.0;
  });
}

double Course::curvature_at(double s_ft) const {
  if (segments_.empty() || !(s_ft >= 0.0 && s_ft <= length_ft_)) return 0.0;
  if (s_ft == length_ft_) return segments_.back().curvature_end_per_ft;
  const auto it = std::upper_bound(starts_.begin(), starts_.end() - 1, s_ft);
  const auto i = static_cast<std::size_t>(it - starts_.begin()) - 1;
  return curvature_in(segments_[i], s_ft - starts_[i]);
}

Course::Pose Course::pose_at(double s_ft) const {
  if (segments_.empty() || s_ft <= 0.0) return advance(Pose{}, 0.0, 0.0, s_ft);
  if (s_ft >= length_ft_) return advance(start_poses_.back(), 0.0, 0.0, s_ft - length_ft_);
  const auto it = std::upper_bound(starts_.begin(), starts_.end() - 1, s_ft);
  const auto i = static_cast<std::size_t>(it - starts_.begin()) - 1;
  const CourseSegment& seg = segments_[i];
  return advance(start_poses_[i], seg.curvature_start_per_ft, slope_of(seg), s_ft - starts_[i]);
}

double Course::heading_at(double s_ft) const {
  if (segments_.empty() || s_ft <= 0.0) return 0.0;
  if (s_ft >= length_ft_) return start_poses_.back().heading_rad;
  const auto it = std::upper_bound(starts_.begin(), starts_.end() - 1, s_ft);
  const auto i = static_cast<std::size_t>(it - starts_.begin()) - 1;
  const CourseSegment& seg = segments_[i];
  const double t = s_ft - starts_[i];
  return start_poses_[i].heading_rad + seg.curvature_start_per_ft * t + 0.5 * slope_of(seg) * t * t;
}

namespace {

void require_length(const char* function, const char* member, double value) {
  if (!(std::isfinite(value) && value >= 0.0))
    throw CourseError(CourseError::Item::kParameter, 0, function, member, value,
                      std::string(member) + " >= 0 and finite");
}

double curvature_of_radius(const char* function, double radius_ft) {
  if (!(std::isfinite(radius_ft) && radius_ft != 0.0))
    throw CourseError(CourseError::Item::kParameter, 0, function, "radius_ft", radius_ft,
                      "radius_ft != 0 and finite");
  return 1.0 / radius_ft;
}

void push_line(std::vector<CourseSegment>& segs, const char* name, double length_ft) {
  if (length_ft > 0.0) segs.push_back({name, length_ft, 0.0, 0.0});
}

}  // namespace

Course straight_course() {
  return Course{};
}

Course constant_radius_course(double lead_in_ft, double radius_ft, double arc_length_ft,
                              double run_out_ft) {
  constexpr const char* f = "constant_radius_course";
  require_length(f, "lead_in_ft", lead_in_ft);
  require_length(f, "run_out_ft", run_out_ft);
  const double k = curvature_of_radius(f, radius_ft);
  if (!(std::isfinite(arc_length_ft) && arc_length_ft > 0.0))
    throw CourseError(CourseError::Item::kParameter, 0, f, "arc_length_ft", arc_length_ft,
                      "arc_length_ft > 0 and finite");
  std::vector<CourseSegment> segs;
  push_line(segs, "lead_in", lead_in_ft);
  segs.push_back({"arc", arc_length_ft, k, k});
  push_line(segs, "run_out", run_out_ft);
  return Course(std::move(segs));
}

Course clothoid_curve_course(double lead_in_ft, double entry_length_ft, double radius_ft,
                             double arc_length_ft, double exit_length_ft, double run_out_ft) {
  constexpr const char* f = "clothoid_curve_course";
  require_length(f, "lead_in_ft", lead_in_ft);
  require_length(f, "entry_length_ft", entry_length_ft);
  require_length(f, "arc_length_ft", arc_length_ft);
  require_length(f, "exit_length_ft", exit_length_ft);
  require_length(f, "run_out_ft", run_out_ft);
  const double k = curvature_of_radius(f, radius_ft);
  if (!(entry_length_ft + arc_length_ft + exit_length_ft > 0.0))
    throw CourseError(CourseError::Item::kParameter, 0, f, "arc_length_ft", arc_length_ft,
                      "entry_length_ft + arc_length_ft + exit_length_ft > 0");
  std::vector<CourseSegment> segs;
  push_line(segs, "lead_in", lead_in_ft);
  if (entry_length_ft > 0.0) segs.push_back({"entry", entry_length_ft, 0.0, k});
  if (arc_length_ft > 0.0) segs.push_back({"arc", arc_length_ft, k, k});
  if (exit_length_ft > 0.0) segs.push_back({"exit", exit_length_ft, k, 0.0});
  push_line(segs, "run_out", run_out_ft);
  return Course(std::move(segs));
}

namespace {

// The S of four clothoids of length 1 with curvature 0 -> theta -> 0 -> -theta -> 0: its end
// point (the heading there is 0, the peak heading theta at its middle).
Course::Pose unit_s_end(double theta) {
  Course::Pose p;
  p = advance(p, 0.0, theta, 1.0);
  p = advance(p, theta, -theta, 1.0);
  p = advance(p, 0.0, -theta, 1.0);
  return advance(p, -theta, theta, 1.0);
}

// Four clothoids whose end lies `advance_ft` further along x and `offset_ft` to the side, heading
// back to 0. The shape depends only on theta (the ratio offset / advance grows with it), found by
// bisection; the lengths then scale it.
void push_s_bend(std::vector<CourseSegment>& segs, const std::string& name, double advance_ft,
                 double offset_ft) {
  const double ratio = std::abs(offset_ft) / advance_ft;
  double lo = 0.0, hi = 1.5;  // the peak heading, rad; Y/X at 1.5 rad is well above 10 / 25
  for (int iter = 0; iter < 200 && hi - lo > 1e-16; ++iter) {
    const double mid = 0.5 * (lo + hi);
    const Course::Pose e = unit_s_end(mid);
    (e.y_ft / e.x_ft < ratio ? lo : hi) = mid;
  }
  const double theta = 0.5 * (lo + hi);
  const double piece_ft = advance_ft / unit_s_end(theta).x_ft;
  const double k = std::copysign(theta, offset_ft) / piece_ft;
  const double ks[5] = {0.0, k, 0.0, -k, 0.0};
  for (int i = 0; i < 4; ++i)
    segs.push_back({name + "_" + std::to_string(i + 1), piece_ft, ks[i], ks[i + 1]});
}

ConeLane cone_lane(const char* name, double s_start_ft, double length_ft, double width_ft) {
  return {name, s_start_ft, s_start_ft + length_ft, -0.5 * width_ft, 0.5 * width_ft};
}

}  // namespace

Course iso3888_1_course(double vehicle_width_ft, double offset_ft, double lead_in_ft,
                        double run_out_ft) {
  constexpr const char* f = "iso3888_1_course";
  constexpr double m = 1.0 / kMetresPerFoot;  // ft per metre
  if (!(std::isfinite(vehicle_width_ft) && vehicle_width_ft > 0.0))
    throw CourseError(CourseError::Item::kParameter, 0, f, "vehicle_width_ft", vehicle_width_ft,
                      "vehicle_width_ft > 0 and finite");
  if (!(std::isfinite(offset_ft) && offset_ft != 0.0 && std::abs(offset_ft) <= 10.0 * m))
    throw CourseError(CourseError::Item::kParameter, 0, f, "offset_ft", offset_ft,
                      "0 < |offset_ft| <= 10 m (32.8084 ft)");
  require_length(f, "lead_in_ft", lead_in_ft);
  require_length(f, "run_out_ft", run_out_ft);
  const double w_m = vehicle_width_ft * kMetresPerFoot;
  const double width_entry = (1.1 * w_m + 0.25) * m;
  const double width_offset = (1.2 * w_m + 0.25) * m;
  const double width_exit = (1.3 * w_m + 0.25) * m;

  std::vector<CourseSegment> segs;
  push_line(segs, "lead_in", lead_in_ft);
  segs.push_back({"entry", 15.0 * m, 0.0, 0.0});
  push_s_bend(segs, "change", 30.0 * m, offset_ft);
  segs.push_back({"offset", 25.0 * m, 0.0, 0.0});
  push_s_bend(segs, "change_back", 25.0 * m, -offset_ft);
  segs.push_back({"exit", 15.0 * m, 0.0, 0.0});
  segs.push_back({"exit_end", 15.0 * m, 0.0, 0.0});
  push_line(segs, "run_out", run_out_ft);

  // The cone lanes' s ranges are the straight segments' (summed in the order Course sums them).
  std::vector<ConeLane> lanes;
  double s = 0.0;
  for (const CourseSegment& seg : segs) {
    if (seg.name == "entry") lanes.push_back(cone_lane("entry", s, seg.length_ft, width_entry));
    if (seg.name == "offset") lanes.push_back(cone_lane("offset", s, seg.length_ft, width_offset));
    if (seg.name == "exit" || seg.name == "exit_end")
      lanes.push_back(cone_lane(seg.name.c_str(), s, seg.length_ft, width_exit));
    s += seg.length_ft;
  }
  return Course(std::move(segs), std::move(lanes));
}

std::vector<double> curvature_per_step(const Course& course, double speed_ft_per_s, double dt_s,
                                       std::int64_t steps, std::int64_t first_course_step) {
  if (!(std::isfinite(speed_ft_per_s) && speed_ft_per_s > 0.0))
    throw std::invalid_argument("curvature_per_step: speed_ft_per_s = " +
                                std::to_string(speed_ft_per_s) + " violates speed_ft_per_s > 0");
  if (!(std::isfinite(dt_s) && dt_s > 0.0))
    throw std::invalid_argument("curvature_per_step: dt_s = " + std::to_string(dt_s) +
                                " violates dt_s > 0");
  if (steps < 0 || first_course_step < 0)
    throw std::invalid_argument("curvature_per_step: steps = " + std::to_string(steps) +
                                ", first_course_step = " + std::to_string(first_course_step) +
                                " violate steps >= 0, first_course_step >= 0");
  std::vector<double> out(static_cast<std::size_t>(steps), 0.0);
  const auto segs = course.segments();
  const double h = speed_ft_per_s * dt_s;
  const double end = course.length_ft();
  std::size_t i = 0;  // the segment holding the step's start
  for (std::int64_t k = first_course_step; k < steps && !segs.empty(); ++k) {
    const double a = static_cast<double>(k - first_course_step) * h;
    const double b = static_cast<double>(k - first_course_step + 1) * h;
    if (a >= end) break;
    while (course.segment_start_ft(i + 1) <= a) ++i;
    const double seg_start = course.segment_start_ft(i);
    if (b <= course.segment_start_ft(i + 1)) {  // within one segment: the mean of a linear kappa
      out[static_cast<std::size_t>(k)] =
          0.5 * (curvature_in(segs[i], a - seg_start) + curvature_in(segs[i], b - seg_start));
      continue;
    }
    double integral = 0.0;
    for (std::size_t j = i; j < segs.size() && course.segment_start_ft(j) < b; ++j) {
      const double s0 = std::max(a, course.segment_start_ft(j));
      const double s1 = std::min(b, course.segment_start_ft(j + 1));
      const double start_j = course.segment_start_ft(j);
      integral += (s1 - s0) * 0.5 *
                  (curvature_in(segs[j], s0 - start_j) + curvature_in(segs[j], s1 - start_j));
    }
    out[static_cast<std::size_t>(k)] = integral / (b - a);
  }
  return out;
}

}  // namespace drivepop::engine
