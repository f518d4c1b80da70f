#include "drivepop/analysis/sweep/progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace drivepop::analysis {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "-:--";
  const auto s = static_cast<long long>(std::llround(seconds));
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lld:%02lld", s / 60, s % 60);
  return buf;
}

ProgressReporter::ProgressReporter(std::ostream& os, bool tty, std::size_t total, std::string what)
    : os_(os),
      tty_(tty),
      total_(total),
      what_(std::move(what)),
      start_(std::chrono::steady_clock::now()) {}

double ProgressReporter::now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string ProgressReporter::line(std::size_t done, double elapsed_s) const {
  const double frac =
      total_ ? std::min(1.0, static_cast<double>(done) / static_cast<double>(total_)) : 1.0;
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total_ - std::min(done, total_)) / rate
                              : std::numeric_limits<double>::infinity();
  char buf[160];
  if (tty_) {
    constexpr int kWidth = 24;
    const int fill = static_cast<int>(std::floor(frac * kWidth));
    std::string bar(static_cast<std::size_t>(fill), '#');
    bar.resize(kWidth, '.');
    std::snprintf(buf, sizeof buf, "[%s] %3d%%  %zu/%zu %s  %.0f %s/s  ETA %s", bar.c_str(),
                  static_cast<int>(std::floor(frac * 100)), done, total_, what_.c_str(), rate,
                  what_.c_str(), format_duration(eta).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "drivepop: %zu/%zu %s (%d%%), %.0f %s/s, ETA %s", done, total_,
                  what_.c_str(), static_cast<int>(std::floor(frac * 100)), rate, what_.c_str(),
                  format_duration(eta).c_str());
  }
  return buf;
}

void ProgressReporter::update(std::size_t done, std::optional<double> elapsed_s) {
  const double t = elapsed_s ? *elapsed_s : now();
  if (tty_) {
    if (t - last_tty_s_ < 0.1 && done < total_) return;  // at most 10 redraws a second
    last_tty_s_ = t;
    os_ << "\r" << line(done, t) << "\033[K" << std::flush;
    printed_ = true;
    return;
  }
  const bool step = total_ && (done - last_print_done_) * 10 >= total_;
  if (step || t - last_print_s_ >= 10.0) {
    if (!printed_ && done == 0) {
      last_print_s_ = t;
      return;  // nothing to say yet
    }
    os_ << line(done, t) << "\n" << std::flush;
    last_print_s_ = t;
    last_print_done_ = done;
    printed_ = true;
  }
}

void ProgressReporter::finish(std::size_t done, std::optional<double> elapsed_s) {
  const double t = elapsed_s ? *elapsed_s : now();
  if (tty_) {
    os_ << "\r" << line(done, t) << "\033[K\n" << std::flush;
  } else if (done != last_print_done_ || !printed_) {
    os_ << line(done, t) << "\n" << std::flush;
  }
}

}  // namespace drivepop::analysis
