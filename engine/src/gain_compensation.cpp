#include "drivepop/engine/gain_compensation.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace drivepop::engine {

double gated_mean_square_fraction(double R) {
  if (!(R >= 0.0) || !std::isfinite(R))
    throw std::invalid_argument("threshold ratio R = " + std::to_string(R) + " violates R >= 0");
  const double tail = 0.5 * std::erfc(R / std::numbers::sqrt2);  // 1 - Phi(R)
  return std::sqrt(2.0 / std::numbers::pi) * R * std::exp(-0.5 * R * R) + 2.0 * tail;
}

double threshold_gain_factor(double R) {
  return 1.0 / std::sqrt(gated_mean_square_fraction(R));
}

}  // namespace drivepop::engine
