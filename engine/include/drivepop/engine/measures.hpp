#pragma once
// Per-run measures over the measurement window (thesis eqs. 28-29 and today's lane-keeping
// measures). Mean squares are (1/T) * integral of x^2, estimated by the mean over the samples.

#include <bit>
#include <cstdint>
#include <limits>

namespace drivepop::engine {

struct RunMeasures {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double ms_steer = kNaN;          // MS of total steering delta = delta_H + delta_L, deg^2
  double ms_steer_lp = kNaN;       // MS of 1/(1+s) * delta, deg^2
  double ms_steer_hp = kNaN;       // MS of delta - lowpass(delta), deg^2
  double ms_delta_l = kNaN;        // MS of the correction delta_L, deg^2
  double ms_delta_h = kNaN;        // MS of make-work delta_H, deg^2
  double ms_lat = kNaN;            // MS of lateral position y, ft^2
  double ms_yaw = kNaN;            // MS of yaw psi, deg^2
  double sdlp = kNaN;              // standard deviation of lateral position, ft
  double mean_lat = kNaN;          // mean lateral position, ft
  double max_abs_lat = kNaN;       // max |y|, ft
  double lane_exceed_frac = kNaN;  // fraction of window samples with |y| > lane margin
  double srr = kNaN;               // steering reversal rate, reversals/min (gap: reversal_gap_deg)
  bool diverged = false;           // non-finite state or |y| > divergence bound; measures stay NaN
  double diverged_at_s = kNaN;     // time of divergence, s (NaN if not diverged)
  std::int64_t samples = 0;        // samples in the measurement window
};

// True when every field has the same bits (NaN payloads included): the reproducibility check.
inline bool bitwise_equal(const RunMeasures& a, const RunMeasures& b) {
  auto same = [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
  };
  return same(a.ms_steer, b.ms_steer) && same(a.ms_steer_lp, b.ms_steer_lp) &&
         same(a.ms_steer_hp, b.ms_steer_hp) && same(a.ms_delta_l, b.ms_delta_l) &&
         same(a.ms_delta_h, b.ms_delta_h) && same(a.ms_lat, b.ms_lat) && same(a.ms_yaw, b.ms_yaw) &&
         same(a.sdlp, b.sdlp) && same(a.mean_lat, b.mean_lat) &&
         same(a.max_abs_lat, b.max_abs_lat) && same(a.lane_exceed_frac, b.lane_exceed_frac) &&
         same(a.srr, b.srr) && a.diverged == b.diverged && same(a.diverged_at_s, b.diverged_at_s) &&
         a.samples == b.samples;
}

}  // namespace drivepop::engine
