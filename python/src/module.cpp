// drivepop._core: the module's entry point and the mapping of the libraries' exceptions to
// Python's (docs/python.md, "Errors"): bad input is ValueError carrying the CLI's one-line
// message, I/O failures OSError.
#include <stdexcept>

#include "core.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/writer.hpp"

namespace drivepop::python {

void bind_errors(py::module_& m) {
  (void)m;
  // Registered translators run newest first: the most derived types last.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const analysis::DamagedPartError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());  // a file's content is at fault
    } catch (const analysis::SweepFileError& e) {
      PyErr_SetString(PyExc_OSError, e.what());  // the output cannot be used as asked
    } catch (const analysis::FormatError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const analysis::h5::Error& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
}

}  // namespace drivepop::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "drivepop's engine and study layer (the compiled part of the drivepop package)";
  m.attr("__version__") = DRIVEPOP_VERSION;
  drivepop::python::bind_errors(m);
  drivepop::python::bind_study(m);
  drivepop::python::bind_sweep(m);
  drivepop::python::bind_population(m);
  drivepop::python::bind_stability(m);
  drivepop::python::bind_simulate(m);
  drivepop::python::bind_analyses(m);
}
