#pragma once
// The extension drivepop._core (docs/python.md): the study layer as the pure-Python package
// python/drivepop/ uses it. A door like app/: it includes the libraries, they never include it.
#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <pybind11/pybind11.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/study/study.hpp"

namespace drivepop::python {

namespace py = pybind11;

// A study's configuration, checked (parse, validate_sweep, the variant count) when made and
// never changed afterwards; resolved (variants, drivers, time-step check) once, on first use.
class CoreStudy {
 public:
  CoreStudy(analysis::Config config, std::string base_dir);
  const analysis::Config& config() const { return config_; }
  const std::string& base_dir() const { return base_dir_; }
  // The resolved study (study::resolve_study), computed on the first call with the GIL
  // released.
  const analysis::study::Study& resolved();
  // Replaces the origins of the given keys (keys the configuration does not hold are skipped).
  void set_origins(const py::dict& origins);

 private:
  analysis::Config config_;
  std::string base_dir_;
  std::shared_ptr<const analysis::study::Study> resolved_;
};

// Runs `work` on a thread of its own while this thread, holding the GIL between waits of at
// most ~0.1 s, checks for Python signals (Ctrl-C) and calls `poll` (the progress). A signal or
// an exception of `poll` sets `stop` (the runner's stop flag) and is raised once `work` has
// returned; an exception of `work` is rethrown here.
void run_released(const std::function<void()>& work, const std::function<void()>& poll,
                  std::atomic<bool>& stop);

void bind_errors(py::module_& m);
void bind_study(py::module_& m);
void bind_sweep(py::module_& m);
void bind_population(py::module_& m);
void bind_stability(py::module_& m);
void bind_simulate(py::module_& m);
void bind_analyses(py::module_& m);

}  // namespace drivepop::python
