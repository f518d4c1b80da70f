#pragma once
// Dependence between driver parameters: a Gaussian copula fitted on normal scores (van der
// Waerden scores of mid-ranks, so ties and exact zeros share a score), its correlation shrunk
// towards independence so the matrix stays positive definite and is not over-fitted to a
// handful of subjects. An independence copula is the alternative.

#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

namespace drivepop::population {

enum class CopulaKind { kGaussian, kIndependence };
std::string_view copula_kind_name(CopulaKind k);  // "gaussian", "independence"
CopulaKind copula_kind_from_name(std::string_view name);

// How the shrinkage intensity lambda of R = (1 - lambda) R_sample + lambda I is chosen.
enum class ShrinkageMethod {
  kSchaferStrimmer,  // analytic Ledoit-Wolf-type estimate for a correlation matrix
                     // (Schafer & Strimmer 2005, target "identity"), clipped to [0, 1]
  kLooCv,            // maximises the leave-one-out Gaussian-copula log-likelihood over a grid
  kFixed,            // CopulaOptions::fixed_intensity
};
std::string_view shrinkage_method_name(ShrinkageMethod m);  // "schafer_strimmer", "loo_cv", "fixed"
ShrinkageMethod shrinkage_method_from_name(std::string_view name);

struct CopulaOptions {
  CopulaKind kind = CopulaKind::kGaussian;
  ShrinkageMethod shrinkage = ShrinkageMethod::kSchaferStrimmer;
  double fixed_intensity = 0.0;  // for kFixed, in [0, 1]
  // Smallest eigenvalue the shrunk matrix must have; lambda is raised to reach it.
  double min_eigenvalue = 1e-3;
};

struct CopulaFit {
  CopulaKind kind = CopulaKind::kGaussian;
  ShrinkageMethod method = ShrinkageMethod::kSchaferStrimmer;
  double intensity = 0.0;                   // lambda used (after any raise for definiteness)
  double intensity_schafer_strimmer = 0.0;  // both estimates, reported side by side
  double intensity_loo_cv = 0.0;
  bool raised_for_definiteness = false;
  double min_eigenvalue = 1.0;          // of `correlation`
  Eigen::MatrixXd correlation;          // the copula's correlation (identity if independence)
  Eigen::MatrixXd sample_normal_score;  // unshrunk correlation of the normal scores
  Eigen::MatrixXd sample_spearman;      // Spearman rank correlation of the data (mid-ranks)
};

// Mid-ranks 1..n (ties get the mean of their ranks).
std::vector<double> mid_ranks(std::span<const double> x);
// Van der Waerden normal scores Phi^-1(rank / (n + 1)) of the mid-ranks.
std::vector<double> normal_scores(std::span<const double> x);
// Pearson correlation matrix of the columns (a constant column throws std::invalid_argument).
Eigen::MatrixXd pearson(const Eigen::MatrixXd& data);
// Spearman matrix: Pearson correlation of the columns' mid-ranks.
Eigen::MatrixXd spearman(const Eigen::MatrixXd& data);
// Spearman's rho implied by a Gaussian copula: (6 / pi) asin(r / 2), elementwise.
Eigen::MatrixXd spearman_of_gaussian(const Eigen::MatrixXd& correlation);

// The Schafer-Strimmer intensity for standardised columns of `scores` (n x p).
double schafer_strimmer_intensity(const Eigen::MatrixXd& scores);
// The leave-one-out cross-validated intensity on the grid 0, 0.01, ..., 1.
double loo_cv_intensity(const Eigen::MatrixXd& scores, double min_eigenvalue);

// data: n subjects x p parameters. Throws std::invalid_argument on a constant column or n < 3.
CopulaFit fit_copula(const Eigen::MatrixXd& data, const CopulaOptions& options = {});

}  // namespace drivepop::population
