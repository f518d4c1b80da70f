// /course (analysis/src/io/course_group.cpp): the sampled path against the engine's poses, the
// segments and cone lanes as written, every array labelled (units, description, its scale); a
// study's results header carries the course only when every variant drives the same one.
#include "drivepop/analysis/io/course_group.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/study/study.hpp"

using namespace drivepop::analysis;
namespace engine = drivepop::engine;
namespace fs = std::filesystem;

namespace {

fs::path temp_file(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_course_group_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

}  // namespace

TEST(CourseGroup, WritesThePathSegmentsAndConeLanesLabelled) {
  const engine::Course c = engine::iso3888_1_course(6.0, engine::kIso3888OffsetFt, 20.0, 0.0);
  const fs::path path = temp_file("iso.h5");
  {
    h5::File f = h5::File::create(path.string());
    write_course(f.root(), c);
  }
  const h5::File f = h5::File::open(path.string());
  const h5::Group g = f.root().open_group("course");
  EXPECT_DOUBLE_EQ(g.attribute<double>("length_ft"), c.length_ft());
  const std::vector<double> s = g.open_dataset("s").read<double>().data;
  ASSERT_EQ(s.size(), static_cast<std::size_t>(std::ceil(c.length_ft())) + 1);
  EXPECT_EQ(s.front(), 0.0);
  EXPECT_EQ(s[1], 1.0);
  EXPECT_EQ(s.back(), c.length_ft());
  const std::vector<double> x = g.open_dataset("x").read<double>().data;
  const std::vector<double> y = g.open_dataset("y").read<double>().data;
  const std::vector<double> k = g.open_dataset("curvature").read<double>().data;
  for (std::size_t i = 0; i < s.size(); i += 37) {
    EXPECT_EQ(x[i], c.pose_at(s[i]).x_ft) << i;
    EXPECT_EQ(y[i], c.pose_at(s[i]).y_ft) << i;
    EXPECT_EQ(k[i], c.curvature_at(s[i])) << i;
  }
  EXPECT_NEAR(y.back(), 0.0, 1e-9);
  EXPECT_EQ(g.read_strings("segment_name").front(), "lead_in");
  EXPECT_EQ(g.read_strings("segment_name").size(), c.segments().size());
  EXPECT_EQ(g.open_dataset("segment_s_start").read<double>().data[1], 20.0);
  EXPECT_EQ(g.read_strings("cone_lane_name"),
            (std::vector<std::string>{"entry", "offset", "exit", "exit_end"}));
  EXPECT_EQ(g.open_dataset("cone_lane_left_edge").read<double>().data[1],
            c.cone_lanes()[1].left_edge_ft);
  const h5::Dataset s_scale = g.open_dataset("s"), seg = g.open_dataset("segment"),
                    lane = g.open_dataset("cone_lane");
  for (const std::string& name : g.children()) {
    const h5::Dataset ds = g.open_dataset(name);
    EXPECT_TRUE(ds.has_attribute("description")) << name;
    if (ds.is_scale()) continue;
    const h5::Dataset& scale = name.starts_with("segment")     ? seg
                               : name.starts_with("cone_lane") ? lane
                                                               : s_scale;
    EXPECT_TRUE(ds.is_attached(scale, 0)) << name;
    if (!ds.is_string()) {
      EXPECT_FALSE(ds.units().empty()) << name;
    }
  }
  fs::remove_all(path.parent_path());
}

TEST(CourseGroup, TheStudysHeaderCarriesASharedCourseOnly) {
  EXPECT_EQ(study::results_header(parse_config("", "c.toml"), "").course, nullptr);
  const Config iso = parse_config("[course]\nkind = \"iso3888_1\"\n", "c.toml");
  ASSERT_NE(study::results_header(iso, "").course, nullptr);
  EXPECT_EQ(study::results_header(iso, "").course->length_ft(),
            engine::iso3888_1_course().length_ft());
  const Config swept = parse_config(
      "[course]\nkind = \"constant_radius\"\n[[sweep.axis]]\nparameter = \"course.radius_ft\"\n"
      "values = [500.0, 900.0]\n",
      "c.toml");
  EXPECT_EQ(study::results_header(swept, "").course, nullptr);
  const Config width = parse_config(
      "[course]\nkind = \"iso3888_1\"\n[[sweep.axis]]\nparameter = \"lane.vehicle_width_ft\"\n"
      "values = [5.0, 6.0]\n",
      "c.toml");
  EXPECT_EQ(study::results_header(width, "").course, nullptr);
  const Config speed = parse_config(
      "[course]\nkind = \"iso3888_1\"\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
      "values = [60.0, 70.0]\n",
      "c.toml");
  EXPECT_NE(study::results_header(speed, "").course, nullptr);
}
