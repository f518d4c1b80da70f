#pragma once
// The catalogue of measures: every per-run measure (RunMeasures) and every field of a loop's
// linear stability (LinearStability) and margins (Margins) that a file or a study names, with
// its name, units and description. Every list of measures is derived from it: the /runs
// columns of a results file (analysis/src/io/results_writer.cpp) and their reading back, the
// /stability columns (analysis/src/stability/write.cpp), the outputs a sensitivity study
// offers and the configuration's list of their names (kSensitivityOutputs), and the
// reproducibility check bitwise_equal().
//
// Adding a per-run measure: its field in RunMeasures, the kernels that fill it (stepper.cpp,
// batched_body.inc) and one line of kRunMeasureFields.

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "drivepop/engine/margins.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/segment_measures.hpp"
#include "drivepop/engine/stability.hpp"

namespace drivepop::engine {

// One double-valued field of a struct Of (RunMeasures, LinearStability, Margins).
template <class Of>
struct MeasureField {
  std::string_view name;  // its dataset in /runs or /stability; its name as a sensitivity output
  std::string_view units;
  double Of::*member;
  std::string_view description;
  // > 0: an output `drivepop sensitivity` offers, at this place in the list of outputs
  // (kSensitivityOutputs; the places 1, 2, ... are each taken once); 0: not an output.
  int sensitivity = 0;
  // Reversal rates: their pre-filter and their gap (the attributes `filter` and `gap`).
  std::string_view filter = {}, gap = {};
};

inline constexpr std::string_view kReversalGap =
    "reversals of more than [measures] reversal_gap_deg (default 0.5 deg; the value is in the "
    "root attribute config, or in /variants if swept)";

// The per-run measures, in the order of the /runs columns (which is also the order of a
// block's checksum over them: do not reorder).
inline constexpr std::array<MeasureField<RunMeasures>, 19> kRunMeasureFields = {{
    {"ms_steer", "deg^2", &RunMeasures::ms_steer, "mean square of total steering delta", 3},
    {"ms_steer_lp", "deg^2", &RunMeasures::ms_steer_lp, "mean square of 1/(1+s) * delta"},
    {"ms_steer_hp", "deg^2", &RunMeasures::ms_steer_hp, "mean square of delta - lowpass"},
    {"ms_delta_l", "deg^2", &RunMeasures::ms_delta_l, "mean square of the correction delta_L", 6},
    {"ms_delta_h", "deg^2", &RunMeasures::ms_delta_h, "mean square of make-work delta_H"},
    {"ms_lat", "ft^2", &RunMeasures::ms_lat, "mean square of lateral position y", 4},
    {"ms_yaw", "deg^2", &RunMeasures::ms_yaw, "mean square of yaw psi", 5},
    {"sdlp", "ft", &RunMeasures::sdlp, "standard deviation of lateral position", 1},
    {"mean_lat", "ft", &RunMeasures::mean_lat, "mean lateral position"},
    {"max_abs_lat", "ft", &RunMeasures::max_abs_lat, "maximum |y| over the window", 7},
    {"lane_exceed_frac", "1", &RunMeasures::lane_exceed_frac,
     "fraction of window samples with |y| > lane margin", 2},
    {"srr", "1/min", &RunMeasures::srr,
     "steering reversal rate (SAE J2944, Markkula & Engstrom 2006) of the total steering delta", 8,
     "2nd-order Butterworth low-pass (bilinear, prewarped), applied twice causally, cut-off "
     "[measures] reversal_lowpass_hz (default 0.6 Hz)",
     kReversalGap},
    {"srr_unfiltered", "1/min", &RunMeasures::srr_unfiltered,
     "steering reversal rate of the raw total steering (alternating changes of direction from "
     "the running extreme; format 1 files' srr)",
     9, "none", kReversalGap},
    {"tlc_p50", "s", &RunMeasures::tlc_p50,
     "median time to line crossing (Godthelp; histogram of 8 bins per octave, bin centre; "
     "inf: >= 128 s or moving away from both edges)",
     10},
    {"tlc_p05", "s", &RunMeasures::tlc_p05,
     "5th percentile of time to line crossing (as tlc_p50; 0: a wheel over an edge)", 11},
    {"tlc_below_1s_frac", "1", &RunMeasures::tlc_below_1s_frac,
     "fraction of window samples with time to line crossing < 1 s", 12},
    {"lane_departures", "1", &RunMeasures::lane_departures,
     "lane departures: intervals with |y| > (lane.width_ft - lane.vehicle_width_ft) / 2", 13},
    {"lane_departure_mean_s", "s", &RunMeasures::lane_departure_mean_s,
     "mean duration of the lane departures (0 if none)", 14},
    {"diverged_at_s", "s", &RunMeasures::diverged_at_s, "time of divergence (NaN: none)"},
}};

// Every double of RunMeasures is in the table (besides diverged and samples, which are not).
static_assert(sizeof(RunMeasures) == (kRunMeasureFields.size() + 2) * sizeof(double),
              "a field of RunMeasures without its line in kRunMeasureFields");

// The measures per segment of a course (segment_measures.hpp), in the order of their /runs
// datasets (runs x segments; also the order of a block's checksum over them: do not reorder).
inline constexpr std::array<MeasureField<SegmentMeasures>, 9> kSegmentMeasureFields = {{
    {"segment_sdlp", "ft", &SegmentMeasures::sdlp,
     "standard deviation of lateral position over the segment's window samples"},
    {"segment_mean_lat", "ft", &SegmentMeasures::mean_lat, "mean lateral position in the segment"},
    {"segment_max_abs_lat", "ft", &SegmentMeasures::max_abs_lat, "maximum |y| in the segment"},
    {"segment_lane_departures", "1", &SegmentMeasures::lane_departures,
     "lane departures that start in the segment (as lane_departures)"},
    {"segment_lane_departure_s", "s", &SegmentMeasures::lane_departure_s,
     "time with a wheel over a lane edge within the segment"},
    {"segment_tlc_p50", "s", &SegmentMeasures::tlc_p50,
     "median time to line crossing over the segment's samples (as tlc_p50)"},
    {"segment_tlc_p05", "s", &SegmentMeasures::tlc_p05,
     "5th percentile of time to line crossing over the segment's samples (as tlc_p05)"},
    {"segment_tlc_below_1s_frac", "1", &SegmentMeasures::tlc_below_1s_frac,
     "fraction of the segment's samples with time to line crossing < 1 s"},
    {"segment_srr", "1/min", &SegmentMeasures::srr,
     "steering reversal rate (as srr) of the reversals detected in the segment, per minute of it",
     0,
     "2nd-order Butterworth low-pass (bilinear, prewarped), applied twice causally, cut-off "
     "[measures] reversal_lowpass_hz (default 0.6 Hz)",
     kReversalGap},
}};
static_assert(sizeof(SegmentMeasures) == (kSegmentMeasureFields.size() + 1) * sizeof(double),
              "a field of SegmentMeasures without its line in kSegmentMeasureFields");

// A course's cone gates per run (segment_measures.hpp), written when the course has cone lanes.
inline constexpr std::array<MeasureField<GateMeasures>, 2> kGateMeasureFields = {{
    {"cones_hit", "1", &GateMeasures::cones_hit,
     "cone lane sides the vehicle body (y -+ lane.vehicle_width_ft / 2) crossed within the "
     "lane's extent (at most two per cone lane)"},
    {"all_gates_passed", "1", &GateMeasures::all_gates_passed,
     "1 if no cone lane side was crossed, else 0"},
}};
static_assert(sizeof(GateMeasures) == kGateMeasureFields.size() * sizeof(double),
              "a field of GateMeasures without its line in kGateMeasureFields");

// The linear loop's stability, one row per (variant, driver): /runs and /stability columns.
inline constexpr std::array<MeasureField<LinearStability>, 3> kLinearStabilityFields = {{
    {"lin_max_real", "1/s", &LinearStability::max_real,
     "largest real part of the linear loop's eigenvalues (< 0: stable)", 15},
    {"lin_damping", "1", &LinearStability::damping, "damping ratio of the least damped mode"},
    {"lin_freq", "rad/s", &LinearStability::freq_rad_per_s,
     "natural frequency of the least damped mode"},
}};

// The loop's margins (margins.hpp): /stability columns.
inline constexpr std::array<MeasureField<Margins>, 5> kMarginFields = {{
    {"gain_margin_db", "dB", &Margins::gain_margin_db,
     "gain margin of the loop broken at the steering input (stable: factor on k_y and k_psi to "
     "instability; unstable: < 0, the reduction to stability)",
     17},
    {"phase_crossover_rad_per_s", "rad/s", &Margins::phase_crossover_rad_per_s,
     "phase crossover frequency of the gain margin"},
    {"phase_margin_deg", "deg", &Margins::phase_margin_deg,
     "phase margin at the highest gain crossover", 16},
    {"gain_crossover_rad_per_s", "rad/s", &Margins::gain_crossover_rad_per_s,
     "highest gain crossover frequency (|L| = 1)"},
    {"delay_margin_s", "s", &Margins::delay_margin_s,
     "extra pure delay the loop tolerates: phase margin / crossover", 18},
}};

// An output of a sensitivity study: a field of one of the tables above (exactly one member
// pointer is set).
struct SensitivityOutput {
  std::string_view name, units;
  double RunMeasures::*run = nullptr;
  double LinearStability::*linear = nullptr;
  double Margins::*margin = nullptr;
};

namespace catalogue_detail {
template <class Table>
constexpr std::size_t outputs_of(const Table& table) {
  std::size_t n = 0;
  for (const auto& f : table) n += f.sensitivity > 0;
  return n;
}
}  // namespace catalogue_detail

inline constexpr std::size_t kSensitivityOutputCount =
    catalogue_detail::outputs_of(kRunMeasureFields) +
    catalogue_detail::outputs_of(kLinearStabilityFields) +
    catalogue_detail::outputs_of(kMarginFields);

// The sensitivity outputs, in the order of their places (a place beyond the count does not
// compile; a place taken twice leaves a hole, refused by the static_assert below).
inline constexpr std::array<SensitivityOutput, kSensitivityOutputCount> kSensitivityOutputs = [] {
  std::array<SensitivityOutput, kSensitivityOutputCount> out{};
  auto place = [&out](int at) -> SensitivityOutput& {
    return out.at(static_cast<std::size_t>(at - 1));
  };
  for (const auto& f : kRunMeasureFields)
    if (f.sensitivity > 0) place(f.sensitivity) = {f.name, f.units, f.member, nullptr, nullptr};
  for (const auto& f : kLinearStabilityFields)
    if (f.sensitivity > 0) place(f.sensitivity) = {f.name, f.units, nullptr, f.member, nullptr};
  for (const auto& f : kMarginFields)
    if (f.sensitivity > 0) place(f.sensitivity) = {f.name, f.units, nullptr, nullptr, f.member};
  return out;
}();
static_assert(
    [] {
      for (const auto& o : kSensitivityOutputs)
        if (o.name.empty()) return false;
      return true;
    }(),
    "every place of a sensitivity output is taken exactly once");

// True when every field has the same bits (NaN payloads included): the reproducibility check.
inline bool bitwise_equal(const RunMeasures& a, const RunMeasures& b) {
  for (const auto& f : kRunMeasureFields)
    if (std::bit_cast<std::uint64_t>(a.*f.member) != std::bit_cast<std::uint64_t>(b.*f.member))
      return false;
  return a.diverged == b.diverged && a.samples == b.samples;
}

}  // namespace drivepop::engine
