#pragma once
// Small helpers shared by the subcommands.

#include <memory>
#include <string>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>

namespace drivepop::app {

// Limits oneTBB to n threads while the returned object lives (n = 0: no limit).
std::unique_ptr<tbb::global_control> thread_limit(int n);

// Throws std::invalid_argument "<option>: ..." when the output's directory does not exist.
void check_output_path(const std::string& option, const std::string& path);

// "drivepop <subcommand> <args>" as given, for the results file's `command` attribute.
std::string command_line(const CLI::App* sub);

// Option checks with one-line messages ("--runs: 0 violates > 0"), unlike CLI11's
// PositiveNumber / NonNegativeNumber, whose messages print the range up to DBL_MAX.
CLI::Validator positive();
CLI::Validator non_negative();

}  // namespace drivepop::app
