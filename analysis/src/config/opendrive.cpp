// Reading an OpenDRIVE road's reference line into a course (config/opendrive.hpp): the XML with
// pugixml, each <geometry> checked and converted to a segment, the joins checked against the
// course's own poses.
#include "drivepop/analysis/config/opendrive.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <pugixml.hpp>

#include "drivepop/support/format.hpp"

namespace drivepop::analysis {

namespace {

// A number as a message shows it: the shortest text that reads back as the same double.
std::string num(double v) {
  return support::shortest(v);
}

// The file's text and where each of its lines starts, for naming an element's line.
class Source {
 public:
  explicit Source(const std::filesystem::path& file) : name_(file.string()) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec))
      throw std::invalid_argument(name_ + ": OpenDRIVE file violates: the file exists");
    if (std::filesystem::is_directory(file, ec))
      throw std::invalid_argument(name_ + ": OpenDRIVE file violates: a file, not a directory");
    std::ifstream in(file, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    if (!in && !in.eof())
      throw std::invalid_argument(name_ + ": OpenDRIVE file violates: readable");
    text_ = os.str();
  }

  const std::string& name() const { return name_; }
  const std::string& text() const { return text_; }

  // "<file>:<line>" of a byte offset into the text, "<file>" when the offset is unknown.
  std::string at(std::ptrdiff_t offset) const {
    if (offset < 0 || static_cast<std::size_t>(offset) > text_.size()) return name_;
    const auto end = text_.begin() + offset;
    return name_ + ":" + std::to_string(1 + std::count(text_.begin(), end, '\n'));
  }
  // "<file>:<line>:<column>" of a byte offset (the column from 1, in bytes).
  std::string at_column(std::ptrdiff_t offset) const {
    if (offset < 0 || static_cast<std::size_t>(offset) > text_.size()) return name_;
    const std::size_t o = static_cast<std::size_t>(offset);
    const std::size_t line_start = o == 0 ? 0 : text_.rfind('\n', o - 1);
    const std::size_t column = line_start == std::string::npos ? o + 1 : o - line_start;
    return at(offset) + ":" + std::to_string(column);
  }

 private:
  std::string name_;
  std::string text_;
};

// The element being read, for the refusals: "<file>:<line>: OpenDRIVE <what>: <message>".
class Context {
 public:
  Context(const Source& src, pugi::xml_node node, std::string what)
      : src_(src), node_(node), what_(std::move(what)) {}

  [[noreturn]] void fail(const std::string& message) const {
    throw std::invalid_argument(src_.at(node_.offset_debug()) + ": OpenDRIVE " + what_ + ": " +
                                message);
  }

  // The attribute as a finite number; a missing, empty or malformed one is refused.
  double number(const char* attribute) const {
    const pugi::xml_attribute a = node_.attribute(attribute);
    const std::string where = "<" + std::string(node_.name()) + "> attribute " + attribute;
    if (!a) fail(where + " violates: present");
    const std::string_view text = a.value();
    double v = 0.0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size())
      fail(where + " = \"" + std::string(text) + "\" violates: a number");
    if (!std::isfinite(v)) fail(where + " = \"" + std::string(text) + "\" violates: finite");
    return v;
  }

  pugi::xml_node node() const { return node_; }

 private:
  const Source& src_;
  pugi::xml_node node_;
  std::string what_;
};

std::string in_quotes(std::string_view s) {
  return "\"" + std::string(s) + "\"";
}

// The document's root <OpenDRIVE> after its header is checked.
pugi::xml_node checked_root(const Source& src, const pugi::xml_document& doc) {
  const pugi::xml_node root = doc.document_element();
  if (std::string_view(root.name()) != "OpenDRIVE")
    throw std::invalid_argument(src.at(root.offset_debug()) +
                                ": OpenDRIVE file violates: the root element is <OpenDRIVE> (it "
                                "is <" +
                                std::string(root.name()) + ">)");
  const pugi::xml_node header = root.child("header");
  if (!header)
    throw std::invalid_argument(src.at(root.offset_debug()) +
                                ": OpenDRIVE file violates: <OpenDRIVE> has a <header>");
  const Context h(src, header, "header");
  const double major = h.number("revMajor");
  if (major != 1.0) h.fail("revMajor = " + num(major) + " violates revMajor = 1");
  const double minor = h.number("revMinor");
  if (!(minor >= 0.0) || minor != std::floor(minor))
    h.fail("revMinor = " + num(minor) + " violates: an integer >= 0");
  return root;
}

// The road of that id, or the only road.
pugi::xml_node chosen_road(const Source& src, pugi::xml_node root,
                           const std::optional<std::string>& road_id) {
  std::vector<pugi::xml_node> roads;
  for (const pugi::xml_node r : root.children("road")) roads.push_back(r);
  std::string ids;
  for (const pugi::xml_node r : roads)
    ids += (ids.empty() ? "" : ", ") + in_quotes(r.attribute("id").value());
  if (road_id) {
    for (const pugi::xml_node r : roads)
      if (r.attribute("id").value() == *road_id) return r;
    throw std::invalid_argument(
        src.name() + ": OpenDRIVE road_id = " + in_quotes(*road_id) +
        " violates: a road of the file (its roads: " + (ids.empty() ? "none" : ids) + ")");
  }
  if (roads.size() != 1)
    throw std::invalid_argument(
        src.name() + ": OpenDRIVE file violates: " +
        (roads.empty() ? std::string("it has a <road>")
                       : "one road when no road_id is given (its roads: " + ids + ")"));
  return roads.front();
}

// A <geometry> as read: where it starts (m, rad), its length and its shape's curvatures (1/m).
struct Geometry {
  pugi::xml_node node;
  std::string shape;  // "line", "arc", "spiral"
  double s = 0, x = 0, y = 0, hdg = 0, length = 0, k0 = 0, k1 = 0;
};

// The elements any OpenDRIVE element may carry besides its content (the specification's
// additional data), not a shape.
bool additional_data(std::string_view name) {
  return name == "userData" || name == "include" || name == "dataQuality";
}

Geometry read_geometry(const Source& src, pugi::xml_node g, const std::string& road_what,
                       std::size_t index) {
  const Context attrs(src, g, road_what + ", geometry " + std::to_string(index));
  Geometry out;
  out.node = g;
  out.s = attrs.number("s");
  const Context c(
      src, g, road_what + ", geometry " + std::to_string(index) + " at s = " + num(out.s) + " m");
  out.x = c.number("x");
  out.y = c.number("y");
  out.hdg = c.number("hdg");
  out.length = c.number("length");
  if (!(out.length > 0.0)) c.fail("length = " + num(out.length) + " m violates length > 0");
  pugi::xml_node shape;
  for (const pugi::xml_node e : g.children()) {
    if (e.type() != pugi::node_element || additional_data(e.name())) continue;
    if (shape)
      c.fail("<" + std::string(e.name()) + "> after <" + shape.name() +
             "> violates: one shape per geometry");
    shape = e;
  }
  if (!shape) c.fail("<geometry> violates: it holds a shape (line, arc or spiral)");
  out.shape = shape.name();
  const Context s(
      src, shape,
      road_what + ", geometry " + std::to_string(index) + " at s = " + num(out.s) + " m");
  if (out.shape == "arc") {
    out.k0 = out.k1 = s.number("curvature");
  } else if (out.shape == "spiral") {
    out.k0 = s.number("curvStart");
    out.k1 = s.number("curvEnd");
  } else if (out.shape != "line") {
    s.fail("<" + out.shape + "> is not supported (line, arc, spiral only)");
  }
  return out;
}

double wrapped(double angle) {
  return std::remainder(angle, 2.0 * std::numbers::pi);
}

// s continuity and the road's length.
void check_lengths(const Source& src, pugi::xml_node road, const std::string& road_what,
                   const std::vector<Geometry>& geoms, const OpenDriveTolerances& tol) {
  for (std::size_t i = 0; i < geoms.size(); ++i) {
    const Geometry& g = geoms[i];
    const Context c(
        src, g.node,
        road_what + ", geometry " + std::to_string(i + 1) + " at s = " + num(g.s) + " m");
    const double expected = i == 0 ? 0.0 : geoms[i - 1].s + geoms[i - 1].length;
    if (std::abs(g.s - expected) > tol.s_m)
      c.fail("s = " + num(g.s) + " m violates s = " +
             (i == 0 ? std::string("0 (the reference line starts at s = 0)")
                     : num(expected) + " m (the previous geometry's s + length)") +
             " within " + num(tol.s_m) + " m");
  }
  if (!road.attribute("length")) return;
  const Context r(src, road, road_what);
  const double length = r.number("length");
  const double sum = geoms.back().s + geoms.back().length;
  if (std::abs(length - sum) > tol.s_m)
    r.fail("length = " + num(length) + " m violates length = " + num(sum) +
           " m (the last geometry's s + length) within " + num(tol.s_m) + " m");
}

// Every geometry after the first starts where the course ends that the ones before it make.
void check_poses(const Source& src, const std::string& road_what,
                 const std::vector<Geometry>& geoms, const engine::Course& course,
                 const OpenDriveTolerances& tol) {
  const Geometry& first = geoms.front();
  const double ch = std::cos(first.hdg), sh = std::sin(first.hdg);
  for (std::size_t i = 1; i < geoms.size(); ++i) {
    const Geometry& g = geoms[i];
    const engine::Course::Pose p = course.pose_at(course.segment_start_ft(i));
    const double x = first.x + engine::kMetresPerFoot * (ch * p.x_ft - sh * p.y_ft);
    const double y = first.y + engine::kMetresPerFoot * (sh * p.x_ft + ch * p.y_ft);
    const double hdg = first.hdg + p.heading_rad;
    const Context c(
        src, g.node,
        road_what + ", geometry " + std::to_string(i + 1) + " at s = " + num(g.s) + " m");
    const double d = std::hypot(g.x - x, g.y - y);
    if (d > tol.position_m)
      c.fail("x, y = " + num(g.x) + ", " + num(g.y) + " m violates: within " + num(tol.position_m) +
             " m of where the geometries before it end (" + num(x) + ", " + num(y) + " m; " +
             num(d) + " m apart)");
    const double dh = wrapped(g.hdg - hdg);
    if (std::abs(dh) > tol.heading_rad)
      c.fail("hdg = " + num(g.hdg) + " rad violates: within " + num(tol.heading_rad) +
             " rad of the heading where the geometries before it end (" + num(wrapped(hdg)) +
             " rad; " + num(dh) + " rad apart)");
  }
}

}  // namespace

OpenDriveRoad read_opendrive_road(const std::filesystem::path& file,
                                  const std::optional<std::string>& road_id,
                                  const OpenDriveTolerances& tolerances) {
  const Source src(file);
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(src.text().data(), src.text().size(),
                                                        pugi::parse_default, pugi::encoding_auto);
  if (!parsed)
    throw std::invalid_argument(src.at_column(parsed.offset) +
                                ": OpenDRIVE XML syntax error: " + parsed.description());
  const pugi::xml_node road = chosen_road(src, checked_root(src, doc), road_id);
  const std::string id = road.attribute("id").value();
  const std::string road_what = "road " + in_quotes(id);
  const pugi::xml_node plan = road.child("planView");
  if (!plan) Context(src, road, road_what).fail("<road> violates: it has a <planView>");
  std::vector<Geometry> geoms;
  for (const pugi::xml_node g : plan.children("geometry"))
    geoms.push_back(read_geometry(src, g, road_what, geoms.size() + 1));
  if (geoms.empty()) Context(src, plan, road_what).fail("<planView> violates: it has a <geometry>");
  check_lengths(src, road, road_what, geoms, tolerances);
  std::vector<engine::CourseSegment> segments;
  for (std::size_t i = 0; i < geoms.size(); ++i)
    segments.push_back(
        {"road " + id + " geometry " + std::to_string(i + 1) + " (" + geoms[i].shape + ")",
         geoms[i].length / engine::kMetresPerFoot, geoms[i].k0 * engine::kMetresPerFoot,
         geoms[i].k1 * engine::kMetresPerFoot});
  OpenDriveRoad out{id, engine::Course(std::move(segments)), geoms.front().x, geoms.front().y,
                    geoms.front().hdg};
  check_poses(src, road_what, geoms, out.course, tolerances);
  return out;
}

}  // namespace drivepop::analysis
