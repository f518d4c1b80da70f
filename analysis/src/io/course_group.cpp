// /course: the path sampled along s, its segments and its cone lanes as labelled arrays.
#include "drivepop/analysis/io/course_group.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "drivepop/analysis/io/labelled_array.hpp"

namespace drivepop::analysis {

namespace {

void write_path(h5::Group& g, const engine::Course& course) {
  const double step = course_sample_step_ft(course);
  const auto n = static_cast<std::size_t>(std::ceil(course.length_ft() / step)) + 1;
  std::vector<double> s(n), kappa(n), x(n), y(n), heading(n);
  for (std::size_t i = 0; i < n; ++i) {
    s[i] = i + 1 == n ? course.length_ft() : static_cast<double>(i) * step;
    const engine::Course::Pose p = course.pose_at(s[i]);
    kappa[i] = course.curvature_at(s[i]);
    x[i] = p.x_ft;
    y[i] = p.y_ft;
    heading[i] = p.heading_rad;
  }
  h5::Dataset scale = write_array(
      g, "s", s, {}, {"ft", "distance along the path the driver aims at, from the course's start"});
  scale.make_scale("s");
  write_array(g, "curvature", kappa, {},
              {"1/ft", "the path's curvature, > 0 bending to the left (+y)", {&scale}});
  write_array(g, "x", x, {}, {"ft", "the path's point, along the start's heading", {&scale}});
  write_array(g, "y", y, {},
              {"ft", "the path's point, to the left of the start's heading", {&scale}});
  write_array(g, "heading", heading, {},
              {"rad", "the path's tangent from +x, counter-clockwise", {&scale}});
}

void write_segments(h5::Group& g, const engine::Course& course) {
  const auto segs = course.segments();
  const h5::Dataset scale = g.write_index_scale("segment", segs.size(), "the course's segments");
  std::vector<std::string> names;
  std::vector<double> start, length, k0, k1;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    names.push_back(segs[i].name);
    start.push_back(course.segment_start_ft(i));
    length.push_back(segs[i].length_ft);
    k0.push_back(segs[i].curvature_start_per_ft);
    k1.push_back(segs[i].curvature_end_per_ft);
  }
  write_array(g, "segment_name", names, {"", "the segment's name", {&scale}});
  write_array(g, "segment_s_start", start, {}, {"ft", "s at the segment's start", {&scale}});
  write_array(g, "segment_length", length, {}, {"ft", "the segment's length", {&scale}});
  write_array(g, "segment_curvature_start", k0, {},
              {"1/ft", "curvature at the segment's start", {&scale}});
  write_array(g, "segment_curvature_end", k1, {},
              {"1/ft", "curvature at the segment's end (linear in s between)", {&scale}});
}

void write_cone_lanes(h5::Group& g, const engine::Course& course) {
  const auto lanes = course.cone_lanes();
  const h5::Dataset scale =
      g.write_index_scale("cone_lane", lanes.size(), "the course's cone lanes (ISO 3888 gates)");
  std::vector<std::string> names;
  std::vector<double> s0, s1, right, left;
  for (const engine::ConeLane& l : lanes) {
    names.push_back(l.name);
    s0.push_back(l.s_start_ft);
    s1.push_back(l.s_end_ft);
    right.push_back(l.right_edge_ft);
    left.push_back(l.left_edge_ft);
  }
  write_array(g, "cone_lane_name", names, {"", "the cone lane's name", {&scale}});
  write_array(g, "cone_lane_s_start", s0, {}, {"ft", "s where the cone lane starts", {&scale}});
  write_array(g, "cone_lane_s_end", s1, {}, {"ft", "s where the cone lane ends", {&scale}});
  write_array(
      g, "cone_lane_right_edge", right, {},
      {"ft", "the lane's right edge, offset from the path along its normal (> 0 left)", {&scale}});
  write_array(
      g, "cone_lane_left_edge", left, {},
      {"ft", "the lane's left edge, offset from the path along its normal (> 0 left)", {&scale}});
}

}  // namespace

double course_sample_step_ft(const engine::Course& course) {
  return course.length_ft() > 10000.0 ? course.length_ft() / 10000.0 : 1.0;
}

namespace {
void write_course_group(h5::Group g, const engine::Course& course) {
  g.set_attribute("description",
                  "the course: the path the driver aims at from the start of the measurement "
                  "window, its segments and cone lanes (docs/science/model.md)");
  g.set_attribute("length_ft", course.length_ft());
  write_path(g, course);
  write_segments(g, course);
  write_cone_lanes(g, course);
}

std::vector<std::string> segment_names(const engine::Course& c) {
  std::vector<std::string> out;
  for (const engine::CourseSegment& s : c.segments()) out.push_back(s.name);
  return out;
}
}  // namespace

void write_course(h5::Group root, const engine::Course& course) {
  write_course_group(root.create_group("course"), course);
}

namespace {
// Whether two courses are the same path: the same segments and cone lanes, member by member.
bool same_course(const engine::Course& a, const engine::Course& b) {
  const auto sa = a.segments(), sb = b.segments();
  const auto la = a.cone_lanes(), lb = b.cone_lanes();
  return std::equal(sa.begin(), sa.end(), sb.begin(), sb.end(),
                    [](const engine::CourseSegment& x, const engine::CourseSegment& y) {
                      return x.name == y.name && x.length_ft == y.length_ft &&
                             x.curvature_start_per_ft == y.curvature_start_per_ft &&
                             x.curvature_end_per_ft == y.curvature_end_per_ft;
                    }) &&
         std::equal(la.begin(), la.end(), lb.begin(), lb.end(),
                    [](const engine::ConeLane& x, const engine::ConeLane& y) {
                      return x.name == y.name && x.s_start_ft == y.s_start_ft &&
                             x.s_end_ft == y.s_end_ft && x.right_edge_ft == y.right_edge_ft &&
                             x.left_edge_ft == y.left_edge_ft;
                    });
}
}  // namespace

void write_variant_courses(h5::Group root,
                           std::span<const std::shared_ptr<const engine::Course>> courses) {
  h5::Group g = root.create_group("course");
  g.set_attribute("description",
                  "the variants drive different courses: variant_<v> is variant v's course (as "
                  "/course of a sweep on one course); none for a variant on the straight road; "
                  "variants on the same course share its group (hard links)");
  g.set_attribute("variants", static_cast<std::int64_t>(courses.size()));
  for (std::size_t v = 0; v < courses.size(); ++v) {
    if (!courses[v]) continue;
    const std::string name = "variant_" + std::to_string(v);
    std::size_t first = 0;  // the first variant on the same course
    while (first < v && !(courses[first] && same_course(*courses[first], *courses[v]))) ++first;
    if (first < v)
      g.link("variant_" + std::to_string(first), name);
    else
      write_course_group(g.create_group(name), *courses[v]);
  }
}

SharedSegments shared_segments(std::span<const std::shared_ptr<const engine::Course>> courses) {
  SharedSegments out;
  if (courses.empty()) return out;
  out.cone_lanes = std::all_of(courses.begin(), courses.end(),
                               [](const auto& c) { return c && !c->cone_lanes().empty(); });
  const auto names = [](const std::shared_ptr<const engine::Course>& c) {
    return c ? segment_names(*c) : std::vector<std::string>{};
  };
  const std::vector<std::string> first = names(courses.front());
  for (std::size_t v = 1; v < courses.size(); ++v)
    if (names(courses[v]) != first) {
      out.why_not =
          "absent: variants 0 and " + std::to_string(v) +
          " drive courses with different segments (names or number; the straight road has "
          "none), so the runs have no common segment axis; the whole-run measures are written";
      return out;
    }
  if (!first.empty()) out.course = courses.front().get();
  return out;
}

}  // namespace drivepop::analysis
