#pragma once
// ln |Gamma(x)| through glibc's lgamma_r: std::lgamma's value, without its write to the global
// signgam, which is a data race when callers run on several threads (population fits in the
// bootstrap, sensitivity indices).
#include <cmath>

namespace drivepop::support {

inline double log_gamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}

}  // namespace drivepop::support
