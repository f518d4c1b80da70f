// Courses: clothoid poses against SciPy's (and mpmath's) Fresnel integrals
// (tests/engine/reference/course_clothoid_reference.csv, the output of make_course_reference.py),
// arcs against the circle, the ISO 3888-1 track against the standard's numbers as
// docs/science/model.md reads them, curvature per step against integrals by hand, the mirror,
// and the refusals.
#include "drivepop/engine/course.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace drivepop::engine;

namespace {

constexpr double kFtPerM = 1.0 / 0.3048;

struct ReferenceRow {
  std::string name;
  double k0, k1, length, s, x, y, heading, x_mp, y_mp;
};

std::vector<ReferenceRow> read_reference() {
  std::ifstream in(std::string(DRIVEPOP_TEST_DATA_DIR) +
                   "/reference/course_clothoid_reference.csv");
  std::vector<ReferenceRow> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream is(line);
    ReferenceRow r;
    is >> r.name >> r.k0 >> r.k1 >> r.length >> r.s >> r.x >> r.y >> r.heading >> r.x_mp >> r.y_mp;
    EXPECT_TRUE(is) << line;
    rows.push_back(r);
  }
  return rows;
}

// The pose `p` (relative to a start at the origin heading along +x) moved to start at `start`.
Course::Pose placed(const Course::Pose& start, const Course::Pose& p) {
  const double c = std::cos(start.heading_rad), s = std::sin(start.heading_rad);
  return {start.x_ft + c * p.x_ft - s * p.y_ft, start.y_ft + s * p.x_ft + c * p.y_ft,
          start.heading_rad + p.heading_rad};
}

Course negated(const Course& c) {
  std::vector<CourseSegment> segs(c.segments().begin(), c.segments().end());
  for (CourseSegment& s : segs) {
    s.curvature_start_per_ft = -s.curvature_start_per_ft;
    s.curvature_end_per_ft = -s.curvature_end_per_ft;
  }
  return Course(std::move(segs));
}

}  // namespace

// Quadrature error: 10-point Gauss-Legendre on panels of at most 0.5 rad of heading is far below
// 1e-12 ft here; the reference's own (SciPy against mpmath) is 1.1e-13 ft (its header).
TEST(Course, ClothoidPosesMatchFresnelIntegrals) {
  const std::vector<ReferenceRow> rows = read_reference();
  ASSERT_EQ(rows.size(), 49u);
  for (const ReferenceRow& r : rows) {
    const Course c({{r.name, r.length, r.k0, r.k1}});
    const Course::Pose p = c.pose_at(r.s);
    EXPECT_NEAR(p.x_ft, r.x, 1e-11) << r.name << " s " << r.s;
    EXPECT_NEAR(p.y_ft, r.y, 1e-11) << r.name << " s " << r.s;
    EXPECT_NEAR(p.x_ft, r.x_mp, 1e-11) << r.name << " s " << r.s;
    EXPECT_NEAR(p.y_ft, r.y_mp, 1e-11) << r.name << " s " << r.s;
    EXPECT_NEAR(p.heading_rad, r.heading, 1e-14 * (1.0 + std::abs(r.heading))) << r.name;
    EXPECT_NEAR(c.heading_at(r.s), r.heading, 1e-14 * (1.0 + std::abs(r.heading))) << r.name;
  }
}

// The same clothoids after a line and an arc: the reference moved rigidly to the arc's end, which
// lies on the circle (closed form).
TEST(Course, ClothoidAfterALineAndAnArcIsTheReferenceMoved) {
  const double radius = 400.0, arc = 300.0;
  Course::Pose start;
  start.heading_rad = arc / radius;
  start.x_ft = 120.0 + radius * std::sin(start.heading_rad);
  start.y_ft = radius * (1.0 - std::cos(start.heading_rad));
  for (const ReferenceRow& r : read_reference()) {
    const Course c({{"line", 120.0, 0.0, 0.0},
                    {"arc", arc, 1.0 / radius, 1.0 / radius},
                    {r.name, r.length, r.k0, r.k1}});
    const Course::Pose p = c.pose_at(120.0 + arc + r.s);
    const Course::Pose q = placed(start, {r.x_mp, r.y_mp, r.heading});
    EXPECT_NEAR(p.x_ft, q.x_ft, 1e-10) << r.name << " s " << r.s;
    EXPECT_NEAR(p.y_ft, q.y_ft, 1e-10) << r.name << " s " << r.s;
    EXPECT_NEAR(p.heading_rad, q.heading_rad, 1e-13) << r.name << " s " << r.s;
  }
}

TEST(Course, ArcPosesLieOnTheCircle) {
  for (double radius : {500.0, -500.0, 50.0}) {
    const Course c = constant_radius_course(100.0, radius, 800.0, 100.0);
    ASSERT_EQ(c.segments().size(), 3u);
    EXPECT_EQ(c.length_ft(), 1000.0);
    for (double s = 0.0; s <= 1100.0; s += 12.5) {
      const Course::Pose p = c.pose_at(s);
      const double phi = std::clamp(s - 100.0, 0.0, 800.0) / radius;
      const double tail = s > 900.0 ? s - 900.0 : (s < 100.0 ? s - 100.0 : 0.0);
      const double x = 100.0 + radius * std::sin(phi) + tail * std::cos(phi);
      const double y = radius * (1.0 - std::cos(phi)) + tail * std::sin(phi);
      EXPECT_NEAR(p.x_ft, x, 1e-10 * std::abs(radius)) << radius << " s " << s;
      EXPECT_NEAR(p.y_ft, y, 1e-10 * std::abs(radius)) << radius << " s " << s;
      EXPECT_NEAR(p.heading_rad, phi, 1e-14) << radius << " s " << s;
      EXPECT_EQ(c.heading_at(s), p.heading_rad) << radius << " s " << s;
    }
  }
}

// Below the threshold (the quadratic term's heading <= 1e-14 rad) a clothoid is an arc of its
// mean curvature; just above it the quadrature agrees with that arc to within the neglected term.
TEST(Course, ATinyCurvatureSlopeIsAnArc) {
  const double k = 1.0 / 300.0, length = 200.0;
  const Course arc({{"arc", length, k, k}});
  for (double dk : {1e-19, 1e-16, 1e-13}) {
    const Course c({{"c", length, k, k + dk}});
    const Course::Pose p = c.pose_at(length), q = arc.pose_at(length);
    const double bound = 1e-12 + dk * length * length;  // the term's lateral effect, generously
    EXPECT_NEAR(p.x_ft, q.x_ft, bound) << dk;
    EXPECT_NEAR(p.y_ft, q.y_ft, bound) << dk;
  }
}

TEST(Course, CurvatureAtIsLinearWithinEachSegmentAndZeroOutside) {
  const Course c = clothoid_curve_course(50.0, 100.0, -250.0, 200.0, 80.0, 30.0);
  ASSERT_EQ(c.segments().size(), 5u);
  const double k = -1.0 / 250.0;
  EXPECT_EQ(c.curvature_at(-1.0), 0.0);
  EXPECT_EQ(c.curvature_at(25.0), 0.0);
  EXPECT_EQ(c.curvature_at(50.0), 0.0);  // the entry's start
  EXPECT_DOUBLE_EQ(c.curvature_at(75.0), 0.25 * k);
  EXPECT_EQ(c.curvature_at(150.0), k);  // the arc's start
  EXPECT_EQ(c.curvature_at(300.0), k);
  EXPECT_DOUBLE_EQ(c.curvature_at(410.0), 0.25 * k);
  EXPECT_EQ(c.curvature_at(430.0), 0.0);  // run_out
  EXPECT_EQ(c.curvature_at(460.0), 0.0);  // the end
  EXPECT_EQ(c.curvature_at(461.0), 0.0);
  const Course last({{"c", 10.0, 0.0, 0.02}});
  EXPECT_EQ(last.curvature_at(10.0), 0.02);  // at length_ft: the last segment's end value
  EXPECT_EQ(last.curvature_at(std::nextafter(10.0, 11.0)), 0.0);
}

TEST(Course, StraightCourses) {
  const Course none = straight_course();
  EXPECT_TRUE(none.straight());
  EXPECT_EQ(none.length_ft(), 0.0);
  const Course::Pose p = none.pose_at(123.0);
  EXPECT_EQ(p.x_ft, 123.0);
  EXPECT_EQ(p.y_ft, 0.0);
  EXPECT_EQ(p.heading_rad, 0.0);
  EXPECT_TRUE(Course({{"a", 10.0, 0.0, 0.0}, {"b", 5.0, 0.0, 0.0}}).straight());
  EXPECT_FALSE(Course({{"a", 10.0, 0.0, 1e-9}}).straight());
  EXPECT_FALSE(constant_radius_course(0.0, 1000.0, 100.0, 0.0).straight());
  EXPECT_FALSE(iso3888_1_course().straight());
}

// The ISO 3888-1 track as docs/science/model.md reads the standard: sections of 15, 30, 25, 25,
// 15, 15 m along the road, cone lanes over sections 1, 3, 5, 6 of widths 1.1 W + 0.25,
// 1.2 W + 0.25, 1.3 W + 0.25 m, the offset lane's centre line 3.5 m (the parameter) from the
// entry lane's, the exit lanes on the entry lane's centre line.
TEST(Course, Iso3888_1MatchesTheStandardsNumbers) {
  struct Case {
    double width_ft, offset_ft, lead_in_ft;
  };
  for (const Case& k : {Case{6.0, 3.5 * kFtPerM, 0.0}, Case{1.5 * kFtPerM, 3.5 * kFtPerM, 0.0},
                        Case{6.0, -3.5 * kFtPerM, 0.0}, Case{6.0, 4.0 * kFtPerM, 100.0}}) {
    const Course c = iso3888_1_course(k.width_ft, k.offset_ft, k.lead_in_ft, 20.0);
    const double w_m = k.width_ft * 0.3048;
    const double widths_m[] = {1.1 * w_m + 0.25, 1.2 * w_m + 0.25, 1.3 * w_m + 0.25,
                               1.3 * w_m + 0.25};
    const double x_start_m[] = {0.0, 45.0, 95.0, 110.0}, x_end_m[] = {15.0, 70.0, 110.0, 125.0};
    const double centre_ft[] = {0.0, k.offset_ft, 0.0, 0.0};
    const char* names[] = {"entry", "offset", "exit", "exit_end"};
    ASSERT_EQ(c.cone_lanes().size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
      const ConeLane& lane = c.cone_lanes()[i];
      EXPECT_EQ(lane.name, names[i]);
      EXPECT_NEAR(lane.left_edge_ft - lane.right_edge_ft, widths_m[i] * kFtPerM, 1e-12);
      EXPECT_NEAR(lane.left_edge_ft + lane.right_edge_ft, 0.0, 1e-15);  // centred on the path
      for (const auto& [s, x_m] :
           {std::pair{lane.s_start_ft, x_start_m[i]}, std::pair{lane.s_end_ft, x_end_m[i]}}) {
        const Course::Pose p = c.pose_at(s);
        EXPECT_NEAR(p.x_ft, k.lead_in_ft + x_m * kFtPerM, 1e-9) << names[i];
        EXPECT_NEAR(p.y_ft, centre_ft[i], 1e-9) << names[i];
        EXPECT_NEAR(p.heading_rad, 0.0, 1e-13) << names[i];
        EXPECT_EQ(c.curvature_at(s), 0.0) << names[i];
      }
    }
    // The S's: curvature continuous and piecewise linear (each segment's end the next's start),
    // heading back to zero, arc length a little over the section's 30 and 25 m.
    const auto segs = c.segments();
    ASSERT_EQ(segs.size(), 13u + (k.lead_in_ft > 0.0 ? 1u : 0u));
    for (std::size_t i = 0; i + 1 < segs.size(); ++i)
      EXPECT_EQ(segs[i].curvature_end_per_ft, segs[i + 1].curvature_start_per_ft) << i;
    const double s2 = c.cone_lanes()[1].s_start_ft - c.cone_lanes()[0].s_end_ft;
    const double s4 = c.cone_lanes()[2].s_start_ft - c.cone_lanes()[1].s_end_ft;
    EXPECT_GT(s2, 30.0 * kFtPerM);
    EXPECT_LT(s2, 30.5 * kFtPerM);
    EXPECT_GT(s4, 25.0 * kFtPerM);
    EXPECT_LT(s4, 25.5 * kFtPerM);
    EXPECT_NEAR(c.length_ft(), k.lead_in_ft + 20.0 + 70.0 * kFtPerM + s2 + s4, 1e-9);
    const Course::Pose end = c.pose_at(c.length_ft());
    EXPECT_NEAR(end.x_ft, k.lead_in_ft + 125.0 * kFtPerM + 20.0, 1e-9);
    EXPECT_NEAR(end.y_ft, 0.0, 1e-9);
    // The first S bends towards the offset lane first.
    const double first_peak = segs[k.lead_in_ft > 0.0 ? 2 : 1].curvature_end_per_ft;
    EXPECT_GT(first_peak * k.offset_ft, 0.0);
  }
}

TEST(Course, Iso3888_1SegmentNames) {
  const Course c = iso3888_1_course(6.0, 3.5 * kFtPerM, 10.0, 10.0);
  std::vector<std::string> names;
  for (const CourseSegment& s : c.segments()) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"lead_in", "entry", "change_1", "change_2", "change_3",
                                             "change_4", "offset", "change_back_1", "change_back_2",
                                             "change_back_3", "change_back_4", "exit", "exit_end",
                                             "run_out"}));
}

// Step k covers [u dt (k - first), u dt (k - first + 1)]; the mean of a piecewise-linear
// curvature over it, integrated by hand.
TEST(Course, CurvaturePerStepIsTheMeanOverEachStep) {
  // A lead-in of 10 ft, an arc of 20 ft at 0.01 per ft; steps of 1.5 ft, the course from step 1.
  const Course arc = constant_radius_course(10.0, 100.0, 20.0, 0.0);
  const std::vector<double> v = curvature_per_step(arc, 10.0, 0.15, 25, 1);
  ASSERT_EQ(v.size(), 25u);
  for (int k = 0; k <= 6; ++k) EXPECT_EQ(v[k], 0.0) << k;    // before the course and on the lead-in
  EXPECT_NEAR(v[7], 0.01 * 0.5 / 1.5, 1e-17);                // [9, 10.5]: 0.5 ft of the arc
  for (int k = 8; k <= 20; ++k) EXPECT_EQ(v[k], 0.01) << k;  // inside the arc: exactly kappa
  for (int k = 21; k < 25; ++k) EXPECT_EQ(v[k], 0.0) << k;   // past the course's end

  // A clothoid 0 -> 0.03 over 10 ft, steps of 4 ft from step 0: means 0.006, 0.018, and over
  // [8, 12] the integral of 0.003 s from 8 to 10 (0.054) over 4 ft.
  const Course spiral({{"c", 10.0, 0.0, 0.03}});
  const std::vector<double> w = curvature_per_step(spiral, 40.0, 0.1, 4, 0);
  EXPECT_NEAR(w[0], 0.006, 1e-17);
  EXPECT_NEAR(w[1], 0.018, 1e-17);
  EXPECT_NEAR(w[2], 0.054 / 4.0, 1e-17);
  EXPECT_EQ(w[3], 0.0);

  // A step over three segments (arc 0.02 for 1 ft, clothoid 0.02 -> -0.01 over 2 ft, arc -0.01):
  // integral over [0, 5] = 0.02 + 2 * 0.005 - 0.01 * 2 = 0.01, mean 0.002.
  const Course three({{"a", 1.0, 0.02, 0.02}, {"b", 2.0, 0.02, -0.01}, {"c", 7.0, -0.01, -0.01}});
  EXPECT_NEAR(curvature_per_step(three, 50.0, 0.1, 1, 0)[0], 0.002, 1e-17);
}

// The sum of mean curvature times step length is the heading change over the steps (exactly the
// integral): the ISO track's heading returns to zero, an arc's is its angle.
TEST(Course, CurvaturePerStepIntegratesToTheHeading) {
  for (const Course& c :
       {iso3888_1_course(), clothoid_curve_course(30.0, 120.0, 700.0, 260.0, 90.0, 40.0)}) {
    const double u = 72.9, dt = 0.01;
    const auto n = static_cast<std::int64_t>(std::ceil(c.length_ft() / (u * dt))) + 20;
    const std::vector<double> v = curvature_per_step(c, u, dt, n, 7);
    double heading = 0.0;
    for (double k : v) heading += k * u * dt;
    EXPECT_NEAR(heading, c.heading_at(c.length_ft()), 1e-13);
    EXPECT_EQ(v[static_cast<std::size_t>(n - 1)], 0.0);
  }
}

// Negating every curvature negates kappa, y and the heading and keeps x, bit for bit.
TEST(Course, MirrorNegatesCurvatureAndLateralPosition) {
  const std::pair<Course, Course> pairs[] = {
      {constant_radius_course(50.0, 800.0, 600.0, 50.0),
       constant_radius_course(50.0, -800.0, 600.0, 50.0)},
      {clothoid_curve_course(50.0, 150.0, 400.0, 300.0, 150.0, 50.0),
       clothoid_curve_course(50.0, 150.0, -400.0, 300.0, 150.0, 50.0)},
      {iso3888_1_course(6.0, 3.5 * kFtPerM), iso3888_1_course(6.0, -3.5 * kFtPerM)},
      {iso3888_1_course(), negated(iso3888_1_course())},
  };
  for (const auto& [left, right] : pairs) {
    ASSERT_EQ(left.length_ft(), right.length_ft());
    for (double s = -10.0; s <= left.length_ft() + 10.0; s += 0.37) {
      EXPECT_EQ(right.curvature_at(s), -left.curvature_at(s)) << s;
      const Course::Pose p = left.pose_at(s), q = right.pose_at(s);
      EXPECT_EQ(q.x_ft, p.x_ft) << s;
      EXPECT_EQ(q.y_ft, -p.y_ft) << s;
      EXPECT_EQ(q.heading_rad, -p.heading_rad) << s;
    }
    const std::vector<double> a = curvature_per_step(left, 80.67, 0.01, 2000, 3);
    const std::vector<double> b = curvature_per_step(right, 80.67, 0.01, 2000, 3);
    for (std::size_t k = 0; k < a.size(); ++k) EXPECT_EQ(b[k], -a[k]) << k;
  }
}

namespace {
template <class F>
CourseError course_error(F&& f) {
  try {
    f();
  } catch (const CourseError& e) {
    return e;
  }
  ADD_FAILURE() << "no CourseError";
  return CourseError(CourseError::Item::kParameter, 0, "", "", 0.0, "");
}
}  // namespace

TEST(Course, RefusesSegmentsAndConeLanesThatAreNotValid) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double length : {0.0, -1.0, nan, inf}) {
    const CourseError e = course_error([&] {
      Course({{"a", 10.0, 0.0, 0.0}, {"b", length, 0.0, 0.0}});
    });
    EXPECT_EQ(e.item(), CourseError::Item::kSegment);
    EXPECT_EQ(e.index(), 1u);
    EXPECT_EQ(e.member(), "length_ft");
    EXPECT_EQ(e.rule(), "length_ft > 0 and finite");
  }
  EXPECT_STREQ(course_error([] {
                 Course({{"a", -2.0, 0.0, 0.0}});
               }).what(),
               "CourseSegment[0]::length_ft = -2 violates length_ft > 0 and finite");
  EXPECT_EQ(course_error([&] {
              Course({{"a", 1.0, nan, 0.0}});
            }).member(),
            "curvature_start_per_ft");
  EXPECT_EQ(course_error([&] { Course({{"a", 1.0, 0.0, inf}}); }).member(), "curvature_end_per_ft");

  const std::vector<CourseSegment> line = {{"a", 100.0, 0.0, 0.0}};
  const auto lane_error = [&](ConeLane lane) {
    return course_error([&] { Course(line, {{"ok", 0.0, 10.0, -1.0, 1.0}, lane}); });
  };
  EXPECT_EQ(lane_error({"x", -1.0, 10.0, -1.0, 1.0}).member(), "s_start_ft");
  EXPECT_EQ(lane_error({"x", 10.0, 10.0, -1.0, 1.0}).member(), "s_end_ft");
  EXPECT_EQ(lane_error({"x", 10.0, 100.5, -1.0, 1.0}).member(), "s_end_ft");
  EXPECT_EQ(lane_error({"x", 10.0, 20.0, nan, 1.0}).member(), "right_edge_ft");
  EXPECT_EQ(lane_error({"x", 10.0, 20.0, 1.0, 1.0}).member(), "left_edge_ft");
  const CourseError e = lane_error({"x", 10.0, 20.0, 1.0, 0.5});
  EXPECT_EQ(e.item(), CourseError::Item::kConeLane);
  EXPECT_EQ(e.index(), 1u);
  EXPECT_EQ(e.value(), 0.5);
  EXPECT_NO_THROW(Course(line, {{"whole", 0.0, 100.0, -1.0, 1.0}}));
}

TEST(Course, BuiltInsRefuseTheirParameters) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto member = [](auto&& f) {
    const CourseError e = course_error(f);
    EXPECT_EQ(e.item(), CourseError::Item::kParameter);
    return e.context() + "::" + e.member();
  };
  EXPECT_EQ(member([] { constant_radius_course(0.0, 0.0, 100.0, 0.0); }),
            "constant_radius_course::radius_ft");
  EXPECT_EQ(member([&] { constant_radius_course(0.0, nan, 100.0, 0.0); }),
            "constant_radius_course::radius_ft");
  EXPECT_EQ(member([] { constant_radius_course(0.0, 100.0, 0.0, 0.0); }),
            "constant_radius_course::arc_length_ft");
  EXPECT_EQ(member([] { constant_radius_course(-1.0, 100.0, 10.0, 0.0); }),
            "constant_radius_course::lead_in_ft");
  EXPECT_EQ(member([] { constant_radius_course(0.0, 100.0, 10.0, -1.0); }),
            "constant_radius_course::run_out_ft");
  EXPECT_EQ(member([] { clothoid_curve_course(0.0, -1.0, 100.0, 10.0, 10.0, 0.0); }),
            "clothoid_curve_course::entry_length_ft");
  EXPECT_EQ(member([] { clothoid_curve_course(0.0, 0.0, 100.0, 0.0, 0.0, 0.0); }),
            "clothoid_curve_course::arc_length_ft");
  EXPECT_EQ(member([] { iso3888_1_course(0.0); }), "iso3888_1_course::vehicle_width_ft");
  EXPECT_EQ(member([] { iso3888_1_course(6.0, 0.0); }), "iso3888_1_course::offset_ft");
  EXPECT_EQ(member([] { iso3888_1_course(6.0, 33.0); }), "iso3888_1_course::offset_ft");
  EXPECT_NO_THROW(iso3888_1_course(6.0, -32.8));
  EXPECT_EQ(member([] { iso3888_1_course(6.0, 10.0, -5.0); }), "iso3888_1_course::lead_in_ft");
  // Zero-length pieces are left out.
  EXPECT_EQ(clothoid_curve_course(0.0, 0.0, 100.0, 10.0, 0.0, 0.0).segments().size(), 1u);
}

TEST(Course, CurvaturePerStepRefusesItsArguments) {
  const Course c = constant_radius_course(0.0, 100.0, 10.0, 0.0);
  EXPECT_THROW(curvature_per_step(c, 0.0, 0.01, 10, 0), std::invalid_argument);
  EXPECT_THROW(curvature_per_step(c, 80.0, std::numeric_limits<double>::quiet_NaN(), 10, 0),
               std::invalid_argument);
  EXPECT_THROW(curvature_per_step(c, 80.0, 0.01, -1, 0), std::invalid_argument);
  EXPECT_THROW(curvature_per_step(c, 80.0, 0.01, 10, -1), std::invalid_argument);
  EXPECT_EQ(curvature_per_step(c, 80.0, 0.01, 10, 20), std::vector<double>(10, 0.0));
  EXPECT_EQ(curvature_per_step(straight_course(), 80.0, 0.01, 3, 0), std::vector<double>(3, 0.0));
}
