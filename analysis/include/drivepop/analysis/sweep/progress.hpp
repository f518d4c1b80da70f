#pragma once
// Progress of a long computation on a stream (stderr): on a terminal, one bar line updated in
// place with rate and ETA; otherwise (a log file, CI) a plain line every 10 % or 10 s.
//
//   tty:    "\r[#########...........]  45%  11250/25000 runs  812 runs/s  ETA 0:17"
//   plain:  "drivepop: 11250/25000 runs (45%), 812 runs/s, ETA 0:17"

#include <chrono>
#include <cstddef>
#include <optional>
#include <ostream>
#include <string>

namespace drivepop::analysis {

// "m:ss" or "h:mm:ss" of a duration in seconds ("-:--" if not finite or negative).
std::string format_duration(double seconds);

class ProgressReporter {
 public:
  // tty: update one line in place; otherwise plain lines. `what` names the unit ("runs").
  ProgressReporter(std::ostream& os, bool tty, std::size_t total, std::string what = "runs");
  // Reports done of total at elapsed seconds (measured from construction when not given).
  void update(std::size_t done, std::optional<double> elapsed_s = std::nullopt);
  // Ends the bar line (tty) or prints a last plain line.
  void finish(std::size_t done, std::optional<double> elapsed_s = std::nullopt);
  // The text of one report (without the "\r" or newline).
  std::string line(std::size_t done, double elapsed_s) const;

 private:
  double now() const;
  std::ostream& os_;
  bool tty_;
  std::size_t total_;
  std::string what_;
  std::chrono::steady_clock::time_point start_;
  double last_print_s_ = -1e300;
  std::size_t last_print_done_ = 0;
  double last_tty_s_ = -1e300;
  bool printed_ = false;
};

}  // namespace drivepop::analysis
