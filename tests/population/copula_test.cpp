// Tests of population/src/copula.cpp: mid-ranks, normal scores, shrinkage intensity and
// positive definiteness.
#include "drivepop/population/copula.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <boost/random/mersenne_twister.hpp>
#include <boost/random/normal_distribution.hpp>

#include "drivepop/population/model.hpp"

namespace dp = drivepop::population;

namespace {
Eigen::MatrixXd gaussian_data(const Eigen::MatrixXd& corr, Eigen::Index n, std::uint64_t seed) {
  boost::random::mt19937_64 eng(seed);
  boost::random::normal_distribution<double> nd;
  const Eigen::MatrixXd L = Eigen::LLT<Eigen::MatrixXd>(corr).matrixL();
  Eigen::MatrixXd x(n, corr.rows());
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::VectorXd e(corr.rows());
    for (auto& v : e) v = nd(eng);
    x.row(i) = (L * e).transpose().array().exp();  // a monotone transform: same copula
  }
  return x;
}
}  // namespace

TEST(Copula, MidRanksAndNormalScores) {
  const std::vector<double> x = {0.0, 3.0, 0.0, 1.0};
  const auto r = dp::mid_ranks(x);
  EXPECT_EQ(r, (std::vector<double>{1.5, 4.0, 1.5, 3.0}));
  const auto z = dp::normal_scores(x);
  EXPECT_DOUBLE_EQ(z[0], z[2]);                  // tied zeros share a score
  EXPECT_NEAR(z[1], 0.8416212335729143, 1e-12);  // Phi^-1(4/5)
  EXPECT_NEAR(z[3], 0.2533471031357997, 1e-12);  // Phi^-1(3/5)
}

TEST(Copula, SpearmanOfGaussianCopula) {
  Eigen::MatrixXd r(2, 2);
  r << 1.0, 0.5, 0.5, 1.0;
  EXPECT_NEAR(dp::spearman_of_gaussian(r)(0, 1), 6.0 / M_PI * std::asin(0.25), 1e-15);
}

TEST(Copula, ShrinkageIsSmallForStrongAndLargeForNoDependence) {
  const Eigen::Index p = 6;
  Eigen::MatrixXd strong = Eigen::MatrixXd::Constant(p, p, 0.7);
  strong.diagonal().setOnes();
  const auto fs = dp::fit_copula(gaussian_data(strong, 500, 1));
  EXPECT_LT(fs.intensity_schafer_strimmer, 0.05);
  EXPECT_LT(fs.intensity_loo_cv, 0.1);
  EXPECT_NEAR(fs.correlation(0, 1), 0.7, 0.08);
  const auto fi = dp::fit_copula(gaussian_data(Eigen::MatrixXd::Identity(p, p), 500, 2));
  EXPECT_GT(fi.intensity_schafer_strimmer, 0.6);
  EXPECT_GT(fi.intensity_loo_cv, 0.5);
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = 0; j < p; ++j)
      if (i != j) {
        EXPECT_LT(std::abs(fi.correlation(i, j)), 0.05);
      }
}

TEST(Copula, RaisedToStayPositiveDefinite) {
  // Four rows in six columns: the sample correlation is singular; lambda = 0 is refused.
  Eigen::MatrixXd x(4, 6);
  x << 1, 2, 3, 4, 5, 6,  //
      2, 1, 4, 3, 6, 5,   //
      3, 4, 1, 2, 4, 1,   //
      4, 3, 2, 1, 1, 2;
  dp::CopulaOptions o;
  o.shrinkage = dp::ShrinkageMethod::kFixed;
  o.fixed_intensity = 0.0;
  const auto f = dp::fit_copula(x, o);
  EXPECT_TRUE(f.raised_for_definiteness);
  EXPECT_GT(f.intensity, 0.0);
  EXPECT_GE(f.min_eigenvalue, o.min_eigenvalue * (1.0 - 1e-9));
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(f.correlation).info(), Eigen::Success);
}

TEST(Copula, TableFourKyAndMakeWorkSteeringAreStronglyPositive) {
  const auto s = dp::carson1975_subjects();
  const auto f = dp::fit_copula(s.values);
  // k_y (col 0) with ms_delta_h (col 4): sample Spearman > 0.8 in Table 4.
  EXPECT_GT(f.sample_spearman(0, 4), 0.8);
  EXPECT_GT(f.correlation(0, 4), 0.0);
  EXPECT_LT(f.correlation(0, 4), f.sample_normal_score(0, 4));  // shrunk towards 0
  EXPECT_GT(f.intensity, 0.0);
  EXPECT_LT(f.intensity, 1.0);
  EXPECT_GE(f.min_eigenvalue, 1e-3);
  const auto ind = dp::fit_copula(s.values, {dp::CopulaKind::kIndependence});
  EXPECT_TRUE(ind.correlation.isIdentity(0.0));
}

TEST(Copula, ConstantColumnIsRefused) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(8, 6);
  x.col(2).setConstant(1.0);
  EXPECT_THROW(dp::fit_copula(x), std::invalid_argument);
}
