// drivepop._core: the population model (fit, its file, sampling, the leave-one-subject-out
// check) as the package's drivepop.fit / PopulationModel use it.
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "core.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/model_file.hpp"
#include "drivepop/population/predictive.hpp"
#include "drivepop/population/sampler.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::python {

namespace {

using population::PopulationModel;

// Subjects from named columns (the six free parameters, optionally tau), one subject a row,
// checked as a subject CSV is; messages name "<source>:<row>" (rows from 1).
population::Subjects subjects_from_columns(const std::vector<std::string>& names,
                                           const std::vector<std::vector<double>>& columns,
                                           const std::vector<std::string>& ids,
                                           const std::string& source) {
  population::Table t;
  t.source = source;
  t.columns = names;
  const std::size_t n = columns.empty() ? 0 : columns[0].size();
  for (const auto& c : columns)
    if (c.size() != n) throw std::invalid_argument(source + ": columns of different lengths");
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> row;
    for (const auto& c : columns) row.push_back(c[i]);
    t.rows.push_back(std::move(row));
    t.lines.push_back(i + 1);
  }
  population::Subjects s = population::subjects_from_table(t);
  if (!ids.empty()) {
    if (ids.size() != n) throw std::invalid_argument(source + ": ids of a different length");
    s.ids = ids;
  }
  return s;
}

std::shared_ptr<PopulationModel> fit(const population::Subjects& subjects, std::uint64_t seed,
                                     std::size_t bootstrap, double ci_level) {
  population::FitOptions f;
  f.seed = seed;
  f.bootstrap_resamples = bootstrap;
  f.ci_level = ci_level;
  population::validate(f);
  py::gil_scoped_release release;
  auto m = std::make_shared<PopulationModel>(population::fit_population(subjects, f));
  m->software_version = DRIVEPOP_VERSION;
  return m;
}

py::dict marginal_dict(const population::Marginal& m) {
  py::dict d;
  d["parameter"] = m.name;
  d["family"] = std::string(population::family_name(m.continuous.family));
  py::dict params;
  const auto names = population::family_parameter_names(m.continuous.family);
  for (std::size_t i = 0; i < names.size() && i < m.continuous.params.size(); ++i)
    params[py::str(std::string(names[i]))] = m.continuous.params[i];
  d["params"] = params;
  d["p_zero"] = m.p_zero;
  d["n_zero"] = m.n_zero;
  d["n_positive"] = m.n_positive;
  return d;
}

py::array_t<double> matrix(const Eigen::MatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  auto w = out.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
  return out;
}

py::dict sample(const PopulationModel& m, std::size_t n, std::uint64_t seed,
                const std::string& method, int threads) {
  population::SampleOptions o;
  o.n = n;
  o.seed = seed;
  o.method = population::sample_method_from_name(method);
  o.threads = threads > 0 ? static_cast<std::size_t>(threads) : 0;
  population::validate(o);
  std::vector<engine::Driver> drivers;
  {
    py::gil_scoped_release release;
    drivers = population::sample_drivers(m, o);
  }
  py::dict out;
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    py::array_t<double> col(static_cast<py::ssize_t>(drivers.size()));
    auto w = col.mutable_unchecked<1>();
    for (std::size_t i = 0; i < drivers.size(); ++i)
      w(static_cast<py::ssize_t>(i)) = engine::driver_field(drivers[i], c);
    out[py::str(std::string(engine::kDriverColumns[c]))] = col;
  }
  return out;
}

// The leave-one-subject-out comparison (`drivepop fit --loso`): per model its name and scores.
py::tuple loso(const PopulationModel& m) {
  population::PredictiveCheck check;
  {
    py::gil_scoped_release release;
    check = population::leave_one_subject_out(m.subjects,
                                              population::standard_predictive_models(m.subjects));
  }
  py::list rows;
  for (const auto& s : check.models) {
    py::dict r;
    r["model"] = s.model.name;
    r["marginals"] = s.model.marginals;
    r["copula"] = s.model.copula;
    r["scored"] = s.scored;
    r["failed"] = s.failed;
    r["mean_log_score"] = s.mean;
    r["sd_log_score"] = s.sd;
    r["median_log_score"] = s.median;
    r["mean_vs_reference"] = s.vs_reference.mean;
    r["se_vs_reference"] = s.vs_reference.se;
    r["wilcoxon_p"] = s.vs_reference.wilcoxon_p;
    rows.append(r);
  }
  return py::make_tuple(rows, population::format_predictive_report(check));
}

}  // namespace

void bind_population(py::module_& m) {
  py::class_<PopulationModel, std::shared_ptr<PopulationModel>>(m, "CoreModel",
                                                                "A fitted population model.")
      .def("to_toml", [](const PopulationModel& pm) { return population::model_to_toml(pm); })
      .def("report", [](const PopulationModel& pm) { return population::format_fit_report(pm); })
      .def("marginals",
           [](const PopulationModel& pm) {
             py::list l;
             for (const auto& mg : pm.marginals) l.append(marginal_dict(mg));
             return l;
           })
      .def("correlation", [](const PopulationModel& pm) { return matrix(pm.copula.correlation); })
      .def("subjects", [](const PopulationModel& pm) { return matrix(pm.subjects.values); })
      .def("ids", [](const PopulationModel& pm) { return pm.subjects.ids; })
      .def("sample", &sample, py::arg("n"), py::arg("seed"), py::arg("method"), py::arg("threads"))
      .def("loso", &loso)
      .def("write", [](const PopulationModel& pm, const std::string& path) {
        population::write_model_file(path, pm);
      });
  m.def("free_parameters", [] {
    std::vector<std::string> out;
    for (auto p : population::kFreeParameters) out.emplace_back(p);
    return out;
  });
  m.def(
      "fit_columns",
      [](const std::vector<std::string>& names, const std::vector<std::vector<double>>& columns,
         const std::vector<std::string>& ids, const std::string& source, std::uint64_t seed,
         std::size_t bootstrap, double ci_level) {
        return fit(subjects_from_columns(names, columns, ids, source), seed, bootstrap, ci_level);
      },
      py::arg("names"), py::arg("columns"), py::arg("ids"), py::arg("source"), py::arg("seed"),
      py::arg("bootstrap"), py::arg("ci_level"));
  m.def("fit_thesis", [](std::uint64_t seed, std::size_t bootstrap, double ci_level) {
    return fit(population::carson1975_subjects(), seed, bootstrap, ci_level);
  });
  m.def("read_model", [](const std::string& path) {
    return std::make_shared<PopulationModel>(population::read_model_file(path));
  });
  m.def("parse_model", [](const std::string& text, const std::string& source) {
    return std::make_shared<PopulationModel>(population::parse_model_toml(text, source));
  });
}

}  // namespace drivepop::python
