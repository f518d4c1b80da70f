#pragma once
// Eq. 26: the gain compensation for a threshold. With a Gaussian signal of standard deviation
// sigma and a gate at y0 = R sigma, the gated output's mean square shrinks by
// M(R) = 2 [R phi(R) + 1 - Phi(R)] = sqrt(2/pi) R exp(-R^2/2) + 2 (1 - Phi(R)) (eq. 23);
// H(R) = M(R)^(-1/2) restores it: k_y = H(R) sigma_dL / sigma_y. (The thesis prints 0.8 for
// sqrt(2/pi) = 0.798.)

namespace drivepop::engine {

double gated_mean_square_fraction(double R);  // M(R), R >= 0
double threshold_gain_factor(double R);       // H(R) = M(R)^(-1/2), R >= 0

}  // namespace drivepop::engine
