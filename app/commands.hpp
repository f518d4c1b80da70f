#pragma once
// One function per subcommand; each adds itself to the root CLI11 app and sets its callback.
// Callbacks throw on error; main() alone turns exceptions into one stderr line and exit code.

#include <CLI/CLI.hpp>

namespace drivepop::app {

void add_simulate(CLI::App& root);
void add_fit(CLI::App& root);
void add_sample(CLI::App& root);
void add_reproduce(CLI::App& root);
void add_calibrate(CLI::App& root);
void add_sweep(CLI::App& root);
void add_bench(CLI::App& root);
void add_stability(CLI::App& root);
void add_sensitivity(CLI::App& root);
void add_check(CLI::App& root);

}  // namespace drivepop::app
