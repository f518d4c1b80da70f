#pragma once
// Nelder-Mead minimisation (standard coefficients 1, 2, 0.5, 0.5) for small, deterministic
// problems: the population's marginal fits and the thesis's least-squares calibrations.
#include <cstddef>
#include <functional>
#include <vector>

namespace drivepop::support {

using Objective = std::function<double(const std::vector<double>&)>;

struct Minimum {
  std::vector<double> x;
  double f;
  std::size_t evaluations;
};

struct NelderMeadOptions {
  std::size_t max_evaluations = 1000;  // no new iteration starts at or above this count
  // Stop when f(worst) - f(best) <= f_tolerance (1 + |f(best)|) and every vertex is within
  // x_tolerance of the best in every coordinate.
  double f_tolerance = 1e-8;
  double x_tolerance = 1e-6;
  // How the simplex is held between iterations. kInPlace: each vertex keeps its slot, and the
  // centroid sums the vertices in slot order; kRanked: the vertices are moved into rank order
  // (best first) each iteration, and the centroid sums them in rank order. The two order the
  // centroid's additions differently and so differ in last bits; each caller keeps the one its
  // published fits were made with.
  enum class Simplex { kInPlace, kRanked } simplex = Simplex::kInPlace;
};

// Minimises f from x0; the first simplex adds step[i] to coordinate i of x0 (step has x0's
// size). Returns the best vertex, its value and the number of evaluations of f.
Minimum nelder_mead(const Objective& f, const std::vector<double>& x0,
                    const std::vector<double>& step, const NelderMeadOptions& options);

}  // namespace drivepop::support
