// Global sensitivity indices against analytic answers: Shapley effects of linear models with
// correlated Gaussian inputs (closed form, Owen & Prieur 2017; Iooss & Prieur 2019 eq. for three
// inputs), Sobol indices of the Ishigami function (closed form). Each estimate is a Monte Carlo
// estimate with a fixed seed: it must lie within 4 of its own bootstrap standard errors of the
// truth, and that standard error must be small enough for the check to mean something.
#include "drivepop/analysis/sensitivity/indices.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <tbb/global_control.h>

#include "drivepop/engine/rng.hpp"

using namespace drivepop::analysis::sensitivity;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// y = b^T x with x the standard-normal latent rows scaled by sd (so x ~ N(0, D R D)).
struct Linear {
  VectorXd b, sd;
  double noise_sd = 0.0;  // plus a noise of this sd, a pure function of the point's bits
  void operator()(const MatrixXd& x, VectorXd& y) const {
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      y(i) = 0.0;
      std::uint64_t h = 0;
      for (Eigen::Index j = 0; j < x.cols(); ++j) {
        y(i) += b(j) * sd(j) * x(i, j);
        h = drivepop::engine::mix64(h ^ std::bit_cast<std::uint64_t>(x(i, j)));
      }
      if (noise_sd > 0.0) {
        drivepop::engine::NormalStream g(h);
        y(i) += noise_sd * g();
      }
    }
  }
};

MatrixXd covariance(const VectorXd& sd, const MatrixXd& r) {
  return sd.asDiagonal() * r * sd.asDiagonal();
}

void expect_within(const IndexEstimate& e, const VectorXd& truth, double max_se, const char* what) {
  for (Eigen::Index j = 0; j < truth.size(); ++j) {
    EXPECT_LT(e.standard_error(j), max_se) << what << " input " << j;
    EXPECT_NEAR(e.value(j), truth(j), 4.0 * e.standard_error(j)) << what << " input " << j;
    EXPECT_LE(e.lower(j), e.value(j)) << what << " input " << j;
    EXPECT_GE(e.upper(j), e.value(j)) << what << " input " << j;
  }
}

ShapleyOptions options() {
  ShapleyOptions o;
  o.permutations = 4000;
  o.inner = 3;
  o.variance_samples = 20000;
  o.bootstrap = 400;
  o.seed = 11;
  return o;
}

}  // namespace

// The reference itself against Iooss & Prieur's closed form for y = x1 + x2 + x3, x1 independent,
// corr(x2, x3) = rho: Sh1 = s1^2, Sh2 = s2^2 + rho s2 s3 + rho^2 (s3^2 - s2^2) / 2, Sh3 likewise.
TEST(SensitivityShapley, ExactLinearGaussianMatchesTheThreeInputClosedForm) {
  const double s1 = 1.0, s2 = 1.0, s3 = 2.0, rho = 0.6;
  MatrixXd r = MatrixXd::Identity(3, 3);
  r(1, 2) = r(2, 1) = rho;
  const VectorXd sd = (VectorXd(3) << s1, s2, s3).finished();
  const VectorXd sh = linear_gaussian_shapley(VectorXd::Ones(3), covariance(sd, r));
  EXPECT_NEAR(sh(0), s1 * s1, 1e-12);
  EXPECT_NEAR(sh(1), s2 * s2 + rho * s2 * s3 + rho * rho * (s3 * s3 - s2 * s2) / 2, 1e-12);
  EXPECT_NEAR(sh(2), s3 * s3 + rho * s2 * s3 + rho * rho * (s2 * s2 - s3 * s3) / 2, 1e-12);
  EXPECT_NEAR(sh.sum(), s1 * s1 + s2 * s2 + s3 * s3 + 2 * rho * s2 * s3, 1e-12);
}

// The estimator on y = x1 + x2 + x3 with a fourth, independent input that does not enter.
TEST(SensitivityShapley, RecoversCorrelatedLinearEffectsAndZeroForAnAbsentInput) {
  MatrixXd r = MatrixXd::Identity(4, 4);
  r(1, 2) = r(2, 1) = 0.6;
  const Linear f{(VectorXd(4) << 1, 1, 1, 0).finished(), (VectorXd(4) << 1, 1, 2, 1).finished()};
  const CopulaInputs in{{"x1", "x2", "x3", "x4"}, r, {}};
  const ShapleyResult res = shapley_effects(f, in, options());
  const VectorXd truth = linear_gaussian_shapley(f.b.cwiseProduct(f.sd), r);
  EXPECT_NEAR(truth(3), 0.0, 1e-12);
  expect_within(res.effects, truth, 0.1, "effects");
  // Shapley effects add up to the variance exactly, by construction of the estimator.
  EXPECT_NEAR(res.effects.value.sum(), res.variance, 1e-9 * res.variance);
  EXPECT_NEAR(res.variance, 8.4, 4.0 * 8.4 * std::sqrt(2.0 / 20000.0));
  expect_within(res.normalised, truth / truth.sum(), 0.015, "normalised");
}

// An input correlated with an influential one but absent from the model gets a share (a known
// property of Shapley effects, Iooss & Prieur 2019): the estimator must find the exact share.
TEST(SensitivityShapley, SharesWithACorrelatedAbsentInputAsTheExactValueSays) {
  MatrixXd r = MatrixXd::Identity(3, 3);
  r(0, 2) = r(2, 0) = 0.7;
  r(0, 1) = r(1, 0) = -0.3;
  const Linear f{(VectorXd(3) << 2, 1, 0).finished(), VectorXd::Ones(3)};
  const ShapleyResult res = shapley_effects(f, CopulaInputs{{}, r, {}}, options());
  const VectorXd truth = linear_gaussian_shapley(f.b, r);
  EXPECT_GT(truth(2), 0.3);
  expect_within(res.effects, truth, 0.1, "effects");
}

// The model's own noise (a replicate's Monte Carlo error) is not attributed to the inputs when
// its variance is given: the effects are those of the noise-free model.
TEST(SensitivityShapley, GivenNoiseVarianceIsNotAttributedToInputs) {
  MatrixXd r = MatrixXd::Identity(3, 3);
  r(0, 1) = r(1, 0) = 0.5;
  Linear f{(VectorXd(3) << 1, 1, 1).finished(), (VectorXd(3) << 1, 2, 1).finished()};
  f.noise_sd = 0.8;
  ShapleyOptions o = options();
  o.noise_variance = 0.64;
  const ShapleyResult res = shapley_effects(f, CopulaInputs{{}, r, {}}, o);
  const VectorXd truth = linear_gaussian_shapley(f.b.cwiseProduct(f.sd), r);
  expect_within(res.effects, truth, 0.12, "effects");
  EXPECT_NEAR(res.explained_variance, res.variance - 0.64, 1e-12);
  // Without it, the noise is spread over the inputs: the sum is the noisy variance.
  o.noise_variance = 0.0;
  const ShapleyResult noisy = shapley_effects(f, CopulaInputs{{}, r, {}}, o);
  EXPECT_NEAR(noisy.effects.value.sum(), noisy.variance, 1e-9);
  EXPECT_GT(noisy.effects.value.sum() - truth.sum(), 0.64 - 4 * 0.05);
}

// An output that is pure Monte Carlo noise (b = 0, the noise's variance given) has no explained
// variance: its interval straddles 0 and the output is flagged unresolved; the noisy linear
// model above is resolved.
TEST(SensitivityShapley, PureNoiseOutputIsNotResolved) {
  MatrixXd r = MatrixXd::Identity(3, 3);
  r(0, 1) = r(1, 0) = 0.5;
  Linear noise{VectorXd::Zero(3), VectorXd::Ones(3)};
  noise.noise_sd = 0.8;
  ShapleyOptions o = options();
  o.noise_variance = 0.64;
  const ShapleyResult res = shapley_effects(noise, CopulaInputs{{}, r, {}}, o);
  EXPECT_FALSE(res.resolved);
  EXPECT_LT(res.explained_lower, 0.0);
  EXPECT_GT(res.explained_upper, 0.0);
  EXPECT_LE(res.explained_lower, res.explained_variance);
  EXPECT_GE(res.explained_upper, res.explained_variance);
  Linear signal{(VectorXd(3) << 1, 1, 1).finished(), (VectorXd(3) << 1, 2, 1).finished()};
  signal.noise_sd = 0.8;
  const ShapleyResult sres = shapley_effects(signal, CopulaInputs{{}, r, {}}, o);
  EXPECT_TRUE(sres.resolved);
  EXPECT_GT(sres.explained_lower, 0.0);
}

TEST(SensitivityShapley, SameBitsWhateverTheThreadCount) {
  MatrixXd r = MatrixXd::Identity(3, 3);
  r(1, 2) = r(2, 1) = 0.4;
  const Linear f{(VectorXd(3) << 1, -1, 2).finished(), VectorXd::Ones(3), 0.3};
  ShapleyOptions o = options();
  o.permutations = 300;
  o.variance_samples = 3000;
  o.bootstrap = 50;
  ShapleyResult one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = shapley_effects(f, CopulaInputs{{}, r, {}}, o);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = shapley_effects(f, CopulaInputs{{}, r, {}}, o);
  }
  for (Eigen::Index j = 0; j < 3; ++j) {
    EXPECT_EQ(one.effects.value(j), two.effects.value(j));
    EXPECT_EQ(one.effects.lower(j), two.effects.lower(j));
    EXPECT_EQ(one.normalised.upper(j), two.normalised.upper(j));
  }
  o.seed = 12;  // and another seed gives other numbers
  EXPECT_NE(shapley_effects(f, CopulaInputs{{}, r, {}}, o).effects.value(0), one.effects.value(0));
}

TEST(SensitivityShapley, RefusesBadInputs) {
  const Linear f{VectorXd::Ones(2), VectorXd::Ones(2)};
  MatrixXd r(2, 2);
  r << 1, 1.2, 1.2, 1;  // not a correlation: not positive definite
  EXPECT_THROW(shapley_effects(f, CopulaInputs{{}, r, {}}, options()), std::invalid_argument);
  ShapleyOptions o = options();
  o.inner = 1;  // a variance needs two points
  EXPECT_THROW(shapley_effects(f, CopulaInputs{{}, MatrixXd::Identity(2, 2), {}}, o),
               std::invalid_argument);
}

// Ishigami: y = sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i ~ U(-pi, pi), a = 7, b = 0.1. Closed
// form: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8, V3 = 0,
// V13 = 8 b^2 pi^8 / 225; S1 = V1/V, S2 = V2/V, S3 = 0, ST1 = (V1 + V13)/V, ST2 = S2, ST3 = V13/V.
TEST(SensitivitySobol, IshigamiIndicesMatchTheClosedForm) {
  const double a = 7.0, b = 0.1, pi = M_PI;
  auto model = [&](const MatrixXd& x, VectorXd& y) {
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      y(i) = std::sin(x(i, 0)) + a * std::pow(std::sin(x(i, 1)), 2) +
             b * std::pow(x(i, 2), 4) * std::sin(x(i, 0));
  };
  auto uniform_pi = [pi](double u) { return -pi + 2.0 * pi * u; };
  const IndependentInputs in{{"x1", "x2", "x3"}, {uniform_pi, uniform_pi, uniform_pi}};
  SobolOptions o;
  o.samples = 1 << 15;
  o.bootstrap = 300;
  o.seed = 5;
  const SobolResult r = sobol_indices(model, in, o);
  const double v = a * a / 8 + b * std::pow(pi, 4) / 5 + b * b * std::pow(pi, 8) / 18 + 0.5;
  const double v1 = 0.5 * std::pow(1 + b * std::pow(pi, 4) / 5, 2), v2 = a * a / 8;
  const double v13 = 8 * b * b * std::pow(pi, 8) / 225;
  EXPECT_NEAR(r.variance, v, 0.02 * v);
  expect_within(r.first_order, (VectorXd(3) << v1 / v, v2 / v, 0.0).finished(), 0.02, "first");
  expect_within(r.total, (VectorXd(3) << (v1 + v13) / v, v2 / v, v13 / v).finished(), 0.02,
                "total");
  EXPECT_EQ(r.evaluations, std::size_t{(1 << 15) * 5});
}

// Batches and noise: y = x1 + 2 x2 (x uniform on (0, 1)) plus noise of variance 0.25 given per
// point in a second column. The noise-corrected Sobol indices are those of the noise-free
// output (first 1/5 and 4/5, totals the same, x3 absent: 0), the uncorrected totals carry the
// noise (0.25 / (5/12 + 0.25) for x3); three batches of N rows accumulate to 3N rows.
TEST(SensitivitySobol, NoiseColumnIsTakenOffAndBatchesAccumulate) {
  IndependentInputs in;
  for (int j = 0; j < 3; ++j) in.quantile.emplace_back([](double u) { return u; });
  const MultiModel model = [](const MatrixXd& x, MatrixXd& y) {
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      std::uint64_t h = 0;
      for (Eigen::Index j = 0; j < x.cols(); ++j)
        h = drivepop::engine::mix64(h ^ std::bit_cast<std::uint64_t>(x(i, j)));
      drivepop::engine::NormalStream g(h);
      y(i, 0) = x(i, 0) + 2.0 * x(i, 1) + 0.5 * g();
      y(i, 1) = 0.25;
    }
  };
  SobolSamples s;
  for (std::size_t b = 0; b < 3; ++b) sobol_sample(model, 2, in, 8000, 3, b, s);
  EXPECT_EQ(s.a.rows(), 24000);
  EXPECT_EQ(s.evaluations, std::size_t{24000 * 5});
  SobolOptions o;
  o.bootstrap = 200;
  const SobolResult clean = sobol_summary(s, 0, o, 1);
  const VectorXd first = (VectorXd(3) << 0.2, 0.8, 0.0).finished();
  expect_within(clean.first_order, first, 0.02, "first order, noise taken off");
  expect_within(clean.total, first, 0.02, "total, noise taken off");
  const SobolResult noisy = sobol_summary(s, 0, o);
  const double v = 5.0 / 12.0 + 0.25;
  expect_within(noisy.total,
                (VectorXd(3) << (1.0 / 12 + 0.25) / v, (4.0 / 12 + 0.25) / v, 0.25 / v).finished(),
                0.02, "total with the noise");
}
