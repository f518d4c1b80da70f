// The [course] section: each kind builds the engine's course from its keys, keys that do nothing
// are inactive, the straight road writes nothing new, the section round-trips through to_toml,
// course keys are sweep axes whose variants carry their own course.
#include "drivepop/analysis/config/course.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/study/study.hpp"

using namespace drivepop::analysis;
namespace engine = drivepop::engine;

namespace {

std::string refusal(const std::string& text) {
  try {
    parse_config(text, "c.toml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

void expect_same_segments(const engine::Course& a, const engine::Course& b) {
  ASSERT_EQ(a.segments().size(), b.segments().size());
  for (std::size_t i = 0; i < a.segments().size(); ++i) {
    EXPECT_EQ(a.segments()[i].name, b.segments()[i].name) << i;
    EXPECT_EQ(a.segments()[i].length_ft, b.segments()[i].length_ft) << i;
    EXPECT_EQ(a.segments()[i].curvature_start_per_ft, b.segments()[i].curvature_start_per_ft) << i;
    EXPECT_EQ(a.segments()[i].curvature_end_per_ft, b.segments()[i].curvature_end_per_ft) << i;
  }
  ASSERT_EQ(a.cone_lanes().size(), b.cone_lanes().size());
  for (std::size_t i = 0; i < a.cone_lanes().size(); ++i) {
    EXPECT_EQ(a.cone_lanes()[i].s_start_ft, b.cone_lanes()[i].s_start_ft) << i;
    EXPECT_EQ(a.cone_lanes()[i].left_edge_ft, b.cone_lanes()[i].left_edge_ft) << i;
  }
}

}  // namespace

TEST(CourseConfig, TheStraightRoadAddsNothing) {
  const Config c = parse_config("", "empty.toml");
  EXPECT_EQ(c.course.kind, CourseKind::kStraight);
  EXPECT_EQ(make_course(c), nullptr);
  EXPECT_EQ(make_environment(c).course, nullptr);
  EXPECT_EQ(to_toml(c).find("course"), std::string::npos);  // files as before courses
  for (const ParameterRow& row : study::base_parameters(c))
    EXPECT_NE(row.key.rfind("course.", 0), 0u) << row.key;
  for (const std::string& key : numeric_keys())
    if (key.rfind("course.", 0) == 0) {
      EXPECT_FALSE(key_is_active(c, key)) << key;
    }
  EXPECT_TRUE(key_is_active(c, "course.kind"));
  EXPECT_EQ(refusal("[course]\nkind = \"straight\"\n"), "accepted");
}

TEST(CourseConfig, EachKindBuildsItsCourseFromItsKeys) {
  const Config r = parse_config(
      "[course]\nkind = \"constant_radius\"\nlead_in_ft = 100\nradius_ft = -800\n"
      "arc_length_ft = 400\nrun_out_ft = 50\n",
      "c.toml");
  expect_same_segments(*make_course(r), engine::constant_radius_course(100, -800, 400, 50));
  const Config k = parse_config(
      "[course]\nkind = \"clothoid_curve\"\nradius_ft = 600\nentry_length_ft = 120\n"
      "exit_length_ft = 80\narc_length_ft = 300\n",
      "c.toml");
  expect_same_segments(*make_course(k), engine::clothoid_curve_course(0, 120, 600, 300, 80, 0));
  const Config iso = parse_config(
      "[course]\nkind = \"iso3888_1\"\niso_offset_ft = -12\n[lane]\nvehicle_width_ft = 5.5\n",
      "c.toml");
  expect_same_segments(*make_course(iso), engine::iso3888_1_course(5.5, -12, 0, 0));
  const Config def = parse_config("[course]\nkind = \"iso3888_1\"\n", "c.toml");
  expect_same_segments(*make_course(def), engine::iso3888_1_course());
  const Config seg = parse_config(
      "[course]\nkind = \"segments\"\n[[course.segment]]\nname = \"in\"\nlength_ft = 50\n"
      "[[course.segment]]\nlength_ft = 100\ncurvature_start_per_ft = 0.002\n"
      "[[course.segment]]\nname = \"out\"\nlength_ft = 70\ncurvature_start_per_ft = 0.002\n"
      "curvature_end_per_ft = -0.001\n",
      "c.toml");
  // A segment without a name is "segment_<n>"; without curvature_end_per_ft, an arc.
  expect_same_segments(*make_course(seg), engine::Course({{"in", 50, 0, 0},
                                                          {"segment_2", 100, 0.002, 0.002},
                                                          {"out", 70, 0.002, -0.001}}));
}

TEST(CourseConfig, RoundTripsThroughToml) {
  for (const char* text :
       {"[course]\nkind = \"clothoid_curve\"\nradius_ft = 0.1\nlead_in_ft = 3.3\n",
        "[course]\nkind = \"iso3888_1\"\nrun_out_ft = 10\n",
        "[course]\nkind = \"segments\"\n[[course.segment]]\nname = \"a \\\"b\\\"\"\n"
        "length_ft = 0.1\ncurvature_start_per_ft = 1e-5\ncurvature_end_per_ft = -3e-4\n"
        "[[course.segment]]\nlength_ft = 20\n"}) {
    const Config a = parse_config(text, "c.toml");
    const Config b = parse_config(to_toml(a), "again.toml");
    EXPECT_EQ(to_toml(a), to_toml(b)) << text;
    EXPECT_EQ(b.course.kind, a.course.kind);
    expect_same_segments(*make_course(a), *make_course(b));
  }
}

TEST(CourseConfig, KeysActOnlyWithTheirKind) {
  const Config c = parse_config("[course]\nkind = \"iso3888_1\"\n", "c.toml");
  EXPECT_TRUE(key_is_active(c, "course.iso_offset_ft"));
  EXPECT_TRUE(key_is_active(c, "course.lead_in_ft"));
  EXPECT_FALSE(key_is_active(c, "course.radius_ft"));
  EXPECT_EQ(refusal("[course]\nkind = \"iso3888_1\"\narc_length_ft = 10\n"),
            "c.toml:3: course.arc_length_ft = 10 violates: does nothing with course.kind = "
            "\"iso3888_1\"");
  EXPECT_EQ(refusal("[course]\nkind = \"segments\"\nlead_in_ft = 10\n[[course.segment]]\n"
                    "length_ft = 1\n"),
            "c.toml:3: course.lead_in_ft = 10 violates: does nothing with course.kind = "
            "\"segments\"");
  // The double integrator has no speed key on the straight road; on a course it is driven at it.
  const std::string di = "[vehicle]\nmodel = \"double_integrator\"\nspeed_ft_per_s = 60\n";
  EXPECT_NE(refusal(di), "accepted");
  EXPECT_EQ(refusal(di + "[course]\nkind = \"constant_radius\"\n"), "accepted");
  const Config d = parse_config(di + "[course]\nkind = \"constant_radius\"\n", "c.toml");
  EXPECT_NE(to_toml(d).find("speed_ft_per_s = 60"), std::string::npos);
}

TEST(CourseConfig, TheWindowMustCoverTheCourse) {
  // 2000 ft at 80 ft/s: 25 s.
  const std::string course =
      "[vehicle]\nspeed_ft_per_s = 80\n[course]\nkind = \"constant_radius\"\n"
      "arc_length_ft = 2000\n";
  EXPECT_EQ(refusal(course + "[simulation]\nduration_s = 25\n"), "accepted");
  EXPECT_EQ(refusal(course + "[simulation]\nduration_s = 24.99\n"),
            "c.toml:7: simulation.duration_s = 24.99 violates duration_s >= the course's length "
            "/ speed (2000 ft / 80 ft/s = 25 s): the measurement window must cover the course");
}

TEST(CourseConfig, CourseKeysAreSweepAxesAndEachVariantHasItsCourse) {
  const Config c = parse_config(
      "[population]\nn = 2\n[course]\nkind = \"clothoid_curve\"\n[[sweep.axis]]\n"
      "parameter = \"course.radius_ft\"\nvalues = [500.0, -2000.0]\n",
      "c.toml");
  const std::vector<study::Variant> v = study::expand_variants(c);
  ASSERT_EQ(v.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_NE(v[i].environment.course, nullptr);
    EXPECT_EQ(v[i].environment.course->curvature_at(300.0), 1.0 / (i == 0 ? 500.0 : -2000.0));
  }
  EXPECT_EQ(resolve_param("course.radius_ft").units(), "ft");
  // Swept, the radius is no base parameter; the other active course keys are.
  std::vector<std::string> keys;
  for (const ParameterRow& row : study::base_parameters(c)) keys.push_back(row.key);
  EXPECT_EQ(std::count(keys.begin(), keys.end(), "course.radius_ft"), 0);
  EXPECT_EQ(std::count(keys.begin(), keys.end(), "course.entry_length_ft"), 1);
  EXPECT_EQ(std::count(keys.begin(), keys.end(), "course.iso_offset_ft"), 0);
}
