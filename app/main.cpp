// drivepop: the command line. Only this folder turns errors into exit codes.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App root{
      "drivepop - Monte Carlo engine for populations of drivers (Carson 1975 strategy model).\n"
      "Units: time s, lateral position ft, yaw deg, steering deg (wheel), speed ft/s."};
  root.set_version_flag("--version", std::string("drivepop ") + DRIVEPOP_VERSION);
  root.require_subcommand(1);
  drivepop::app::add_simulate(root);
  drivepop::app::add_fit(root);
  drivepop::app::add_sample(root);
  drivepop::app::add_reproduce(root);
  drivepop::app::add_sweep(root);
  drivepop::app::add_bench(root);
  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print and succeed; a bad command line gets one line, like bad input.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return root.exit(e);
    std::cerr << "drivepop: error: " << e.what() << " (see --help)\n";
    return e.get_exit_code();
  } catch (const std::exception& e) {
    std::cerr << "drivepop: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
