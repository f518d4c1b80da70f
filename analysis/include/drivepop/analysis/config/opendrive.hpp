#pragma once
// A road of an ASAM OpenDRIVE file (.xodr) as a course: the reference line of the road's
// <planView>, each <geometry> one segment of an engine::Course. Read with pugixml.
//
// What is read: the <header>'s revMajor (1; any revMinor), the chosen <road> (by its id; without
// one, the file's only road), and its <planView>'s <geometry s x y hdg length> elements in
// order, each holding exactly one shape:
//   <line/>                        a line: curvature 0;
//   <arc curvature="k"/>           an arc: curvature k (1/m, > 0 bends left, counter-clockwise);
//   <spiral curvStart curvEnd/>    a clothoid: curvature linear in s from curvStart to curvEnd.
// <poly3>, <paramPoly3> and any other shape are refused. Units: lengths m -> ft by / 0.3048
// (engine::kMetresPerFoot, exact), curvatures 1/m -> 1/ft by * 0.3048; the course starts at s = 0
// at the first geometry's start. Geometry i (from 1) becomes the segment named
// "road <id> geometry <i> (<shape>)".
//
// Checked, with the tolerances of OpenDriveTolerances: the first geometry starts at s = 0;
// s_i + length_i = s_{i+1}; the road's length attribute (when given) is the sum of the lengths;
// every geometry after the first starts where the course built from the ones before it ends:
// its x, y within position_m and its hdg within heading_rad (modulo 2 pi) of
// engine::Course::pose_at at its s, that pose placed in the file's frame by the first geometry's
// x, y and hdg. Every refusal is one std::invalid_argument line naming the file (with the line
// of the element when known), the road, the element and its s, and the rule:
//   "road.xodr:12: OpenDRIVE road \"3\", geometry 2 at s = 30 m: <paramPoly3> is not supported
//    (line, arc, spiral only)".
// Not read: lanes, elevation, superelevation, junctions, links; the reference line is the path
// (a lane's centre lies at a lateral offset from it).

#include <filesystem>
#include <optional>
#include <string>

#include "drivepop/engine/course.hpp"

namespace drivepop::analysis {

// How far the stored start of a geometry may lie from where the previous ones end. The defaults
// are a millimetre and the heading that moves a point 1 mm over 100 m: far below anything a
// driver on a 12-ft lane could feel, far above the rounding of the coordinates that authoring
// tools write (17 significant digits by the specification's advice; the sample roads of esmini,
// checked by hand, agree to 2e-5 m and 2e-12 rad).
struct OpenDriveTolerances {
  double s_m = 1e-3;          // s_i + length_i against s_{i+1}, and the road's length
  double position_m = 1e-3;   // |(x, y) - pose_at(s)|
  double heading_rad = 1e-5;  // |hdg - heading_at(s)| modulo 2 pi
};

struct OpenDriveRoad {
  std::string road_id;
  engine::Course course;
  // The first geometry's start in the file's frame (m, rad): where the course's (0, 0) lies and
  // where its +x points.
  double x_m = 0.0;
  double y_m = 0.0;
  double hdg_rad = 0.0;
};

// The road `road_id` of the file (none: the file's only road; several roads are refused, listing
// their ids) as a course. Throws std::invalid_argument for a missing or unreadable file, an XML
// syntax error (with its line and column), a missing or malformed attribute, a non-finite value,
// a length <= 0, a shape other than line, arc and spiral, and a discontinuity beyond
// `tolerances`.
OpenDriveRoad read_opendrive_road(const std::filesystem::path& file,
                                  const std::optional<std::string>& road_id = std::nullopt,
                                  const OpenDriveTolerances& tolerances = {});

}  // namespace drivepop::analysis
