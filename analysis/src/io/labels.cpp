#include "labels.hpp"

#include <algorithm>
#include <array>
#include <numeric>
#include <stdexcept>
#include <variant>

#include "drivepop/analysis/io/labelled_array.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis::labels {

namespace {

enum class Dim { variant, driver, replicate, segment };

constexpr std::array<std::string_view, 4> kDimNames = {"variant", "driver", "replicate", "segment"};
constexpr std::array<std::string_view, 4> kDimDescriptions = {
    "variant index v: row v of /variants, the RunKey variant of its runs",
    "driver index n: row n of /drivers, the RunKey driver of its runs",
    "replicate index r: the independent noise realisation of a (variant, driver) pair",
    "segment index g: segment g of /course"};

std::string_view name_of(Dim d) {
  return kDimNames[static_cast<std::size_t>(d)];
}

// The shapes a labelled group's datasets may have, in dimensions; the first that matches wins.
std::vector<std::vector<Dim>> shapes_of(std::string_view group) {
  using enum Dim;
  if (group == "drivers") return {{driver}};
  if (group == "variants") return {{variant}};
  if (group == "summary") return {{variant}, {variant, segment}};
  if (group == "runs")
    return {{variant, driver, replicate}, {variant, driver, replicate, segment}, {variant}};
  if (group == "adaptation") return {{variant, driver}, {driver}};
  return {};
}

std::optional<std::size_t> extent(const Extents& e, Dim d) {
  switch (d) {
    case Dim::variant:
      return e.variants;
    case Dim::driver:
      return e.drivers;
    case Dim::replicate:
      return e.replicates;
    case Dim::segment:
      return e.segments;
  }
  return std::nullopt;
}

bool matches(const std::vector<hsize_t>& dims, const std::vector<Dim>& shape, const Extents& e) {
  if (dims.size() != shape.size()) return false;
  for (std::size_t i = 0; i < dims.size(); ++i) {
    const std::optional<std::size_t> n = extent(e, shape[i]);
    if (!n || *n != dims[i]) return false;
  }
  return true;
}

// The scale of dimension d in group g: opened, or written as int64 0..n-1 and made a scale.
h5::Dataset require_scale(h5::Group& g, Dim d, std::size_t n) {
  const std::string_view name = name_of(d);
  if (g.exists(name)) {
    h5::Dataset ds = g.open_dataset(name);
    if (!ds.is_scale())
      throw std::logic_error("results file: " + ds.where() + " exists but is not the scale of '" +
                             std::string(name) + "'");
    return ds;
  }
  return g.write_index_scale(name, n, kDimDescriptions[static_cast<std::size_t>(d)]);
}

// Names of the datasets (not subgroups) of g.
std::vector<std::string> datasets_of(const h5::Group& g) {
  std::vector<std::string> out;
  for (const std::string& name : g.children())
    if (!g.is_group(name)) out.push_back(name);
  return out;
}

// The descriptions of the documented datasets (docs/guide/results-format.md) that other writers add
// to a labelled group through ResultsWriter::file(); given where a writer set none.
struct KnownDescription {
  std::string_view path, description;
};
constexpr std::array<KnownDescription, 9> kKnownDescriptions = {{
    {"/adaptation/gain_factor",
     "factor applied to k_y and k_psi of driver n on variant v by the adaptation rule"},
    {"/adaptation/adapted", "0 where the rule could not be met and the sampled gains were kept"},
    {"/adaptation/reference_characteristic",
     "what each driver keeps, on the reference (un-swept) vehicle"},
    {"/summary/runs", "runs of the variant (drivers x replicates)"},
    {"/summary/stable_count", "drivers whose linear loop is stable (lin_max_real < 0)"},
    {"/summary/diverged_count", "runs that diverged"},
    {"/summary/sdlp_runs", "non-diverged runs the SDLP percentiles are over"},
    {"/summary/lane_exceed_count", "runs that left the lane (or diverged)"},
    {"/summary/unadapted_count", "drivers the adaptation rule could not adapt"},
}};

void describe_known(h5::Dataset& ds) {
  if (ds.has_attribute("description")) return;
  for (const auto& k : kKnownDescriptions)
    if (ds.path() == k.path) ds.set_attribute("description", k.description);
}

void attach_group(h5::Group g, std::string_view group, const Extents& e) {
  const std::vector<std::vector<Dim>> shapes = shapes_of(group);
  std::array<std::optional<h5::Dataset>, 4> scales;
  for (const std::string& name : datasets_of(g)) {
    h5::Dataset ds = g.open_dataset(name);
    if (ds.is_scale()) continue;
    describe_known(ds);
    const std::vector<hsize_t> dims = ds.dims();
    for (const auto& shape : shapes) {
      if (!matches(dims, shape, e)) continue;
      for (std::size_t axis = 0; axis < shape.size(); ++axis) {
        auto& scale = scales[static_cast<std::size_t>(shape[axis])];
        if (!scale) scale = require_scale(g, shape[axis], dims[axis]);
        ds.attach_scale(*scale, static_cast<unsigned>(axis));
      }
      break;
    }
  }
}

std::vector<std::string> split_axes(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    std::string item = text.substr(start, end - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (!item.empty()) out.push_back(item);
    start = end + 1;
  }
  return out;
}

// The swept parameters named by /variants@axes, or every parameter of /variants when the
// attribute is absent (a simulate file: its one variant's parameters).
std::vector<std::string> variant_coordinates(const h5::Group& variants) {
  if (variants.has_attribute("axes")) return split_axes(variants.string_attribute("axes"));
  std::vector<std::string> out;
  for (const std::string& name : datasets_of(variants))
    if (name != "label" && name != name_of(Dim::variant)) out.push_back(name);
  return out;
}

// The shape of the complete factorial grid the variants form (last axis fastest), or empty
// when the sweep is not factorial. Throws std::logic_error for a factorial sweep whose
// /variants are not its grid.
std::vector<std::int64_t> grid_shape(const h5::Group& variants,
                                     const std::vector<std::string>& axes, std::size_t v_count) {
  const std::string combine =
      variants.has_attribute("combine") ? variants.string_attribute("combine") : "";
  if (axes.empty() || combine != "factorial") return {};
  // Each axis's values as text: a number's 17 digits (-0 as 0: equal doubles, equal text) or a
  // name (a list of courses), so that a string axis is compared as a numeric one.
  std::vector<std::vector<std::string>> values, distinct;
  std::vector<std::int64_t> shape;
  for (const std::string& a : axes) {
    const h5::Dataset ds = variants.open_dataset(a);
    if (ds.is_string()) {
      values.push_back(ds.read_strings());
    } else {
      values.emplace_back();
      for (double x : ds.read<double>().data)
        values.back().push_back(support::digits(x == 0.0 ? 0.0 : x, 17));
    }
    std::vector<std::string> d;
    for (const std::string& x : values.back())
      if (std::find(d.begin(), d.end(), x) == d.end()) d.push_back(x);
    shape.push_back(static_cast<std::int64_t>(d.size()));
    distinct.push_back(std::move(d));
  }
  const auto cells = std::accumulate(shape.begin(), shape.end(), std::int64_t{1},
                                     [](std::int64_t a, std::int64_t b) { return a * b; });
  bool grid = static_cast<std::size_t>(cells) == v_count;
  for (std::size_t v = 0; grid && v < v_count; ++v) {
    std::size_t rest = v;
    for (std::size_t k = axes.size(); k-- > 0;) {
      const std::size_t len = distinct[k].size();
      if (values[k][v] != distinct[k][rest % len]) grid = false;
      rest /= len;
    }
  }
  if (!grid)
    throw std::logic_error("results file: /variants of a factorial sweep over " +
                           std::to_string(axes.size()) +
                           " axes do not form a complete grid, last axis fastest");
  return shape;
}

// Copies /variants/<name> into g (same type, values and units) unless g has it already.
void copy_variant_dataset(const h5::Group& variants, h5::Group& g, const std::string& name) {
  if (g.exists(name)) return;
  const h5::Dataset src = variants.open_dataset(name);
  const std::string description = src.has_attribute("description")
                                      ? src.string_attribute("description")
                                      : std::string("copy of /variants/") + name;
  if (src.is_string()) {
    write_array(g, name, src.read_strings(), {.description = description});
    return;
  }
  const std::string units = src.units();
  write_array(g, name, src.read<double>().data, {}, {.units = units, .description = description});
}

void add_variant_coordinates(const h5::Group& variants, h5::Group g,
                             const std::vector<std::string>& coords,
                             const std::vector<std::int64_t>& shape, const std::string& axes_text) {
  std::string list;
  for (const std::string& c : coords) {
    copy_variant_dataset(variants, g, c);
    list += (list.empty() ? "" : " ") + c;
  }
  for (const std::string& name : datasets_of(g)) {
    if (std::find(coords.begin(), coords.end(), name) != coords.end()) continue;
    h5::Dataset ds = g.open_dataset(name);
    if (!list.empty() && !ds.is_scale() && !ds.dims().empty())
      ds.set_attribute("coordinates", list);
  }
  if (!shape.empty()) {
    g.set_attribute("grid_axes", axes_text);
    g.set_attribute("grid_shape", std::span<const std::int64_t>(shape));
  }
}

}  // namespace

void attach_scales(h5::File& file, const Extents& e) {
  h5::Group root = file.root();
  for (std::string_view group : kLabelledGroups)
    if (root.is_group(group)) attach_group(root.open_group(group), group, e);
}

void label_results(h5::File& file, const Extents& e) {
  h5::Group root = file.root();
  if (root.is_group("variants") && e.variants) {
    h5::Group variants = root.open_group("variants");
    std::vector<std::string> coords = {"label"};
    if (!variants.exists("label")) coords.clear();
    const std::vector<std::string> params = variant_coordinates(variants);
    coords.insert(coords.end(), params.begin(), params.end());
    const std::vector<std::string> axes =
        variants.has_attribute("axes") ? params : std::vector<std::string>{};
    const std::vector<std::int64_t> shape = grid_shape(variants, axes, *e.variants);
    std::string axes_text;
    for (const std::string& a : axes) axes_text += (axes_text.empty() ? "" : ",") + a;
    if (!shape.empty()) {
      variants.set_attribute("grid_axes", axes_text);
      variants.set_attribute("grid_shape", std::span<const std::int64_t>(shape));
    }
    for (std::string_view group : {"runs", "summary"})
      if (root.is_group(group))
        add_variant_coordinates(variants, root.open_group(group), coords, shape, axes_text);
  }
  attach_scales(file, e);
}

std::vector<std::string> unlabelled(const h5::File& file) {
  std::vector<std::string> out;
  const h5::Group root = file.root();
  for (std::string_view group : kLabelledGroups) {
    if (!root.is_group(group)) continue;
    const h5::Group g = root.open_group(group);
    for (const std::string& name : datasets_of(g)) {
      const h5::Dataset ds = g.open_dataset(name);
      if (!ds.has_attribute("description")) out.push_back(ds.path() + ": no description");
      const std::vector<std::string> dims = ds.dimension_names();
      if (ds.is_scale()) continue;
      for (std::size_t axis = 0; axis < dims.size(); ++axis)
        if (dims[axis].empty())
          out.push_back(ds.path() + ": axis " + std::to_string(axis) + " has no dimension scale");
    }
  }
  return out;
}

void write_base_parameters(h5::Group root, std::span<const ParameterRow> rows) {
  for (const ParameterRow& row : rows)
    std::visit([&](auto value) { root.set_attribute(row.key, value); }, row.value);
}

}  // namespace drivepop::analysis::labels
