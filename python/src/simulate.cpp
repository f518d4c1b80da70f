// drivepop._core.simulate: `drivepop simulate` (analysis/sweep/simulate.hpp), the drivers on
// one configured vehicle, the GIL released; time histories handed to NumPy without a copy.
#include <array>
#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <tbb/global_control.h>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "core.hpp"
#include "drivepop/analysis/sweep/simulate.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::python {

namespace {

std::vector<engine::Driver> drivers_from(const std::vector<std::vector<double>>& columns) {
  if (columns.empty()) return population::carson1975_phase2_drivers();
  std::vector<engine::Driver> d(columns.at(0).size());
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    if (columns.at(c).size() != d.size())
      throw std::invalid_argument("drivers: column " + std::string(engine::kDriverColumns[c]) +
                                  " has another length than k_y");
    for (std::size_t i = 0; i < d.size(); ++i) engine::driver_field(d[i], c) = columns[c][i];
  }
  for (std::size_t i = 0; i < d.size(); ++i) try {
      engine::validate(d[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("drivers:" + std::to_string(i + 1) + ": " + e.what());
    }
  return d;
}

// One vector as a NumPy array that owns it (no copy: the vector moves into the capsule).
py::array_t<double> owned(std::vector<double>&& v) {
  auto* heap = new std::vector<double>(std::move(v));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  return py::array_t<double>(static_cast<py::ssize_t>(heap->size()), heap->data(), owner);
}

py::list histories(analysis::SimulationOutput& out) {
  py::list l;
  for (auto& h : out.histories) {
    py::dict d;
    d["t"] = owned(std::move(h.t));
    d["y"] = owned(std::move(h.y));
    d["psi"] = owned(std::move(h.psi));
    d["delta"] = owned(std::move(h.delta));
    d["delta_l"] = owned(std::move(h.delta_l));
    d["delta_h"] = owned(std::move(h.delta_h));
    d["y_m"] = owned(std::move(h.y_m));
    d["gust"] = owned(std::move(h.gust));
    l.append(d);
  }
  return l;
}

py::tuple simulate(CoreStudy& study, const std::vector<std::vector<double>>& columns, bool history,
                   int threads, const std::string& out_path, const std::string& command) {
  const analysis::Config& cfg = study.config();
  if (!cfg.sweep_axes.empty())
    throw std::invalid_argument(analysis::origin_of(cfg, cfg.sweep_axes.front().key()) +
                                ": sweep.axis does nothing in simulate (it runs one vehicle; "
                                "use Study.sweep)");
  const std::vector<engine::Driver> drivers = drivers_from(columns);
  analysis::study::check_time_step(cfg, drivers);
  auto out = std::make_shared<analysis::SimulationOutput>();
  std::atomic<bool> stop{false};  // simulate has no stop point: Ctrl-C waits for its end
  run_released(
      [&] {
        std::unique_ptr<tbb::global_control> limit;
        if (threads > 0)
          limit = std::make_unique<tbb::global_control>(
              tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
        *out = analysis::simulate_drivers(cfg, drivers, history);
        if (!out_path.empty()) analysis::write_simulation(out_path, cfg, drivers, *out, command);
      },
      [] {}, stop);
  std::vector<std::vector<double>> cols(engine::kDriverColumns.size());
  for (std::size_t c = 0; c < cols.size(); ++c)
    for (const auto& d : drivers) cols[c].push_back(engine::driver_field(d, c));
  return py::make_tuple(histories(*out), cols);
}

}  // namespace

void bind_simulate(py::module_& m) {
  m.def("simulate", &simulate, py::arg("study"), py::arg("columns"), py::arg("history"),
        py::arg("threads"), py::arg("out"), py::arg("command"),
        "Simulates drivers on the study's one vehicle (internal; drivepop.simulate).");
  m.def("driver_columns", [] {
    std::vector<std::string> out;
    for (auto c : engine::kDriverColumns) out.emplace_back(c);
    return out;
  });
}

}  // namespace drivepop::python
