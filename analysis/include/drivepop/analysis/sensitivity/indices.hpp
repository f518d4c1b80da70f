#pragma once
// Global sensitivity indices of a model output to its inputs (docs/science/sensitivity.md):
//   - Shapley effects for inputs joined by a Gaussian copula (the population model's structure),
//     by the random-permutation estimator of Song, Nelson & Staum (2016) with the exact
//     conditional sampling a Gaussian copula allows; they are non-negative, sum to the output's
//     variance and share correlated contributions (Owen 2014);
//   - first-order and total Sobol indices for independent inputs (Saltelli et al. 2010's
//     first-order and Jansen's total estimator), the cross-check for independent vehicle inputs.
// Both run in parallel and give the same bits for a given seed whatever the thread count.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace drivepop::analysis::sensitivity {

// The model: one output value per row of x (a row is one input point), written into y (sized by
// the caller). Called concurrently from several threads on different points.
using BatchModel = std::function<void(const Eigen::MatrixXd& x, Eigen::VectorXd& y)>;

// Inputs joined by a Gaussian copula: latent z ~ N(0, correlation); to_inputs maps a latent row
// to the inputs (identity when empty: the inputs are then the standard normals z).
struct CopulaInputs {
  std::vector<std::string> names;
  Eigen::MatrixXd correlation;
  std::function<void(const Eigen::MatrixXd& z, Eigen::MatrixXd& x)> to_inputs;
};

// Independent inputs, each given by its quantile function on (0, 1).
struct IndependentInputs {
  std::vector<std::string> names;
  std::vector<std::function<double(double)>> quantile;
};

// An estimate per input with its bootstrap percentile interval and standard error.
struct IndexEstimate {
  Eigen::VectorXd value, lower, upper, standard_error;
};

struct ShapleyOptions {
  std::size_t permutations = 1000;       // random input orders (m)
  std::size_t outer = 1;                 // complement points per conditional variance (N_O)
  std::size_t inner = 3;                 // conditional points per complement point (N_I)
  std::size_t variance_samples = 10000;  // points for the output variance (N_V)
  // The variance of the model's own noise at a fixed input (e.g. Monte Carlo replicates of a
  // run): the cost of the empty set, so the noise is not attributed to any input and the
  // effects sum to variance - noise_variance.
  double noise_variance = 0.0;
  std::size_t bootstrap = 1000;  // resamples of permutations and variance points
  double level = 0.95;
  std::uint64_t seed = 1;
};

struct ShapleyResult {
  IndexEstimate effects;            // variance units; they sum to explained_variance
  IndexEstimate normalised;         // effects / explained_variance
  double variance = 0.0;            // the output's variance
  double explained_variance = 0.0;  // variance - noise_variance
  // The explained variance's bootstrap interval (at the options' level) and whether it lies
  // above 0: otherwise the output is not resolved above its Monte Carlo noise, and its
  // normalised shares (a ratio to a denominator that may be 0) are noise.
  double explained_lower = 0.0, explained_upper = 0.0;
  bool resolved = false;
  std::size_t evaluations = 0;  // model evaluations
};

ShapleyResult shapley_effects(const BatchModel& model, const CopulaInputs& inputs,
                              const ShapleyOptions& options);

// Exact Shapley effects of y = b^T x, x ~ N(0, sigma): the value of a set S is
// Var(E[y | x_S]) = (sigma_S. b)^T sigma_SS^-1 (sigma_S. b), averaged over orders by enumerating
// every subset (inputs <= 20). The analytic reference of the tests (Owen & Prieur 2017).
Eigen::VectorXd linear_gaussian_shapley(const Eigen::VectorXd& b, const Eigen::MatrixXd& sigma);

struct SobolOptions {
  std::size_t samples = 10000;  // N: the model runs N (inputs + 2) times
  std::size_t bootstrap = 1000;
  double level = 0.95;
  std::uint64_t seed = 1;
};

struct SobolResult {
  IndexEstimate first_order, total;
  double variance = 0.0;
  std::size_t evaluations = 0;
};

SobolResult sobol_indices(const BatchModel& model, const IndependentInputs& inputs,
                          const SobolOptions& options);

// ---- batches: the same estimators, accumulated over batches, for several outputs ----------
//
// A study that stops when its intervals are narrow enough (analysis/sensitivity/study.hpp)
// draws the estimators' samples in batches and summarises everything drawn so far. Batch k's
// points come from streams keyed by (seed, purpose, k and the point's index): order m of the
// Shapley estimator is keyed by its global index (so batch sizes do not change an order), the
// variance and Sobol points by (batch, chunk). Batch 0 of one output is exactly what
// shapley_effects() / sobol_indices() draw. The same bits whatever the thread count.

// A model with several columns: y (rows x columns, sized by the caller) for the rows of x.
// Called concurrently from several threads on different rows.
using MultiModel = std::function<void(const Eigen::MatrixXd& x, Eigen::MatrixXd& y)>;

// What the Shapley estimator has drawn and evaluated so far.
struct ShapleySamples {
  std::size_t columns = 0;                        // model columns
  std::vector<std::vector<Eigen::Index>> orders;  // one random order of the inputs each
  // Per order: c(order[0..j]) for j = 0..d-2 (rows) and every model column (columns).
  std::vector<Eigen::MatrixXd> costs;
  Eigen::MatrixXd variance_points;  // model columns at the independent variance points
  std::size_t evaluations = 0;
};

// Sizes of one batch (ShapleyOptions' meanings).
struct ShapleyBatch {
  std::size_t permutations = 100, outer = 1, inner = 3, variance_samples = 1000;
};

// Draws and evaluates batch `batch` and appends it to `samples` (columns fixed by the first).
void shapley_sample(const MultiModel& model, std::size_t columns, const CopulaInputs& inputs,
                    const ShapleyBatch& sizes, std::uint64_t seed, std::size_t batch,
                    ShapleySamples& samples);

// Shapley effects of one model column from everything drawn so far. The noise (cost of the
// empty set) is `noise_column`'s mean over the variance points when given (a column holding,
// per point, the variance of that point's output about its expectation: e.g. the replicates'
// sample variance divided by their count when the output is their mean), resampled with the
// points in the bootstrap; otherwise options.noise_variance. Options' sizes are ignored.
ShapleyResult shapley_summary(const ShapleySamples& samples, std::size_t column,
                              std::optional<std::size_t> noise_column,
                              const ShapleyOptions& options);

// What the Sobol design has drawn and evaluated so far: rows of A, B and, per input j, A with
// column j from B (each N_total x columns).
struct SobolSamples {
  std::size_t columns = 0;
  Eigen::MatrixXd a, b;
  std::vector<Eigen::MatrixXd> ab;
  std::size_t evaluations = 0;
};

void sobol_sample(const MultiModel& model, std::size_t columns, const IndependentInputs& inputs,
                  std::size_t samples_per_batch, std::uint64_t seed, std::size_t batch,
                  SobolSamples& samples);

// Sobol indices of one model column. With `noise_column` (as for shapley_summary: per point,
// the variance of that point's output about its expectation), the indices are those of the
// noise-free output: the noise, the mean of the column over the rows of A and B, is taken off
// the variance and off Jansen's numerator (the two points of a pair carry independent noise,
// which adds the noise variance to E[(fA - fABj)^2] / 2); `variance` stays the noisy one.
SobolResult sobol_summary(const SobolSamples& samples, std::size_t column,
                          const SobolOptions& options,
                          std::optional<std::size_t> noise_column = std::nullopt);

}  // namespace drivepop::analysis::sensitivity
