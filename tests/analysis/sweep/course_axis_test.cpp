// Courses as a sweep axis: a list of courses (a course.kind axis) and a course parameter swept
// per variant. Each variant's runs are those of its course configured alone (runs are pure
// functions of (seed, variant, driver, replicate): the course built without the axis, simulated
// at the variant's index); the file holds each variant's course (/course/variant_<v>) as the
// engine builds it alone, the per-segment datasets when every variant's course has the same
// segment names and, when not, an attribute saying why; the axis round-trips through the
// configuration's TOML and /variants as names; a resumed sweep writes the same bits.
#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/simulate.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"
#include "drivepop/engine/course.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

#include "../../app/same_bits.hpp"

namespace fs = std::filesystem;
using namespace drivepop;
using analysis::CourseKind;

namespace {

std::string course_axis_path(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_course_axis_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p.string();
}

// 8 drivers, 2 replicates, 10 s after 2 s at 80.67 ft/s (807 ft: every course below fits),
// a lead-in of 50 ft and an arc of radius 800 ft over 500 ft for the curved kinds.
analysis::Config base_study() {
  analysis::Config c;
  c.seed = 4;
  c.simulation.warmup_s = 2.0;
  c.simulation.duration_s = 10.0;
  c.replicates = 2;
  c.population.n = 8;
  c.course.lead_in_ft = 50.0;
  c.course.radius_ft = 800.0;
  c.course.arc_length_ft = 500.0;
  c.course.entry_length_ft = 100.0;
  c.course.exit_length_ft = 100.0;
  c.course.iso_offset_ft = 4.0;
  return c;
}

const std::vector<CourseKind> kKinds = {CourseKind::kStraight, CourseKind::kConstantRadius,
                                        CourseKind::kClothoidCurve, CourseKind::kIso3888_1};

analysis::Config kind_study() {
  analysis::Config c = base_study();
  analysis::SweepAxis a;
  a.course_kind = true;
  a.kinds = kKinds;
  c.sweep_axes = {a};
  return c;
}

analysis::Config radius_study() {
  analysis::Config c = base_study();
  c.course.kind = CourseKind::kConstantRadius;
  c.sweep_axes = {{analysis::resolve_param("course.radius_ft"), {-600.0, 900.0, 2500.0}}};
  return c;
}

}  // namespace

// A list of courses: variant v's runs (every measure, bit for bit) are those of its kind
// configured alone and simulated at index v; variant 0 (the straight road) is also the whole
// /runs of a separate one-course sweep.
TEST(CourseAxis, ListOfCoursesRunsAsEachCourseAlone) {
  const analysis::Config cfg = kind_study();
  const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
  const std::string p = course_axis_path("kinds.h5");
  const analysis::SweepReport rep = analysis::run_sweep(cfg, drivers, p);
  ASSERT_TRUE(rep.complete);
  const analysis::ResultsReader r(p);
  const analysis::RunsData runs = r.runs();
  ASSERT_EQ(runs.variants, kKinds.size());
  for (std::size_t v = 0; v < kKinds.size(); ++v) {
    analysis::Config alone = base_study();
    alone.course.kind = kKinds[v];
    const analysis::SimulationOutput s = analysis::simulate_drivers(alone, drivers, false, v);
    ASSERT_EQ(s.runs.size(), runs.drivers * runs.replicates);
    for (std::size_t n = 0; n < runs.drivers; ++n)
      for (std::size_t k = 0; k < runs.replicates; ++k)
        EXPECT_TRUE(engine::bitwise_equal(runs.at(v, n, k), s.at(n, k)))
            << analysis::to_string(kKinds[v]) << " driver " << n << " replicate " << k;
  }
  const std::string q = course_axis_path("straight.h5");
  ASSERT_TRUE(analysis::run_sweep(base_study(), drivers, q).complete);
  const analysis::RunsData straight = analysis::ResultsReader(q).runs();
  for (std::size_t i = 0; i < straight.measures.size(); ++i)
    EXPECT_TRUE(engine::bitwise_equal(straight.measures[i], runs.measures[i])) << "cell " << i;
  fs::remove_all(fs::path(p).parent_path());
}

// The kinds' courses have different segments: no /runs/segment_*, /summary/segment_* nor gates,
// /runs@per_segment says why; /course/variant_<v> for each curved kind (none for the straight
// road); /variants/course.kind holds the names, read back as names.
TEST(CourseAxis, ListOfCoursesHasNoSegmentAxisAndSaysWhy) {
  const analysis::Config cfg = kind_study();
  const std::string p = course_axis_path("kinds_layout.h5");
  ASSERT_TRUE(analysis::run_sweep(cfg, analysis::study::make_drivers(cfg), p).complete);
  const analysis::h5::File f = analysis::h5::File::open(p);
  const analysis::h5::Group runs = f.root().open_group("runs");
  EXPECT_FALSE(runs.exists("segment"));
  for (const auto& m : engine::kSegmentMeasureFields) EXPECT_FALSE(runs.exists(m.name));
  for (const auto& m : engine::kGateMeasureFields) EXPECT_FALSE(runs.exists(m.name));
  EXPECT_FALSE(f.root().open_group("summary").exists("segment_sdlp_p50"));
  ASSERT_TRUE(runs.has_attribute("per_segment"));
  EXPECT_NE(runs.string_attribute("per_segment").find("absent: variants 0 and 1"),
            std::string::npos);
  const analysis::h5::Group course = f.root().open_group("course");
  EXPECT_FALSE(course.is_group("variant_0"));
  for (std::size_t v = 1; v < kKinds.size(); ++v)
    EXPECT_TRUE(course.is_group("variant_" + std::to_string(v))) << v;
  EXPECT_EQ(course.open_group("variant_3").read_strings("cone_lane_name").size(), 4u);
  const analysis::Variants variants = analysis::ResultsReader(p).variants();
  ASSERT_EQ(variants.parameters.size(), 1u);
  EXPECT_EQ(variants.parameters[0].name, "course.kind");
  EXPECT_EQ(
      variants.parameters[0].names,
      (std::vector<std::string>{"straight", "constant_radius", "clothoid_curve", "iso3888_1"}));
  EXPECT_EQ(variants.labels[2], "course.kind=clothoid_curve");
  fs::remove_all(fs::path(p).parent_path());
}

// A radius axis: /course/variant_<v> is the arc the engine builds alone for that radius
// (curvature 1/r on the arc, the points of a circle of radius r about (lead_in, r)); the
// courses share their segment names, so /runs/segment_* (V, N, R, G) are written, equal to each
// variant simulated alone, and /summary/segment_* over them.
TEST(CourseAxis, RadiusAxisWritesEachCourseAndTheSegments) {
  const analysis::Config cfg = radius_study();
  const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
  const std::string p = course_axis_path("radius.h5");
  const analysis::SweepReport rep = analysis::run_sweep(cfg, drivers, p);
  ASSERT_TRUE(rep.complete);
  const analysis::h5::File f = analysis::h5::File::open(p);
  const analysis::h5::Group runs = f.root().open_group("runs");
  EXPECT_FALSE(runs.has_attribute("per_segment"));
  const std::vector<double> radii = cfg.sweep_axes[0].values;
  const std::size_t N = drivers.size(), R = 2;
  for (std::size_t v = 0; v < radii.size(); ++v) {
    const double r = radii[v];
    const analysis::h5::Group g =
        f.root().open_group("course").open_group("variant_" + std::to_string(v));
    const std::vector<double> s = g.read<double>("s").data, k = g.read<double>("curvature").data,
                              x = g.read<double>("x").data, y = g.read<double>("y").data;
    ASSERT_EQ(s.back(), 550.0);
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s[i] <= 50.0) {
        EXPECT_EQ(y[i], 0.0) << "the lead-in, s = " << s[i];
        continue;
      }
      EXPECT_DOUBLE_EQ(k[i], 1.0 / r) << "s = " << s[i];
      const double phi = (s[i] - 50.0) / r;  // the angle turned on the arc
      EXPECT_NEAR(x[i], 50.0 + r * std::sin(phi), 1e-9 * std::abs(r)) << "s = " << s[i];
      EXPECT_NEAR(y[i], r * (1.0 - std::cos(phi)), 1e-9 * std::abs(r)) << "s = " << s[i];
    }
    const std::vector<std::string> names = g.read_strings("segment_name");
    EXPECT_EQ(runs.read_strings("segment"), names);
    const std::size_t G = names.size();
    ASSERT_EQ(runs.open_dataset("segment_sdlp").dims(),
              (std::vector<hsize_t>{radii.size(), N, R, G}));
    const analysis::SimulationOutput alone = analysis::simulate_drivers(
        analysis::study::apply(cfg, rep.variant_list[v]), drivers, false, v);
    for (const auto& m : engine::kSegmentMeasureFields) {
      const std::vector<double> data = runs.read<double>(m.name).data;
      for (std::size_t i = 0; i < N * R * G; ++i)
        EXPECT_EQ(std::bit_cast<std::uint64_t>(data[v * N * R * G + i]),
                  std::bit_cast<std::uint64_t>(alone.segments[i].*m.member))
            << m.name << " variant " << v << " cell " << i / G;
    }
  }
  EXPECT_EQ(f.root().open_group("summary").open_dataset("segment_sdlp_p50").dims(),
            (std::vector<hsize_t>{radii.size(), 2}));
  fs::remove_all(fs::path(p).parent_path());
}

// Interrupted and resumed, a sweep over a list of courses and one over a radius write the same
// bits as uninterrupted ones (the checksums of the finished blocks verified on resume).
TEST(CourseAxis, ResumedSweepsWriteTheSameBits) {
  for (const analysis::Config& cfg : {kind_study(), radius_study()}) {
    const std::vector<engine::Driver> drivers = analysis::study::make_drivers(cfg);
    analysis::SweepOptions o;
    o.block_drivers = 3;
    const std::string ref = course_axis_path("reference.h5");
    ASSERT_TRUE(analysis::run_sweep(cfg, drivers, ref, o).complete);
    const std::string p = course_axis_path("resumed.h5");
    std::atomic<int> polls{0};
    o.cancelled = [&] { return ++polls > 2; };
    ASSERT_FALSE(analysis::run_sweep(cfg, drivers, p, o).complete);
    o.cancelled = nullptr;
    o.resume = true;
    ASSERT_TRUE(analysis::run_sweep(cfg, drivers, p, o).complete);
    SCOPED_TRACE(cfg.sweep_axes[0].key());
    drivepop::test::expect_same_bits(p, ref, {"runs", "summary"});
  }
  fs::remove_all(fs::temp_directory_path() /
                 ("drivepop_course_axis_test_" + std::to_string(::getpid())));
}

// The axis enters from TOML as kinds, is written back by to_toml as names (and read again to the
// same axis), makes a factorial grid with a numeric axis (/variants@grid_shape), and keeps the
// course keys that some course of the list uses.
TEST(CourseAxis, ListOfCoursesRoundTripsThroughTheConfiguration) {
  const analysis::Config c = analysis::parse_config(
      "[course]\nradius_ft = 900.0\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
      "values = [\"iso3888_1\", \"constant_radius\"]\n[[sweep.axis]]\n"
      "parameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 70.0, 80.0]\n",
      "c.toml");
  ASSERT_EQ(c.sweep_axes.size(), 2u);
  EXPECT_TRUE(c.sweep_axes[0].course_kind);
  EXPECT_EQ(c.sweep_axes[0].kinds,
            (std::vector<CourseKind>{CourseKind::kIso3888_1, CourseKind::kConstantRadius}));
  const std::string text = analysis::to_toml(c);
  EXPECT_NE(text.find("values = [\"iso3888_1\", \"constant_radius\"]"), std::string::npos) << text;
  EXPECT_NE(text.find("radius_ft = 900"), std::string::npos) << text;
  const analysis::Config back = analysis::parse_config(text, "back.toml");
  EXPECT_EQ(back.sweep_axes[0].kinds, c.sweep_axes[0].kinds);
  EXPECT_EQ(back.course.radius_ft, 900.0);
  const std::vector<analysis::study::Variant> v = analysis::study::expand_variants(c);
  ASSERT_EQ(v.size(), 6u);
  EXPECT_EQ(v[4].label, "course.kind=constant_radius vehicle.speed_ft_per_s=70");
  ASSERT_EQ(v[4].environment.course->segments().size(), 1u);  // no lead-in, no run-out
  EXPECT_EQ(v[4].environment.course->segments()[0].curvature_start_per_ft, 1.0 / 900.0);
  EXPECT_EQ(analysis::study::apply(c, v[1]).course.kind, CourseKind::kIso3888_1);

  analysis::Config small = c;
  small.population.n = 3;
  small.simulation.warmup_s = 1.0;
  small.simulation.duration_s = 20.0;  // the arc of 1000 ft at 60 ft/s: 16.7 s
  const std::string p = course_axis_path("grid.h5");
  ASSERT_TRUE(analysis::run_sweep(small, analysis::study::make_drivers(small), p).complete);
  const analysis::h5::File f = analysis::h5::File::open(p);
  const analysis::h5::Group variants = f.root().open_group("variants");
  EXPECT_EQ(variants.string_attribute("grid_axes"), "course.kind,vehicle.speed_ft_per_s");
  EXPECT_EQ(variants.int_array_attribute("grid_shape"), (std::vector<std::int64_t>{2, 3}));
  fs::remove_all(fs::path(p).parent_path());
}
