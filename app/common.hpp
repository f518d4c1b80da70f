#pragma once
// Small helpers shared by the subcommands: exit codes, output-path checks, size pre-flight,
// option validators. (Writing through "<out>.part" + rename: analysis::write_atomically.)

#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>

namespace drivepop::analysis {
struct Config;
}  // namespace drivepop::analysis

namespace drivepop::app {

// The exit status of every command (README, "Exit status"). main() alone maps errors to them:
// an error naming a command-line option ("--seed: ...", or CLI11's parse errors) is a bad
// command line; any other std::invalid_argument is bad input (a file's content, or the
// combination of file and options); anything else that stops a run (cannot write, out of
// memory) is an I/O failure; Ctrl-C is interrupted, SIGTERM terminated (128 + the signal, as a
// shell reports a process the signal ended).
enum ExitCode : int {
  kExitSuccess = 0,
  kExitBadInput = 1,
  kExitBadCommandLine = 2,
  kExitIoFailure = 3,
  kExitInterrupted = 130,  // SIGINT
  kExitTerminated = 143,   // SIGTERM
};

// The exit status of a run stopped cleanly by `sig` (SIGINT or SIGTERM). Async-signal-safe.
constexpr ExitCode stopped_by(int sig) noexcept {
  return sig == SIGTERM ? kExitTerminated : kExitInterrupted;
}

// Limits oneTBB to n threads while the returned object lives (n = 0: no limit).
std::unique_ptr<tbb::global_control> thread_limit(int n);

// Checks an output location before any work, throwing std::invalid_argument "<option> = "<path>"
// violates: ...": empty name, missing directory, a directory, a directory not writable, the
// same file as one of `inputs` (empty entries are skipped), a directory where files cannot be
// created (read-only or a kernel file system such as /proc, even for root), a special file
// (FIFO, device, socket) under the path or its ".part" whatever `replace`, or an existing file
// unless `replace` (the command's replace_flag, --force). Call it before computing anything.
void check_output_path(const std::string& option, const std::string& path,
                       const std::vector<std::string>& inputs = {}, bool replace = true,
                       const std::string& replace_flag = "--force");
// Two outputs of one command must differ.
void check_distinct_outputs(const std::string& option_a, const std::string& a,
                            const std::string& option_b, const std::string& b);

// Size pre-flight: refuses (std::invalid_argument naming `what` and the estimates) when the
// memory estimate exceeds the machine's physical memory or the disk estimate the free space
// of the output's file system.
void check_size(const std::string& what, double memory_bytes, double disk_bytes,
                const std::string& out_path);
double physical_memory_bytes();

// One warning line per configuration section given in `c` that `command` ("simulate", "sweep",
// "stability") does not read: [sensitivity] (read by `drivepop sensitivity` alone) and, for
// simulate, [population] (its drivers come from --drivers or Table 4). Warned about, not
// refused: one file may configure every command (docs/guide/configuration.md).
std::vector<std::string> unused_section_warnings(const analysis::Config& c,
                                                 const std::string& command);

// "drivepop <subcommand> <args>" as given, for the results file's `command` attribute.
std::string command_line(const CLI::App* sub);

// Option checks with one-line messages ("--runs: 0 violates > 0"), unlike CLI11's
// PositiveNumber / NonNegativeNumber, whose messages print the range up to DBL_MAX; every
// command checks its numbers through these and its words with CLI::IsMember ("--method: bogus
// not in {mc,lhs,sobol}"), before any work.
CLI::Validator positive();
CLI::Validator non_negative();
// A whole number from decimal digits only (> 0 when strict, else >= 0; <= max when max > 0), so
// that "-5" is refused ("-5 violates > 0 (a whole number)") instead of wrapping to
// 18446744073709551611.
CLI::Validator count_value(bool strict, std::uint64_t max = 0);
// A real number in [lo, hi], an end excluded when open: "1.5 violates 0 < level < 1", with
// `name` the quantity's name in the rule.
CLI::Validator real_in(double lo, double hi, bool lo_open, bool hi_open, const std::string& name);
// A seed: decimal digits only, 0 <= seed < 2^63 (what a TOML integer can store), so that "-3"
// is refused instead of wrapping to 18446744073709551613.
CLI::Validator seed_value();

}  // namespace drivepop::app
