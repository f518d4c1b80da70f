// drivepop._core.sweep: the sweep runner (analysis/sweep) on a thread of its own, the GIL
// released; Ctrl-C stops it through the runner's own stop flags (SweepOptions::cancelled and
// ::interrupted, as `drivepop sweep`'s SIGINT handler does) and is raised as KeyboardInterrupt
// once the blocks in flight are written.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <tbb/global_control.h>

#include "core.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/stability/stability.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"

namespace drivepop::python {

void run_released(const std::function<void()>& work, const std::function<void()>& poll,
                  std::atomic<bool>& stop) {
  std::mutex mu;
  std::condition_variable cv;
  bool finished = false;
  std::exception_ptr failure;
  std::optional<py::error_already_set> raised;  // a signal's or poll's exception
  std::thread worker([&] {
    try {
      work();
    } catch (...) {
      failure = std::current_exception();
    }
    const std::lock_guard lock(mu);
    finished = true;
    cv.notify_all();
  });
  for (;;) {
    {
      py::gil_scoped_release release;
      std::unique_lock lock(mu);
      if (cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return finished; })) break;
    }
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!raised) poll();
    } catch (py::error_already_set& e) {
      if (!raised) raised.emplace(std::move(e));  // a second Ctrl-C waits for the same stop
      stop.store(true);
    }
  }
  {
    py::gil_scoped_release release;
    worker.join();
  }
  if (raised) throw std::move(*raised);
  if (failure) std::rethrow_exception(failure);
  poll();
}

namespace {

struct SweepArgs {
  std::string path, command;
  int threads = 0;
  std::size_t block_drivers = 0;
  bool resume = false, force = false, stability = false;
};

py::dict report_dict(const analysis::SweepReport& r) {
  py::dict d;
  d["complete"] = r.complete;
  d["variants"] = r.variants;
  d["drivers"] = r.drivers;
  d["replicates"] = r.replicates;
  d["runs_total"] = r.runs_total;
  d["runs_done"] = r.runs_done;
  d["runs_resumed"] = r.runs_resumed;
  d["unadapted"] = r.unadapted;
  d["seconds"] = r.seconds;
  d["steps"] = r.steps;
  return d;
}

// Runs the study's sweep into args.path (OUT.part with checkpoints, renamed when complete);
// progress(done, total) is called from this thread about every 0.1 s and at the end.
py::dict sweep(CoreStudy& study, const SweepArgs& args, const py::object& progress) {
  const analysis::study::Study& s = study.resolved();
  std::atomic<bool> stop{false};
  std::atomic<std::size_t> done{0};
  const std::size_t total =
      s.variants.size() * s.drivers.size() * static_cast<std::size_t>(s.config.replicates);
  analysis::SweepOptions so;
  so.command = args.command;
  so.block_drivers = args.block_drivers;
  so.cancelled = [&stop] { return stop.load(); };
  so.interrupted = so.cancelled;
  so.resume = args.resume;
  so.force = args.force;
  so.progress = [&done](std::size_t d, std::size_t) { done.store(d); };
  if (args.stability)
    so.finish_groups = [&s](analysis::h5::Group& root) {
      analysis::stability::write(root, analysis::stability::analyse_study(s));
    };
  analysis::SweepReport rep;
  std::size_t shown = static_cast<std::size_t>(-1);
  run_released(
      [&] {
        std::unique_ptr<tbb::global_control> limit;
        if (args.threads > 0)
          limit = std::make_unique<tbb::global_control>(
              tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(args.threads));
        rep = analysis::run_sweep(s, args.path, so);
      },
      [&] {
        const std::size_t d = done.load();
        if (!progress.is_none() && d != shown) progress(d, total);
        shown = d;
      },
      stop);
  return report_dict(rep);
}

}  // namespace

void bind_sweep(py::module_& m) {
  m.def(
      "sweep",
      [](CoreStudy& study, const std::string& path, int threads, std::size_t block_drivers,
         bool resume, bool force, bool stability, const py::object& progress,
         const std::string& command) {
        if (threads < 0)
          throw std::invalid_argument("threads = " + std::to_string(threads) + " violates >= 0");
        return sweep(study,
                     SweepArgs{path, command, threads, block_drivers, resume, force, stability},
                     progress);
      },
      py::arg("study"), py::arg("path"), py::arg("threads") = 0, py::arg("block_drivers") = 0,
      py::arg("resume") = false, py::arg("force") = false, py::arg("stability") = false,
      py::arg("progress") = py::none(), py::arg("command") = "",
      "Runs the study's sweep into `path` (internal; Study.sweep and Study.to_hdf5).");
}

}  // namespace drivepop::python
