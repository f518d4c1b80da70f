// drivepop: the command line. Only this folder turns errors into exit codes (common.hpp,
// README "Exit status").
#include <exception>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/writer.hpp"
#include "drivepop/engine/stepper.hpp"
#include "stop_signal.hpp"

namespace {

std::string running(const CLI::App& root) {
  for (const auto* sub : root.get_subcommands())
    if (sub->parsed()) return "drivepop " + sub->get_name();
  return "drivepop";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace drivepop::app;
  CLI::App root{
      "drivepop - Monte Carlo engine for populations of drivers (Carson 1975 strategy model).\n"
      "Units: time s, lateral position ft, yaw deg, steering deg (wheel), speed ft/s.\n"
      "Exit status: 0 success, 1 bad input, 2 bad command line, 3 I/O failure, 130 interrupted, "
      "143 terminated."};
  root.set_version_flag("--version", std::string("drivepop ") + DRIVEPOP_VERSION);
  root.require_subcommand(1);
  add_simulate(root);
  add_fit(root);
  add_sample(root);
  add_reproduce(root);
  add_calibrate(root);
  add_sweep(root);
  add_bench(root);
  add_stability(root);
  add_sensitivity(root);
  add_check(root);
  // A mistyped command would otherwise be reported as "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const auto* sub : root.get_subcommands({})) {
      known = known || sub->get_name() == argv[1];
      names += " " + sub->get_name();
    }
    if (!known) {
      std::cerr << "drivepop: error: unknown command '" << argv[1] << "' (commands:" << names
                << "; see --help)\n";
      return kExitBadCommandLine;
    }
  }
  try {
    (void)drivepop::engine::default_kernel();  // DRIVEPOP_SIMD_PATH refused before any work
    exit_on_stop_signal();                     // every command but sweep (stop_signal.hpp)
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print and succeed; a bad command line gets one line and status 2.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return root.exit(e);
    std::cerr << "drivepop: error: " << e.what() << " (see --help)\n";
    return kExitBadCommandLine;
  } catch (const std::bad_alloc&) {
    std::cerr << "drivepop: error: " << running(root)
              << " ran out of memory (std::bad_alloc); reduce the study's size\n";
    return kExitIoFailure;
  } catch (const drivepop::analysis::DamagedPartError& e) {
    // The interrupted sweep's file is damaged: its content is at fault (--force starts again).
    std::cerr << "drivepop: error: --out: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const drivepop::analysis::SweepFileError& e) {
    // --out as given cannot be used with these flags (exists, nothing to resume, another sweep).
    std::cerr << "drivepop: error: --out: " << e.what() << "\n";
    return kExitBadCommandLine;
  } catch (const drivepop::analysis::FormatError& e) {
    std::cerr << "drivepop: error: " << e.what() << "\n";  // a damaged or foreign input file
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    std::cerr << "drivepop: error: " << what << "\n";
    // Errors that name a command-line option first are the command line's.
    return what.rfind("--", 0) == 0 ? kExitBadCommandLine : kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "drivepop: error: " << e.what() << "\n";
    return kExitIoFailure;
  }
  return kExitSuccess;
}
