#pragma once
// The driver of Carson (1975), eqs. 3-5: gated proportional corrections of lateral-position
// error and yaw angle through a first-order lag, plus random make-work steering.
//
// Units: k_y deg/ft, k_psi deg/deg, y0 ft, psi0 deg, tau s, ms_delta_h deg^2, ms_y_m ft^2.

#include <array>
#include <string_view>

namespace drivepop::engine {

struct Driver {
  double k_y = 0.0;         // gain on lateral-position error e = y - y_m, deg/ft
  double k_psi = 0.0;       // gain on yaw angle, deg/deg
  double y0 = 0.0;          // lateral-position threshold, ft
  double psi0 = 0.0;        // yaw threshold, deg
  double tau = 0.5;         // lag time constant, s
  double ms_delta_h = 0.0;  // mean square of make-work steering delta_H, deg^2
  double ms_y_m = 0.0;      // mean square of the reference drift y_m, ft^2
};

// Column names of a driver file and of /drivers, in this order (docs/guide/results-format.md,
// /drivers).
inline constexpr std::array<std::string_view, 7> kDriverColumns = {
    "k_y", "k_psi", "y0", "psi0", "tau", "ms_delta_h", "ms_y_m"};
inline constexpr std::array<std::string_view, 7> kDriverUnits = {"deg/ft", "deg/deg", "ft",  "deg",
                                                                 "s",      "deg^2",   "ft^2"};

// Field access by column index (0..6, in kDriverColumns order).
double& driver_field(Driver& d, std::size_t column);
double driver_field(const Driver& d, std::size_t column);

// Throws std::invalid_argument naming the parameter, its value and the rule it breaks:
// every field finite; k_y, k_psi, y0, psi0, ms_delta_h, ms_y_m >= 0; tau > 0.
void validate(const Driver& d);

// Eq. 5: the un-lagged correction delta_L0 for lateral-position error e (ft) and yaw psi (deg).
// Each term is switched on whole once its signal reaches its threshold (|e| >= y0).
inline double gated_correction(const Driver& d, double e, double psi) {
  double u = 0.0;
  if (!(e < d.y0 && -e < d.y0)) u -= d.k_y * e;  // |e| >= y0
  if (!(psi < d.psi0 && -psi < d.psi0)) u -= d.k_psi * psi;
  return u;
}

}  // namespace drivepop::engine
