// drivepop._core.Study: a checked configuration and its lazily resolved study; the key
// registry as Python sees it (resolve_key).
#include <algorithm>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "core.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/driver.hpp"

namespace drivepop::python {

namespace {

std::mutex g_resolve_mutex;  // one resolution at a time per study (the GIL is released)

}  // namespace

// A configuration key as a study layer call names it: ("numeric", units) for a key a sweep
// axis may set, ("setting", "") for the others; KeyError for a key the registry does not know.
// The one place a key is resolved: numeric keys to their parameter handle (find_param).
py::tuple resolve_key(const std::string& key) {
  if (const auto p = analysis::find_param(key))
    return py::make_tuple("numeric", std::string(p->units()));
  static const std::vector<std::string> settings = analysis::setting_keys();
  if (std::find(settings.begin(), settings.end(), key) != settings.end())
    return py::make_tuple("setting", "");
  throw py::key_error("unknown configuration key '" + key +
                      "' (docs/guide/configuration.md lists every key)");
}

CoreStudy::CoreStudy(analysis::Config config, std::string base_dir)
    : config_(std::move(config)), base_dir_(std::move(base_dir)) {
  try {
    analysis::study::validate_sweep(config_);
    (void)analysis::study::variant_count(config_);
  } catch (const analysis::KeyViolation& e) {
    throw std::invalid_argument(analysis::located(config_, e));  // as resolve_study does
  }
}

const analysis::study::Study& CoreStudy::resolved() {
  py::gil_scoped_release release;
  const std::lock_guard lock(g_resolve_mutex);
  if (!resolved_)
    resolved_ = std::make_shared<const analysis::study::Study>(
        analysis::study::resolve_study(config_, base_dir_));
  return *resolved_;
}

void CoreStudy::set_origins(const py::dict& origins) {
  for (const auto& [k, v] : origins) {
    const auto key = k.cast<std::string>();
    const auto it = config_.origin.find(key);
    if (it != config_.origin.end()) it->second = v.cast<std::string>();
  }
}

namespace {

CoreStudy from_text(const std::string& text, const std::string& source,
                    const std::string& base_dir) {
  return CoreStudy(analysis::parse_config(text, source), base_dir);
}

CoreStudy from_file(const std::string& path) {
  return CoreStudy(analysis::load_config(path), std::filesystem::path(path).parent_path().string());
}

// The study's drivers as columns (kDriverColumns order), copied into NumPy arrays.
py::dict drivers(CoreStudy& s) {
  const auto& d = s.resolved().drivers;
  py::dict out;
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    py::array_t<double> col(static_cast<py::ssize_t>(d.size()));
    auto w = col.mutable_unchecked<1>();
    for (std::size_t i = 0; i < d.size(); ++i)
      w(static_cast<py::ssize_t>(i)) = engine::driver_field(d[i], c);
    out[py::str(std::string(engine::kDriverColumns[c]))] = col;
  }
  return out;
}

// The variants: their labels and, per axis (key, units, values).
py::tuple variants(CoreStudy& s) {
  const auto& st = s.resolved();
  std::vector<std::string> labels;
  for (const auto& v : st.variants) labels.push_back(v.label);
  py::list axes;
  for (std::size_t a = 0; a < st.config.sweep_axes.size(); ++a) {
    const analysis::SweepAxis& axis = st.config.sweep_axes[a];
    const std::string key(axis.key());
    if (axis.course_kind) {  // a list of courses: each variant's kind by name, no units
      std::vector<std::string> names;
      for (const auto& v : st.variants)
        names.emplace_back(analysis::to_string(*v.deltas.at(a).kind));
      axes.append(py::make_tuple(key, std::string(), names));
      continue;
    }
    std::vector<double> values;
    for (const auto& v : st.variants) values.push_back(v.deltas.at(a).value);
    axes.append(py::make_tuple(
        key, std::string(analysis::numeric_key_units(key)),
        py::array_t<double>(static_cast<py::ssize_t>(values.size()), values.data())));
  }
  return py::make_tuple(labels, axes);
}

}  // namespace

void bind_study(py::module_& m) {
  m.def("resolve_key", &resolve_key, py::arg("key"),
        "('numeric', units) or ('setting', ''); KeyError for an unknown key.");
  m.def("numeric_keys", &analysis::numeric_keys, "The keys a sweep axis may set.");
  m.def("setting_keys", &analysis::setting_keys, "The configuration's other keys.");
  m.def(
      "default_config_toml", [] { return analysis::to_toml(analysis::study::default_config()); },
      "The built-in default study (`drivepop sweep` without CONFIG) as TOML.");
  m.def(
      "defaults_toml", [] { return analysis::to_toml(analysis::Config{}); },
      "Every key at its default, as TOML.");
  py::class_<CoreStudy, std::shared_ptr<CoreStudy>>(m, "CoreStudy",
                                                    "A checked configuration (internal).")
      .def_static("from_text", &from_text, py::arg("text"), py::arg("source"),
                  py::arg("base_dir") = "")
      .def_static("from_file", &from_file, py::arg("path"))
      .def("to_toml", [](const CoreStudy& s) { return analysis::to_toml(s.config()); })
      .def("origins",
           [](const CoreStudy& s) {
             py::dict d;
             for (const auto& [k, v] : s.config().origin) d[py::str(k)] = v;
             return d;
           })
      .def("set_origins", &CoreStudy::set_origins)
      .def("get_numeric",
           [](const CoreStudy& s, const std::string& key) {
             return analysis::resolve_param(key).get(s.config());
           })
      .def_property_readonly("source", [](const CoreStudy& s) { return s.config().source; })
      .def_property_readonly("base_dir", &CoreStudy::base_dir)
      .def_property_readonly("seed", [](const CoreStudy& s) { return s.config().seed; })
      .def_property_readonly("replicates", [](const CoreStudy& s) { return s.config().replicates; })
      .def("variant_count",
           [](const CoreStudy& s) { return analysis::study::variant_count(s.config()); })
      .def("resolve", [](CoreStudy& s) { (void)s.resolved(); })
      .def("drivers", &drivers)
      .def("variants", &variants);
}

}  // namespace drivepop::python
