#include "drivepop/support/nelder_mead.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace drivepop::support {
namespace {

double rosenbrock(const std::vector<double>& x) {
  return 100.0 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1.0 - x[0], 2);
}

TEST(NelderMead, FindsTheRosenbrockMinimumInEitherSimplexOrder) {
  for (auto order : {NelderMeadOptions::Simplex::kInPlace, NelderMeadOptions::Simplex::kRanked}) {
    NelderMeadOptions o;
    o.max_evaluations = 5000;
    o.f_tolerance = 1e-14;
    o.x_tolerance = 1e-9;
    o.simplex = order;
    const Minimum m = nelder_mead(rosenbrock, {-1.2, 1.0}, {0.5, 0.5}, o);
    EXPECT_NEAR(m.x[0], 1.0, 1e-6);
    EXPECT_NEAR(m.x[1], 1.0, 1e-6);
    EXPECT_LT(m.f, 1e-12);
    EXPECT_LT(m.evaluations, o.max_evaluations);
    EXPECT_EQ(m.f, rosenbrock(m.x));
  }
}

TEST(NelderMead, StopsAtTheEvaluationBudget) {
  NelderMeadOptions o;
  o.max_evaluations = 10;
  std::size_t calls = 0;
  const Objective f = [&](const std::vector<double>& x) {
    ++calls;
    return rosenbrock(x);
  };
  const Minimum m = nelder_mead(f, {-1.2, 1.0}, {0.1, 0.1}, o);
  EXPECT_EQ(m.evaluations, calls);
  // The budget is checked before each iteration, which costs at most n + 2 evaluations.
  EXPECT_GE(m.evaluations, 10u);
  EXPECT_LE(m.evaluations, 10u + 3u);
}

TEST(NelderMead, RefusesAStepPerCoordinateMismatch) {
  EXPECT_THROW(nelder_mead(rosenbrock, {0.0, 0.0}, {0.1}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace drivepop::support
