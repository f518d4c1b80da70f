#pragma once
// Measures per segment of a course, and its cone gates (docs/science/model.md, "Measures per
// segment"). A step belongs to the segment that holds the vehicle's path position s at that step
// (s = speed dt (k - first course step), as curvature_per_step defines it; segment i holds
// segment_start_ft(i) <= s < segment_start_ft(i + 1)); the warm-up's steps and those at or past
// the course's end belong to no segment. Only the measurement window's steps count, so a
// segment outside the window has no sample and NaN measures. The kernels accumulate the
// whole-window sums and take a snapshot of them where a segment begins: a segment's sums are the
// difference of two snapshots, so a lane departure or a steering reversal counts in the segment
// where it starts or is detected; the maximum |y| restarts at every boundary.
//
// Cone gates: over a cone lane's s range (s_start_ft <= s <= s_end_ft, window steps only) a side
// of the lane is hit when the vehicle body (centre y -+ vehicle_width_ft / 2, the lane model's
// vehicle width, SimulationOptions) is beyond that edge (y - w/2 < right_edge_ft, or
// y + w/2 > left_edge_ft) at some step; cones_hit counts the sides hit (at most two per lane),
// all_gates_passed is 1 when none is.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/field_measures.hpp"

namespace drivepop::engine {

// One segment's measures of one run (their names and units: kSegmentMeasureFields).
struct SegmentMeasures {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double sdlp = kNaN;              // standard deviation of y over the segment's samples, ft
  double mean_lat = kNaN;          // mean y, ft
  double max_abs_lat = kNaN;       // max |y|, ft
  double lane_departures = kNaN;   // departures that start in the segment
  double lane_departure_s = kNaN;  // time with a wheel over an edge within the segment, s
  double tlc_p50 = kNaN;           // TLC median, s (histogram as RunMeasures::tlc_p50)
  double tlc_p05 = kNaN;           // TLC 5th percentile, s
  double tlc_below_1s_frac = kNaN;
  double srr = kNaN;  // filtered reversals detected in the segment per minute of it
  std::int64_t samples = 0;
};

// One run's cone gates (NaN: diverged; a course without cone lanes has none).
struct GateMeasures {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double cones_hit = kNaN;
  double all_gates_passed = kNaN;
};

// Where the kernels write them: segments[run * segment count + segment] and gates[run], each
// empty when not wanted (then the kernel computes none of it); see Kernel::run.
struct CourseOutput {
  std::span<SegmentMeasures> segments = {};
  std::span<GateMeasures> gates = {};
};

// A course as steps of one run (shared by every lane of a batch).
struct CourseSteps {
  // boundary[i] (i = 0 .. segments): the first window step of segment i; segment i's steps are
  // [boundary[i], boundary[i + 1]); nondecreasing, within [k_window, total].
  std::vector<std::int64_t> boundary;
  struct Gate {
    std::int64_t begin, end;   // window steps [begin, end) inside the cone lane's s range
    double right_ft, left_ft;  // the edges moved in by half the vehicle width: a hit is
                               // y < right_ft or y > left_ft
  };
  std::vector<Gate> gates;
  std::size_t segments() const { return boundary.empty() ? 0 : boundary.size() - 1; }
};

// Throws std::invalid_argument as curvature_per_step does.
CourseSteps course_steps(const Course& course, double speed_ft_per_s, double dt_s,
                         double vehicle_width_ft, std::int64_t k_window, std::int64_t total);

// The whole-window accumulators at one step (before the step's sample): what a segment's
// measures are differences of.
struct WindowSnapshot {
  double y = 0, y2 = 0, departures = 0, over_edge = 0, reversals = 0;
  std::int64_t samples = 0;
  TlcHistogram tlc{};
};

// The measures of the samples between two snapshots, given their maximum |y|.
SegmentMeasures segment_between(const WindowSnapshot& from, const WindowSnapshot& to,
                                double max_abs_y, double dt_s);

}  // namespace drivepop::engine
