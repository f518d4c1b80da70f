#pragma once
// The standard normal distribution through Boost.Math's (accurate in both tails: erfc and its
// inverse). Boost's rules apply: a non-finite argument of the CDF, or a probability outside
// (0, 1) of the quantile, throws.
namespace drivepop::support {

double normal_cdf(double z);       // Phi(z)
double normal_sf(double z);        // 1 - Phi(z), without cancellation in the upper tail
double normal_quantile(double p);  // Phi^-1(p), 0 < p < 1

}  // namespace drivepop::support
