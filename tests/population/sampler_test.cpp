// Tests of population/src/sampler.cpp: reproducibility across N and threads, the sampled
// marginals and rank correlations against the fitted model, stratification of LHS and Sobol,
// the rejection rule, and the population of populations.
#include "drivepop/population/sampler.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "drivepop/population/copula.hpp"

namespace dp = drivepop::population;
using drivepop::engine::Driver;
using drivepop::engine::driver_field;

namespace {
const dp::PopulationModel& fitted(dp::CopulaKind kind = dp::CopulaKind::kGaussian) {
  static const dp::PopulationModel g = [] {
    dp::FitOptions o;
    o.bootstrap_resamples = 0;
    return dp::fit_population(dp::carson1975_subjects(), o);
  }();
  static const dp::PopulationModel i = [] {
    dp::FitOptions o;
    o.bootstrap_resamples = 0;
    o.copula.kind = dp::CopulaKind::kIndependence;
    return dp::fit_population(dp::carson1975_subjects(), o);
  }();
  return kind == dp::CopulaKind::kGaussian ? g : i;
}

std::vector<double> param(const std::vector<Driver>& d, std::size_t j) {
  std::vector<double> v;
  for (const auto& x : d) v.push_back(driver_field(x, dp::kFreeDriverColumn[j]));
  return v;
}

bool same_driver_bits(const Driver& a, const Driver& b) {
  for (std::size_t c = 0; c < drivepop::engine::kDriverColumns.size(); ++c)
    if (std::bit_cast<std::uint64_t>(driver_field(a, c)) !=
        std::bit_cast<std::uint64_t>(driver_field(b, c)))
      return false;
  return true;
}

// sup |F_n - F| for a distribution that may have an atom at 0.
double ks(std::vector<double> x, const dp::Marginal& m) {
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::size_t j = i;
    while (j + 1 < x.size() && x[j + 1] == x[i]) ++j;
    const double f = m.cdf(x[i]);
    const double below = x[i] > 0.0 ? m.cdf(std::nextafter(x[i], 0.0)) : 0.0;
    d = std::max({d, std::abs(static_cast<double>(j + 1) / n - f),
                  std::abs(static_cast<double>(i) / n - below)});
    i = j;
  }
  return d;
}
}  // namespace

TEST(Sampler, MonteCarloDriverIDoesNotDependOnNOrThreads) {
  const auto& m = fitted();
  dp::SampleOptions o;
  o.seed = 42;
  o.n = 3000;
  o.threads = 1;
  const auto a = dp::sample_drivers(m, o);
  o.threads = 2;
  const auto b = dp::sample_drivers(m, o);
  o.n = 700;
  const auto c = dp::sample_drivers(m, o);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_TRUE(same_driver_bits(a[i], b[i])) << i;
  for (std::size_t i = 0; i < c.size(); ++i) ASSERT_TRUE(same_driver_bits(a[i], c[i])) << i;
  for (std::size_t i : {0u, 1u, 699u, 2999u})
    EXPECT_TRUE(same_driver_bits(a[i], dp::replay_mc_driver(m, 42, i))) << i;
  o.seed = 43;
  EXPECT_FALSE(same_driver_bits(dp::sample_drivers(m, o)[0], a[0]));
}

TEST(Sampler, LhsAndSobolDoNotDependOnThreads) {
  const auto& m = fitted();
  for (auto method : {dp::SampleMethod::kLatinHypercube, dp::SampleMethod::kSobol}) {
    dp::SampleOptions o;
    o.n = 2000;
    o.method = method;
    o.threads = 1;
    const auto a = dp::sample_drivers(m, o);
    o.threads = 2;
    const auto b = dp::sample_drivers(m, o);
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_TRUE(same_driver_bits(a[i], b[i])) << i;
  }
  // Sobol point i does not depend on N either.
  dp::SampleOptions o;
  o.method = dp::SampleMethod::kSobol;
  o.n = 1000;
  const auto a = dp::sample_drivers(m, o);
  o.n = 300;
  const auto c = dp::sample_drivers(m, o);
  for (std::size_t i = 0; i < c.size(); ++i) ASSERT_TRUE(same_driver_bits(a[i], c[i])) << i;
}

TEST(Sampler, SampledMarginalsAndRankCorrelationsMatchTheFit) {
  const auto& m = fitted();
  const double n = 20000;
  const double ks_crit = 1.95 / std::sqrt(n);  // 0.1% critical value of the KS statistic
  for (auto method : {dp::SampleMethod::kMonteCarlo, dp::SampleMethod::kLatinHypercube,
                      dp::SampleMethod::kSobol}) {
    dp::SampleOptions o;
    o.n = static_cast<std::size_t>(n);
    o.seed = 5;
    o.method = method;
    const auto d = dp::sample_drivers(m, o);
    Eigen::MatrixXd x(o.n, dp::kNumFree);
    for (std::size_t j = 0; j < dp::kNumFree; ++j) {
      const auto v = param(d, j);
      for (std::size_t i = 0; i < v.size(); ++i) x(static_cast<Eigen::Index>(i), j) = v[i];
      EXPECT_LT(ks(v, m.marginals[j]), ks_crit)
          << dp::sample_method_name(method) << " " << m.marginals[j].name;
      const double zeros = static_cast<double>(std::count(v.begin(), v.end(), 0.0)) / n;
      const double p0 = m.marginals[j].p_zero;
      EXPECT_NEAR(zeros, p0, 4.0 * std::sqrt(p0 * (1 - p0) / n) + 1e-12);
    }
    // Rank correlations: the copula's (6/pi) asin(r/2) for the four parameters without an atom
    // (standard error of Spearman's rho (1 - rho^2)/sqrt(n) < 0.0071: 4 SE = 0.03); pairs with
    // an atom at 0 have ties, which pull |rho_S| down by a few percent: 0.06.
    const Eigen::MatrixXd rs = dp::spearman(x);
    const Eigen::MatrixXd fit = dp::spearman_of_gaussian(m.copula.correlation);
    for (Eigen::Index i = 0; i < 6; ++i)
      for (Eigen::Index k = i + 1; k < 6; ++k) {
        const bool atom = m.marginals[i].p_zero > 0 || m.marginals[k].p_zero > 0;
        EXPECT_NEAR(rs(i, k), fit(i, k), atom ? 0.06 : 0.03)
            << dp::sample_method_name(method) << " " << i << "," << k;
      }
  }
}

TEST(Sampler, LatinHypercubeAndSobolStratifyEachParameter) {
  const auto& m = fitted(dp::CopulaKind::kIndependence);
  for (auto method : {dp::SampleMethod::kLatinHypercube, dp::SampleMethod::kSobol}) {
    dp::SampleOptions o;
    o.n = 256;
    o.method = method;
    const auto d = dp::sample_drivers(m, o);
    for (std::size_t j : {0u, 1u, 4u, 5u}) {  // the parameters without an atom at 0
      std::set<long> strata;
      for (double v : param(d, j))
        strata.insert(static_cast<long>(std::floor(m.marginals[j].cdf(v) * 256.0)));
      EXPECT_EQ(strata.size(), 256u) << dp::sample_method_name(method) << " " << j;
    }
  }
}

TEST(Sampler, ChangingOneMarginalOrTheCopulaLeavesTheOthersAlone) {
  dp::FitOptions f;
  f.bootstrap_resamples = 0;
  f.force[4] = true;
  f.forced[4] = dp::Family::kWeibull;  // ms_delta_h
  const auto other = dp::fit_population(dp::carson1975_subjects(), f);
  ASSERT_NE(other.marginals[4].continuous.family, fitted().marginals[4].continuous.family);
  dp::SampleOptions o;
  o.n = 500;
  const auto a = dp::sample_drivers(fitted(), o);
  const auto b = dp::sample_drivers(other, o);
  const auto c = dp::sample_drivers(fitted(dp::CopulaKind::kIndependence), o);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j : {0u, 1u, 2u, 3u, 5u})
      EXPECT_EQ(std::bit_cast<std::uint64_t>(driver_field(a[i], dp::kFreeDriverColumn[j])),
                std::bit_cast<std::uint64_t>(driver_field(b[i], dp::kFreeDriverColumn[j])));
    differ += a[i].ms_delta_h != b[i].ms_delta_h;
    // k_y is the first coordinate of the Cholesky factor: the copula does not move it.
    EXPECT_NEAR(a[i].k_y, c[i].k_y, 1e-12 * a[i].k_y);
  }
  EXPECT_GT(differ, 400u);
}

TEST(Sampler, RejectedDrawsAreRedrawnAndCounted) {
  const auto& m = fitted();
  const double median = m.marginals[0].quantile(0.5);
  dp::SampleOptions o;
  o.n = 4000;
  o.acceptable = [median](const Driver& d) { return d.k_y <= median; };
  const auto r = dp::sample_population(m, o);
  EXPECT_EQ(r.report.unresolved, 0u);
  for (const auto& d : r.drivers) EXPECT_LE(d.k_y, median);
  // About half of the first draws are rejected; each rejection is counted.
  std::size_t redraws = 0, redrawn = 0;
  for (auto a : r.attempts) {
    redraws += a - 1;
    redrawn += a > 1;
  }
  EXPECT_EQ(r.report.rejected_draws, redraws);
  EXPECT_EQ(r.report.redrawn_drivers, redrawn);
  EXPECT_NEAR(static_cast<double>(redrawn) / 4000.0, 0.5, 0.04);
  // Accepted first draws are exactly the unfiltered drivers.
  o.acceptable = nullptr;
  const auto plain = dp::sample_drivers(m, o);
  for (std::size_t i = 0; i < plain.size(); ++i)
    if (r.attempts[i] == 1) {
      ASSERT_TRUE(same_driver_bits(plain[i], r.drivers[i]));
    }
  // A filter nobody passes: every driver flagged, none dropped; sample_drivers refuses.
  o.n = 20;
  o.max_attempts = 5;
  o.acceptable = [](const Driver&) { return false; };
  const auto none = dp::sample_population(m, o);
  EXPECT_EQ(none.drivers.size(), 20u);
  EXPECT_EQ(none.report.unresolved, 20u);
  EXPECT_EQ(none.report.rejected_draws, 100u);
  EXPECT_THROW(dp::sample_drivers(m, o), std::runtime_error);
}

TEST(Sampler, PopulationOfPopulationsCarriesParameterUncertainty) {
  const auto& m = fitted();
  dp::SampleOptions o;
  o.n = 2000;
  o.populations = 4;
  const auto r = dp::sample_population(m, o);
  ASSERT_EQ(r.drivers.size(), 8000u);
  EXPECT_EQ(r.report.population_sources.size(), 4u);
  std::vector<double> means;
  for (std::size_t p = 0; p < 4; ++p) {
    double s = 0;
    for (std::size_t i = 0; i < 2000; ++i) s += r.drivers[p * 2000 + i].k_y / 2000.0;
    means.push_back(s);
  }
  // The populations' mean k_y differ by more than their Monte Carlo error (~0.003 deg/ft).
  const auto [lo, hi] = std::minmax_element(means.begin(), means.end());
  EXPECT_GT(*hi - *lo, 0.02);
  o.threads = 1;
  const auto again = dp::sample_population(m, o);
  for (std::size_t i = 0; i < r.drivers.size(); ++i)
    ASSERT_TRUE(same_driver_bits(r.drivers[i], again.drivers[i]));
}

TEST(Sampler, InvalidOptions) {
  dp::SampleOptions o;
  o.n = 0;
  EXPECT_THROW(dp::sample_population(fitted(), o), std::invalid_argument);
  EXPECT_THROW(dp::sample_method_from_name("grid"), std::invalid_argument);
}
