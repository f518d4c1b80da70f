#pragma once
// Lane-keeping measures as driving research defines them (docs/science/model.md, "Measures"): the
// steering reversal rate of SAE J2944 / Markkula & Engstrom (2006) with its Butterworth
// pre-filter, time to line crossing (Godthelp 1984) in a fixed log-spaced histogram, and lane
// departures. Streaming (one sample at a time, O(1) state per run) so the kernels can fold them
// into the step loop; the scalar reference kernel uses these classes, the batched kernel
// re-implements them without branches (batched_body.inc) and shares the histogram read-out.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace drivepop::engine {

// Second-order Butterworth low-pass, bilinear transform with the cut-off prewarped (the design
// of MATLAB's and SciPy's butter(2, fc / (fs / 2))), transposed direct form II. reset(x) puts
// it at rest on a constant input x (unity DC gain: output x).
struct Butterworth2 {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  double s1 = 0, s2 = 0;

  static Butterworth2 design(double cutoff_hz, double dt_s) {
    const double k = std::tan(std::numbers::pi * cutoff_hz * dt_s);
    const double k2 = k * k, r2k = std::numbers::sqrt2 * k, norm = 1.0 / (1.0 + r2k + k2);
    Butterworth2 f;
    f.b0 = k2 * norm;
    f.b1 = 2.0 * f.b0;
    f.b2 = f.b0;
    f.a1 = 2.0 * (k2 - 1.0) * norm;
    f.a2 = (1.0 - r2k + k2) * norm;
    return f;
  }
  void reset(double x) {
    s1 = x - b0 * x;
    s2 = b2 * x - a2 * x;
  }
  double step(double x) {
    const double y = b0 * x + s1;
    s1 = b1 * x - a1 * y + s2;
    s2 = b2 * x - a2 * y;
    return y;
  }
};

// The reversal pre-filter: the Butterworth section applied twice (causal). The reference
// implementation filters offline forward and backward (filtfilt), whose magnitude response is
// |H|^2; two causal passes have the same magnitude (they differ in phase only), which a
// streaming counter can realise (docs/science/model.md gives the comparison on Markkula's
// sequences).
struct ReversalPrefilter {
  Butterworth2 first, second;
  ReversalPrefilter(double cutoff_hz, double dt_s)
      : first(Butterworth2::design(cutoff_hz, dt_s)), second(first) {}
  void reset(double x) {
    first.reset(x);
    second.reset(x);
  }
  double step(double x) { return second.step(first.step(x)); }
};

// Markkula & Engstrom's (2006) reversal count (SAE J2944), streaming: stationary points of the
// signal are the samples where its first difference changes sign strictly, or is zero (the
// first sample, whose difference is taken as zero, is one; the last sample never is). Over the
// stationary points in order, an upward reversal is a rise of more than `gap` above the
// reference point (then the reference moves to the new point; a point at or below the
// reference also becomes the reference); downward reversals likewise on the negated signal.
// The count is upward plus downward reversals.
class SteeringReversals {
 public:
  explicit SteeringReversals(double gap) : gap_(gap) {}
  void add(double s) {
    if (first_) {
      first_ = false;
      prev_ = ref_up_ = ref_down_ = s;
      return;
    }
    const double d = s - prev_;
    if (d_prev_ == 0.0 || (d_prev_ > 0.0 && d < 0.0) || (d_prev_ < 0.0 && d > 0.0)) {
      const double v = prev_;
      if (v - ref_up_ > gap_) {
        ++count_;
        ref_up_ = v;
      } else if (v <= ref_up_) {
        ref_up_ = v;
      }
      if (ref_down_ - v > gap_) {
        ++count_;
        ref_down_ = v;
      } else if (v >= ref_down_) {
        ref_down_ = v;
      }
    }
    prev_ = s;
    d_prev_ = d;
  }
  std::int64_t count() const { return count_; }

 private:
  double gap_, prev_ = 0, d_prev_ = 0, ref_up_ = 0, ref_down_ = 0;
  bool first_ = true;
  std::int64_t count_ = 0;
};

// Time to line crossing (Godthelp 1984, first order): the time until a wheel reaches a lane
// edge if the lateral velocity stays constant. y is the vehicle centre's offset from the lane
// centre, v = dy/dt, half = (lane width - vehicle width) / 2 the centre's free play. 0 when a
// wheel is on or over an edge (|y| >= half), +infinity when v = 0.
inline double time_to_line_crossing(double y, double v, double half) {
  if (std::abs(y) >= half) return 0.0;
  return (v > 0.0 ? half - y : half + y) / std::abs(v);
}

// TLC histogram: from 2^-7 s (7.8 ms) to 2^7 s (128 s), each octave [2^e, 2^(e+1)) split into
// 8 equal bins [2^e (1 + m/8), 2^e (1 + (m+1)/8)), m = 0..7: the IEEE exponent and top three
// mantissa bits (exact, no logarithm; bin widths 1/9 to 1/15 of their lower edge). Bin 0 holds
// TLC < 2^-7 s (a wheel over the edge: TLC = 0), the last bin TLC >= 128 s (moving away from
// both edges: +infinity). 1 s is the edge between bins 56 and 57.
inline constexpr int kTlcBinsPerOctave = 8;
inline constexpr int kTlcLowOctave = -7, kTlcHighOctave = 7;
inline constexpr int kTlcRegularBins = (kTlcHighOctave - kTlcLowOctave) * kTlcBinsPerOctave;
inline constexpr int kTlcBins = kTlcRegularBins + 2;
inline constexpr int kTlcBelowOneSecondBins = 1 + (0 - kTlcLowOctave) * kTlcBinsPerOctave;
using TlcHistogram = std::array<std::int64_t, kTlcBins>;

inline int tlc_bin(double t) {  // t >= 0 or +infinity
  const std::int64_t key = static_cast<std::int64_t>(std::bit_cast<std::uint64_t>(t) >> 49) -
                           static_cast<std::int64_t>((1023 + kTlcLowOctave) * kTlcBinsPerOctave);
  return static_cast<int>(std::clamp<std::int64_t>(key, -1, kTlcRegularBins)) + 1;
}

// The p-quantile of the histogrammed TLC (nearest rank: the bin of the ceil(p n)-th smallest
// sample), reported as its bin's midpoint (within 1/17 = 5.9 % of the order statistic), 0 for
// bin 0 and +infinity for the last bin. NaN if the histogram is empty.
inline double tlc_quantile(const TlcHistogram& h, double p) {
  std::int64_t n = 0;
  for (std::int64_t c : h) n += c;
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const auto rank =
      std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(p * static_cast<double>(n))));
  std::int64_t cum = 0;
  int b = 0;
  while (cum + h[static_cast<std::size_t>(b)] < rank) cum += h[static_cast<std::size_t>(b++)];
  if (b == 0) return 0.0;
  if (b == kTlcBins - 1) return std::numeric_limits<double>::infinity();
  const int j = b - 1, octave = kTlcLowOctave + j / kTlcBinsPerOctave;
  const double m = static_cast<double>(j % kTlcBinsPerOctave);
  return std::ldexp(1.0 + (m + 0.5) / kTlcBinsPerOctave, octave);
}

inline double tlc_fraction_below_one_second(const TlcHistogram& h) {
  std::int64_t n = 0, below = 0;
  for (int b = 0; b < kTlcBins; ++b) {
    n += h[static_cast<std::size_t>(b)];
    if (b < kTlcBelowOneSecondBins) below += h[static_cast<std::size_t>(b)];
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN()
                : static_cast<double>(below) / static_cast<double>(n);
}

// Lane departures: a departure is a maximal run of consecutive window samples with
// |y| > half (a wheel over an edge); one already under way when the window opens counts.
class LaneDepartures {
 public:
  void add(bool over) {
    count_ += over && !prev_;
    samples_ += over;
    prev_ = over;
  }
  std::int64_t count() const { return count_; }
  std::int64_t samples_over() const { return samples_; }

 private:
  bool prev_ = false;
  std::int64_t count_ = 0, samples_ = 0;
};

// Mean duration of the departures, s: samples over the edge times dt per departure (0 if none).
inline double lane_departure_mean(std::int64_t departures, std::int64_t samples_over, double dt) {
  return departures == 0 ? 0.0
                         : static_cast<double>(samples_over) * dt / static_cast<double>(departures);
}

}  // namespace drivepop::engine
