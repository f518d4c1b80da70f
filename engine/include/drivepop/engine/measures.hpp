#pragma once
// Per-run measures over the measurement window (thesis eqs. 28-29 and today's lane-keeping
// measures). Mean squares are (1/T) * integral of x^2, estimated by the mean over the samples.
// Their names, units and descriptions, and every list of them: measure_catalogue.hpp.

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
  // Steering reversal rate, reversals/min of the window, gap reversal_gap_deg: srr of the total
  // steering low-pass filtered (SAE J2944 / Markkula & Engstrom 2006: Butterworth, cut-off
  // reversal_lowpass_hz, two causal passes; field_measures.hpp), srr_unfiltered the earlier
  // counter of the raw signal (alternating reversals from the running extreme).
  double srr = kNaN;
  double srr_unfiltered = kNaN;
  // Time to line crossing (Godthelp), s, over the window's samples: median and 5th percentile
  // from a histogram of 8 bins per octave (field_measures.hpp; +infinity when more than the
  // quantile's share of samples moves away from both edges or is >= 128 s), fraction < 1 s.
  double tlc_p50 = kNaN;
  double tlc_p05 = kNaN;
  double tlc_below_1s_frac = kNaN;
  double lane_departures = kNaN;        // count of intervals with |y| > (lane - vehicle width)/2
  double lane_departure_mean_s = kNaN;  // mean duration of those intervals, s (0 if none)
  bool diverged = false;        // non-finite state or |y| > divergence bound; measures stay NaN
  double diverged_at_s = kNaN;  // time of divergence, s (NaN if not diverged)
  std::int64_t samples = 0;     // samples in the measurement window
};

}  // namespace drivepop::engine
