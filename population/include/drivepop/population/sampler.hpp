#pragma once
// Synthetic drivers from a population model: plain Monte Carlo, Latin hypercube or scrambled
// Sobol points, through the copula and the hurdle marginals.
//
// Stream layout (all keys on engine::Stream::kPopulation; `pop` is 0, or 1..P for the
// population-of-populations mode):
//   attempt a of driver i:  make_engine(RunKey{seed, pop, i, a}); its first 6 outputs are the
//                           uniforms of the 6 free parameters, in kFreeParameters order (one
//                           output each, whatever the marginal or copula).
//   LHS permutation of parameter j:  RunKey{seed, pop, 0, kLhsKey + j}; the jitter within a
//                           stratum is driver i's attempt-0 uniform.
//   Sobol scramble of parameter j:   RunKey{seed, pop, 0, kSobolKey + j} (random linear matrix
//                           scramble plus digital shift of Boost.Random's sobol, point i).
//   population p's parameter draw:   bootstrap_rows(n, seed, p, 0, r) on Stream::kBootstrap,
//                           r = 0, 1, ... until the refit succeeds.
// So plain-MC driver i is the same whatever N, chunking or thread count; LHS depends on N (the
// method requires it); Sobol point i does not.
//
// Rejection rule: a draw is rejected when engine::validate() fails (physically impossible) or
// the `acceptable` predicate returns false; driver i is then redrawn with plain MC from its own
// attempts a = 1, 2, ... up to max_attempts in all. A driver with no accepted attempt keeps its
// last draw and is flagged (resolved = 0); every rejection is counted in the report.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/engine/driver.hpp"
#include "drivepop/population/model.hpp"

namespace drivepop::population {

enum class SampleMethod { kMonteCarlo, kLatinHypercube, kSobol };
std::string_view sample_method_name(SampleMethod m);  // "mc", "lhs", "sobol"
SampleMethod sample_method_from_name(std::string_view name);

inline constexpr std::uint64_t kLhsKey = std::uint64_t{1} << 40;
inline constexpr std::uint64_t kSobolKey = std::uint64_t{2} << 40;

struct SampleOptions {
  std::size_t n = 1000;  // drivers (per population when populations > 0)
  std::uint64_t seed = 1;
  SampleMethod method = SampleMethod::kMonteCarlo;
  // 0: drivers from the fitted model. P > 0: a population of populations, P x n drivers
  // (population-major); population p's model is refitted to a bootstrap resample of the
  // subjects, so the drivers carry the parameter uncertainty.
  std::size_t populations = 0;
  std::uint32_t max_attempts = 100;  // total draws per driver, >= 1
  // Optional acceptance filter (e.g. linear stability on a reference vehicle). Called from
  // several threads at once: it must be thread-safe. Empty = accept every valid driver.
  std::function<bool(const engine::Driver&)> acceptable;
  std::size_t threads = 0;  // 0 = oneTBB's default; results do not depend on it
};

// Throws std::invalid_argument "Invalid sample option: <name> = <value> violates <rule>".
void validate(const SampleOptions& o);

struct SampleReport {
  std::size_t drivers = 0;
  std::size_t invalid_draws = 0;                // draws refused by engine::validate()
  std::size_t rejected_draws = 0;               // valid draws refused by the predicate
  std::size_t redrawn_drivers = 0;              // drivers needing more than one attempt
  std::size_t unresolved = 0;                   // drivers without an accepted attempt
  std::vector<std::size_t> unresolved_indices;  // up to 100 of them
  std::vector<std::string> population_sources;  // P > 0: which resample each population used
};

struct SampleResult {
  std::vector<engine::Driver> drivers;
  std::vector<std::uint32_t> attempts;  // draws used per driver (1 = first draw accepted)
  std::vector<std::uint8_t> resolved;   // 1 = accepted, 0 = flagged (kept its last draw)
  SampleReport report;
};

SampleResult sample_population(const PopulationModel& model, const SampleOptions& options);

// The drivers alone; throws std::runtime_error if any driver is unresolved.
std::vector<engine::Driver> sample_drivers(const PopulationModel& model,
                                           const SampleOptions& options);

// Maps one vector of 6 independent uniforms (kFreeParameters order) through the copula and the
// marginals. `cholesky` is the lower Cholesky factor of the copula correlation.
engine::Driver driver_from_uniforms(const PopulationModel& model, const Eigen::MatrixXd& cholesky,
                                    const double* u);

// Replays attempt 0 of plain-MC driver i alone (population 0).
engine::Driver replay_mc_driver(const PopulationModel& model, std::uint64_t seed, std::size_t i);

}  // namespace drivepop::population
