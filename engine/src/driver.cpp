#include "drivepop/engine/driver.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace drivepop::engine {

double& driver_field(Driver& d, std::size_t column) {
  switch (column) {
    case 0:
      return d.k_y;
    case 1:
      return d.k_psi;
    case 2:
      return d.y0;
    case 3:
      return d.psi0;
    case 4:
      return d.tau;
    case 5:
      return d.ms_delta_h;
    case 6:
      return d.ms_y_m;
    default:
      throw std::out_of_range("driver_field: column index out of range");
  }
}

double driver_field(const Driver& d, std::size_t column) {
  return driver_field(const_cast<Driver&>(d), column);
}

void validate(const Driver& d) {
  for (std::size_t i = 0; i < kDriverColumns.size(); ++i) {
    const double v = driver_field(d, i);
    const bool tau = (i == 4);
    const bool ok = std::isfinite(v) && (tau ? v > 0.0 : v >= 0.0);
    if (!ok) {
      std::ostringstream os;
      os << kDriverColumns[i] << " = " << v << " violates "
         << (std::isfinite(v) ? (tau ? "tau > 0" : std::string(kDriverColumns[i]) + " >= 0")
                              : std::string("finite value"));
      throw std::invalid_argument(os.str());
    }
  }
}

}  // namespace drivepop::engine
