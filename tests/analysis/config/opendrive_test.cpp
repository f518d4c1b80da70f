// Reading an OpenDRIVE road into a course: drivepop's own test road (clothoid_road.xodr, written
// with its x, y, hdg by make_clothoid_road.py from SciPy's Fresnel integrals) against the same
// course built from segments, and each malformed variant refused with its culprit named.
#include "drivepop/analysis/config/opendrive.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"

using namespace drivepop::analysis;
namespace engine = drivepop::engine;
namespace fs = std::filesystem;

namespace {

const fs::path kRoad =
    fs::path(DRIVEPOP_TEST_DATA_DIR) / "config" / "opendrive" / "clothoid_road.xodr";

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class OpenDriveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drivepop_opendrive_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    road_ = read_text(kRoad);
    ASSERT_FALSE(road_.empty()) << kRoad;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A file of `text` in the test's directory.
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  // The test road with the first `from` replaced by `to`.
  std::string edited(const std::string& from, const std::string& to) const {
    std::string t = road_;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return t;
  }
  // The refusal of reading `text` as file `name` (road_id if given), or "accepted".
  std::string refusal(const std::string& name, const std::string& text,
                      const std::optional<std::string>& road_id = std::nullopt) const {
    try {
      read_opendrive_road(write(name, text), road_id);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  }

  fs::path dir_;
  std::string road_;
};

// The pieces of make_clothoid_road.py, in metres, converted as the reader documents.
engine::Course course_from_segments() {
  struct Piece {
    const char* shape;
    double length_m, k0_per_m, k1_per_m;
  };
  const Piece pieces[] = {{"line", 20.0, 0.0, 0.0},
                          {"spiral", 30.0, 0.0, 0.02},
                          {"arc", 25.0, 0.02, 0.02},
                          {"spiral", 30.0, 0.02, -0.01},
                          {"line", 40.0, 0.0, 0.0}};
  std::vector<engine::CourseSegment> segments;
  int i = 0;
  for (const Piece& p : pieces)
    segments.push_back({"road 7 geometry " + std::to_string(++i) + " (" + p.shape + ")",
                        p.length_m / 0.3048, p.k0_per_m * 0.3048, p.k1_per_m * 0.3048});
  return engine::Course(std::move(segments));
}

}  // namespace

// The road reads as the course built from the same segments: the same names, lengths and
// curvatures, bit for bit, so the same curvature at every step of a run; the reader's own
// continuity check passed against SciPy's poses, and the start pose is the file's.
TEST_F(OpenDriveTest, TheTestRoadIsTheCourseBuiltFromItsSegments) {
  const OpenDriveRoad road = read_opendrive_road(kRoad);
  const engine::Course expected = course_from_segments();
  EXPECT_EQ(road.road_id, "7");
  EXPECT_EQ(road.x_m, 12.5);
  EXPECT_EQ(road.y_m, -4.0);
  EXPECT_EQ(road.hdg_rad, 0.3);
  ASSERT_EQ(road.course.segments().size(), expected.segments().size());
  for (std::size_t i = 0; i < expected.segments().size(); ++i) {
    const engine::CourseSegment& a = road.course.segments()[i];
    const engine::CourseSegment& b = expected.segments()[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.length_ft, b.length_ft) << a.name;
    EXPECT_EQ(a.curvature_start_per_ft, b.curvature_start_per_ft) << a.name;
    EXPECT_EQ(a.curvature_end_per_ft, b.curvature_end_per_ft) << a.name;
  }
  EXPECT_EQ(road.course.segments()[2].name, "road 7 geometry 3 (arc)");
  EXPECT_EQ(road.course.length_ft(), expected.length_ft());
  EXPECT_NEAR(road.course.length_ft(), 145.0 / 0.3048, 1e-9);
  // The default study's speed and step over the whole course and past it.
  const std::int64_t steps = 700;
  EXPECT_EQ(engine::curvature_per_step(road.course, 80.67, 0.01, steps, 100),
            engine::curvature_per_step(expected, 80.67, 0.01, steps, 100));
  // The arc: kappa = 0.02 / m = 0.006096 / ft.
  EXPECT_NEAR(road.course.curvature_at(62.5 / 0.3048), 0.02 * 0.3048, 1e-15);
}

// The reader's pose check is a check: the committed poses pass with a margin far inside the
// tolerance (SciPy's Fresnel integrals and the course's quadrature agree), and the road is read
// with a tolerance a thousand times tighter than the default too.
TEST_F(OpenDriveTest, TheContinuityCheckPassesOnTheFresnelPoses) {
  OpenDriveTolerances tight;
  tight.position_m = 1e-9;
  tight.heading_rad = 1e-12;
  tight.s_m = 1e-12;
  EXPECT_NO_THROW(read_opendrive_road(kRoad, std::nullopt, tight));
  EXPECT_NO_THROW(read_opendrive_road(kRoad, std::string("7")));
}

TEST_F(OpenDriveTest, UnsupportedShapesAreRefusedNamingElementRoadAndS) {
  const std::string arc = "<arc curvature=\"0.02\"/>";
  const std::string para =
      "<paramPoly3 aU=\"0\" bU=\"1\" cU=\"0\" dU=\"0\" aV=\"0\" bV=\"0\" cV=\"0\" dV=\"0\" "
      "pRange=\"arcLength\"/>";
  EXPECT_EQ(refusal("p.xodr", edited(arc, para)),
            (dir_ / "p.xodr").string() +
                ":14: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <paramPoly3> is not "
                "supported (line, arc, spiral only)");
  EXPECT_EQ(refusal("q.xodr", edited(arc, "<poly3 a=\"0\" b=\"0\" c=\"0\" d=\"0\"/>")),
            (dir_ / "q.xodr").string() +
                ":14: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <poly3> is not supported "
                "(line, arc, spiral only)");
  EXPECT_NE(
      refusal("r.xodr", edited(arc, arc + "<line/>"))
          .find("geometry 3 at s = 50 m: <line> after <arc> violates: one shape per geometry"),
      std::string::npos);
  EXPECT_NE(refusal("e.xodr", edited(arc, ""))
                .find(":13: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <geometry> violates: it "
                      "holds a shape"),
            std::string::npos);
}

TEST_F(OpenDriveTest, AGapInSIsRefused) {
  const std::string msg = refusal("gap.xodr", edited("s=\"50.0\"", "s=\"50.5\""));
  EXPECT_EQ(msg, (dir_ / "gap.xodr").string() +
                     ":13: OpenDRIVE road \"7\", geometry 3 at s = 50.5 m: s = 50.5 m violates s "
                     "= 50 m (the previous geometry's s + length) within 0.001 m");
  EXPECT_NE(
      refusal("s0.xodr", edited("s=\"0.0\" x", "s=\"1.0\" x"))
          .find(
              "geometry 1 at s = 1 m: s = 1 m violates s = 0 (the reference line starts at s = 0)"),
      std::string::npos);
  EXPECT_NE(refusal("len.xodr", edited("length=\"145.0\"", "length=\"146.0\""))
                .find(":5: OpenDRIVE road \"7\": length = 146 m violates length = 145 m"),
            std::string::npos);
}

TEST_F(OpenDriveTest, AWrongHeadingOrPositionIsRefused) {
  const std::string msg = refusal("hdg.xodr", edited("hdg=\"1.1\"", "hdg=\"1.11\""));
  EXPECT_EQ(msg.rfind((dir_ / "hdg.xodr").string() +
                          ":16: OpenDRIVE road \"7\", geometry 4 at s = 75 m: hdg = 1.11 rad "
                          "violates: within 1e-05 rad of the heading where the geometries before "
                          "it end (1.1",
                      0),
            0u)
      << msg;
  // hdg written modulo 2 pi is the same heading.
  EXPECT_EQ(
      refusal("wrap.xodr",
              edited("hdg=\"1.1\"", "hdg=\"" + std::to_string(1.1 - 2 * std::numbers::pi) + "\"")),
      "accepted");
  const std::string pos = refusal("xy.xodr", edited("x=\"75.45732286478122\"", "x=\"75.46\""));
  EXPECT_NE(pos.find(":16: OpenDRIVE road \"7\", geometry 4 at s = 75 m: x, y = 75.46, "
                     "32.13116412066141 m violates: within 0.001 m of where the geometries "
                     "before it end (75.4573"),
            std::string::npos)
      << pos;
}

TEST_F(OpenDriveTest, BrokenXmlIsRefusedWithItsLine) {
  // pugixml's byte offset as line:column: the mismatched end tag on line 22.
  EXPECT_EQ(refusal("broken.xodr", edited("</planView>", "</plan>")),
            (dir_ / "broken.xodr").string() +
                ":22:7: OpenDRIVE XML syntax error: Start-end tags mismatch");
  EXPECT_NE(
      refusal("cut.xodr", road_.substr(0, road_.find("<arc"))).find("OpenDRIVE XML syntax error"),
      std::string::npos);
}

TEST_F(OpenDriveTest, MissingOrBadAttributesAreRefused) {
  const std::string f = (dir_ / "a.xodr").string();
  EXPECT_EQ(refusal("a.xodr", edited(" hdg=\"0.6\"", "")),
            f + ":13: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <geometry> attribute hdg "
                "violates: present");
  EXPECT_EQ(refusal("a.xodr", edited("length=\"25.0\"", "length=\"-25.0\"")),
            f + ":13: OpenDRIVE road \"7\", geometry 3 at s = 50 m: length = -25 m violates "
                "length > 0");
  EXPECT_EQ(refusal("a.xodr", edited("length=\"25.0\"", "length=\"nan\"")),
            f + ":13: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <geometry> attribute length "
                "= \"nan\" violates: finite");
  EXPECT_EQ(refusal("a.xodr", edited("curvature=\"0.02\"", "curvature=\"0.02x\"")),
            f + ":14: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <arc> attribute curvature = "
                "\"0.02x\" violates: a number");
  EXPECT_EQ(refusal("a.xodr", edited("curvEnd=\"0.02\"", "")),
            f + ":11: OpenDRIVE road \"7\", geometry 2 at s = 20 m: <spiral> attribute curvEnd "
                "violates: present");
}

TEST_F(OpenDriveTest, TheHeaderAndTheRoadChoiceAreChecked) {
  const std::string f = (dir_ / "h.xodr").string();
  EXPECT_EQ(refusal("h.xodr", edited("revMajor=\"1\"", "revMajor=\"2\"")),
            f + ":4: OpenDRIVE header: revMajor = 2 violates revMajor = 1");
  std::string other = edited("<OpenDRIVE>", "<OpenSCENARIO>");
  other.replace(other.find("</OpenDRIVE>"), 12, "</OpenSCENARIO>");
  EXPECT_EQ(refusal("h.xodr", other),
            f + ":3: OpenDRIVE file violates: the root element is <OpenDRIVE> (it is "
                "<OpenSCENARIO>)");
  // Two roads: without road_id the choice is ambiguous, with one it is made.
  const std::size_t a = road_.find("  <road "), b = road_.find("  </road>") + 10;
  std::string second = road_.substr(a, b - a);
  second.replace(second.find("id=\"7\""), 6, "id=\"8\"");
  std::string two = road_;
  two.insert(b, second);
  EXPECT_EQ(refusal("two.xodr", two),
            (dir_ / "two.xodr").string() +
                ": OpenDRIVE file violates: one road when no road_id is given (its roads: \"7\", "
                "\"8\")");
  EXPECT_EQ(refusal("two.xodr", two, "8"), "accepted");
  EXPECT_EQ(refusal("two.xodr", two, "9"),
            (dir_ / "two.xodr").string() +
                ": OpenDRIVE road_id = \"9\" violates: a road of the file (its roads: \"7\", "
                "\"8\")");
  EXPECT_EQ(read_opendrive_road(write("two.xodr", two), std::string("8")).course.segments()[0].name,
            "road 8 geometry 1 (line)");
}

TEST_F(OpenDriveTest, AMissingFileIsRefused) {
  const fs::path missing = dir_ / "none.xodr";
  try {
    read_opendrive_road(missing);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              missing.string() + ": OpenDRIVE file violates: the file exists");
  }
}

// course.kind = "opendrive": the configuration names the file (relative to the configuration's
// directory) and the road; load_config reads the road once and the study's course is that road.
TEST_F(OpenDriveTest, AConfigurationDrivesTheRoadOfItsFile) {
  fs::copy_file(kRoad, dir_ / "road.xodr");
  const fs::path cfg = write("study.toml",
                             "[course]\nkind = \"opendrive\"\nopendrive_file = \"road.xodr\"\n"
                             "road_id = \"7\"\n");
  const Config c = load_config(cfg.string());
  const std::shared_ptr<const engine::Course> course = make_course(c);
  ASSERT_TRUE(course);
  EXPECT_EQ(engine::curvature_per_step(*course, 80.67, 0.01, 700, 100),
            engine::curvature_per_step(course_from_segments(), 80.67, 0.01, 700, 100));
  EXPECT_NO_THROW(validate(c));
  // Written back as given, and read again from that text with the study's directory.
  const std::string text = to_toml(c);
  EXPECT_NE(text.find("opendrive_file = \"road.xodr\""), std::string::npos) << text;
  Config again = parse_config(text, "again.toml");
  load_course_files(again, dir_.string());
  EXPECT_EQ(make_course(again)->length_ft(), course->length_ft());
}

TEST_F(OpenDriveTest, AConfigurationsRoadRefusalsNameTheKeyAndTheFile) {
  const auto refused = [&](const std::string& toml) {
    try {
      (void)load_config(write("bad.toml", toml).string());
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string cfg = (dir_ / "bad.toml").string();
  EXPECT_EQ(refused("[course]\nkind = \"opendrive\"\nopendrive_file = \"none.xodr\"\n"),
            cfg + ":3: course.opendrive_file = \"none.xodr\" violates: " +
                (dir_ / "none.xodr").string() + ": OpenDRIVE file violates: the file exists");
  EXPECT_EQ(refused("[course]\nkind = \"opendrive\"\n"),
            cfg + ":2: course.kind = \"opendrive\" violates: needs course.opendrive_file");
  write("p.xodr", edited("<arc curvature=\"0.02\"/>", "<poly3 a=\"0\" b=\"0\" c=\"0\" d=\"0\"/>"));
  EXPECT_EQ(refused("[course]\nkind = \"opendrive\"\nopendrive_file = \"p.xodr\"\n"),
            cfg + ":3: course.opendrive_file = \"p.xodr\" violates: " + (dir_ / "p.xodr").string() +
                ":14: OpenDRIVE road \"7\", geometry 3 at s = 50 m: <poly3> is not supported "
                "(line, arc, spiral only)");
  try {
    (void)parse_config("[course]\nopendrive_file = \"road.xodr\"\n", "s.toml");
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "s.toml:2: course.opendrive_file = \"road.xodr\" violates: does "
                 "nothing with course.kind = \"straight\"");
  }
}
