#include "drivepop/engine/segment_measures.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace drivepop::engine {

namespace {

// The first step k in [k0, total] whose path position (k - k0) h (curvature_per_step's
// expression) is >= s (strict: > s), or total if none.
std::int64_t first_step_at(double s, double h, std::int64_t k0, std::int64_t total, bool strict) {
  const auto reached = [&](std::int64_t k) {
    const double at = static_cast<double>(k - k0) * h;
    return strict ? at > s : at >= s;
  };
  const double guess = std::ceil(s / h);
  if (!(guess < static_cast<double>(total - k0))) return total;
  std::int64_t k = k0 + std::max<std::int64_t>(0, static_cast<std::int64_t>(guess));
  while (k > k0 && reached(k - 1)) --k;
  while (k < total && !reached(k)) ++k;
  return k;
}

}  // namespace

CourseSteps course_steps(const Course& course, double speed_ft_per_s, double dt_s,
                         double vehicle_width_ft, std::int64_t k_window, std::int64_t total) {
  if (!(std::isfinite(speed_ft_per_s) && speed_ft_per_s > 0.0) ||
      !(std::isfinite(dt_s) && dt_s > 0.0) || k_window < 0 || total < k_window)
    throw std::invalid_argument("course_steps: speed_ft_per_s = " + std::to_string(speed_ft_per_s) +
                                ", dt_s = " + std::to_string(dt_s) +
                                " violate speed_ft_per_s > 0, dt_s > 0, 0 <= k_window <= total");
  const double h = speed_ft_per_s * dt_s;
  CourseSteps out;
  const std::size_t n = course.segments().size();
  if (n > 0)
    for (std::size_t i = 0; i <= n; ++i)
      out.boundary.push_back(first_step_at(course.segment_start_ft(i), h, k_window, total, false));
  const double half = 0.5 * vehicle_width_ft;
  for (const ConeLane& c : course.cone_lanes())
    out.gates.push_back({first_step_at(c.s_start_ft, h, k_window, total, false),
                         first_step_at(c.s_end_ft, h, k_window, total, true),
                         c.right_edge_ft + half, c.left_edge_ft - half});
  return out;
}

SegmentMeasures segment_between(const WindowSnapshot& from, const WindowSnapshot& to,
                                double max_abs_y, double dt_s) {
  SegmentMeasures m;
  m.samples = to.samples - from.samples;
  if (m.samples <= 0) return m;
  const double count = static_cast<double>(m.samples);
  m.mean_lat = (to.y - from.y) / count;
  const double ms = (to.y2 - from.y2) / count;
  m.sdlp = std::sqrt(std::max(0.0, ms - m.mean_lat * m.mean_lat));
  m.max_abs_lat = max_abs_y;
  m.lane_departures = to.departures - from.departures;
  m.lane_departure_s = (to.over_edge - from.over_edge) * dt_s;
  TlcHistogram h;
  for (std::size_t b = 0; b < h.size(); ++b) h[b] = to.tlc[b] - from.tlc[b];
  m.tlc_p50 = tlc_quantile(h, 0.50);
  m.tlc_p05 = tlc_quantile(h, 0.05);
  m.tlc_below_1s_frac = tlc_fraction_below_one_second(h);
  m.srr = (to.reversals - from.reversals) / (count * dt_s / 60.0);
  return m;
}

}  // namespace drivepop::engine
