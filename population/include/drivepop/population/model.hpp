#pragma once
// The population model: the subjects it was fitted to, one hurdle marginal per free driver
// parameter, a copula, and bootstrap confidence intervals. Fit with fit_population(); write and
// read with model_file.hpp; draw drivers with sampler.hpp.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

#include "drivepop/population/copula.hpp"
#include "drivepop/population/marginal.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::population {

// The six free parameters of Table 4, in this order (tau is fixed, eq. 4).
inline constexpr std::array<std::string_view, 6> kFreeParameters = {"k_y",  "k_psi",      "y0",
                                                                    "psi0", "ms_delta_h", "ms_y_m"};
inline constexpr std::size_t kNumFree = kFreeParameters.size();
// Index of each free parameter in engine::kDriverColumns.
inline constexpr std::array<std::size_t, 6> kFreeDriverColumn = {0, 1, 2, 3, 5, 6};

inline constexpr std::string_view kCarsonTable4 = "carson1975_table4_phase2_parameters";

struct Subjects {
  std::string source;            // file name or "embedded:carson1975_table4_..."
  std::vector<std::string> ids;  // model/subject/id column (or "1", "2", ...)
  Eigen::MatrixXd values;        // n x 6, kFreeParameters order
  double tau = 0.5;              // s, common to all subjects
};

// Subjects from a table with the six kFreeParameters columns, optionally an id column
// ("model", "subject" or "id") and "tau" (which must be the same for every row). Any other
// column, a negative or non-finite value, a varying tau or fewer than kMinSubjects rows is
// refused: std::invalid_argument "<file>:<line>: column '<c>' value <v> violates <rule>".
inline constexpr std::size_t kMinSubjects = 5;
Subjects subjects_from_table(const Table& t);
Subjects read_subjects_csv(const std::string& path);
Subjects carson1975_subjects();  // Table 4

struct FitOptions {
  std::uint64_t seed = 1;                  // bootstrap stream (engine::Stream::kBootstrap)
  std::size_t bootstrap_resamples = 1000;  // 0 = no bootstrap
  double ci_level = 0.95;                  // percentile intervals
  MarginalOptions marginal;                // candidate families (all by default)
  // Per parameter (kFreeParameters order): force this family instead of the AICc choice.
  std::array<bool, kNumFree> force{};
  std::array<Family, kNumFree> forced{};
  CopulaOptions copula;
};

// Throws std::invalid_argument "Invalid fit option: <name> = <value> violates <rule>".
void validate(const FitOptions& o);

struct Interval {
  double lower = 0.0;
  double upper = 0.0;
};

struct Bootstrap {
  std::size_t resamples = 0;  // requested
  std::size_t failed = 0;     // resamples where a fixed family or the copula could not be fitted
  double level = 0.95;
  std::string first_failure;  // reason of the first failed resample (empty if none)
  std::array<std::vector<Interval>, kNumFree> params;  // per marginal, per family parameter
  std::array<Interval, kNumFree> p_zero{};
  Eigen::MatrixXd correlation_lower, correlation_upper;  // of the copula correlation
};

struct PopulationModel {
  std::string software_version;  // drivepop version that fitted the model
  Subjects subjects;
  FitOptions options;
  std::array<Marginal, kNumFree> marginals;
  CopulaFit copula;
  Bootstrap bootstrap;
};

// Fits marginals (AICc over the candidates, hurdle at zero), the copula and, if requested, the
// bootstrap intervals (families fixed at the full-sample choice; resample b uses
// make_engine(RunKey{seed, 0, b, 0}, Stream::kBootstrap)). Deterministic for any thread count.
PopulationModel fit_population(const Subjects& subjects, const FitOptions& options = {});

// Refits `like`'s families, copula kind and shrinkage method to other data (no bootstrap):
// used for bootstrap resamples and the population-of-populations sampling. Returns false with
// the reason if a family cannot be fitted to these data.
bool refit_population(const PopulationModel& like, const Eigen::MatrixXd& values,
                      PopulationModel& out, std::string& reason);

// Row indices of bootstrap resample `key_driver` drawn with the key RunKey{seed, variant,
// key_driver, replicate} on Stream::kBootstrap.
std::vector<std::size_t> bootstrap_rows(std::size_t n, std::uint64_t seed, std::uint64_t variant,
                                        std::uint64_t index, std::uint64_t replicate);

// The human-readable report `drivepop fit` prints: every candidate per parameter with its
// AICc, BIC, KS and AD, the choice, the hurdle, the copula and its shrinkage, and the fitted
// rank correlations beside the sample ones.
std::string format_fit_report(const PopulationModel& m);

}  // namespace drivepop::population
