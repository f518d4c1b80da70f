#pragma once
// A global sensitivity study of the driver population and the vehicle (`drivepop sensitivity`,
// docs/science/sensitivity.md): the configuration's [sensitivity] section says which outputs, which
// driver parameters (from the fitted population model: hurdle marginals joined by a Gaussian
// copula) and which vehicle or gust keys (uniform on their ranges, independent of the drivers).
//
// One evaluation at a point of the inputs (drawn in copula, normal-score, space): the driver
// inputs through the fitted marginals (the driver parameters not chosen held at their
// marginal medians), the vehicle inputs through their uniform ranges; then `replicates` closed
// -loop runs through the kernel (one engine::RunBatch per chunk, each run on its point's
// vehicle and gust: RunBatch::plants), their mean being the run outputs, and the linear
// stability analysis for the stability outputs. The replicates' sample variance divided by
// their number is the evaluation's Monte Carlo noise: its mean over the variance points is the
// cost of the empty set (indices.hpp), so the noise is not attributed to any input.
//
// Estimators (indices.hpp): Shapley effects of every input (Song, Nelson & Staum), and, when
// there are vehicle inputs, first-order and total Sobol indices of the vehicle inputs and of the
// drivers as one group (they are independent of each other: Saltelli/Jansen) as the
// cross-check: for an input independent of the others, Var(E[y | x_i]) <= Shapley effect <=
// E[Var(y | x_-i)]. Batches until every 95 % interval of a normalised index is narrower than
// target_width or the next batch would exceed max_runs.
//
// Reproducibility: run r of the evaluation at point x has the key RunKey{seed, kVariant,
// hash(x's bits), r}: a pure function of the point, so results are the same bits whatever
// the thread count or batch chunking.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/sensitivity/indices.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/model.hpp"

namespace drivepop::analysis::sensitivity {

// RunKey.variant of every sensitivity run (no sweep variant reaches it).
inline constexpr std::uint64_t kVariant = std::uint64_t{1} << 48;

struct StudyInput {
  std::string name;  // "k_y" or a configuration key "vehicle.speed_ft_per_s"
  std::string units;
  bool driver = false;  // drawn from the population model (else uniform on [low, high])
  // Vehicle inputs: the range. Driver inputs: the marginal's 0.5 % and 99.5 % quantiles (for
  // the reader; the input is not truncated).
  double low = 0.0, high = 0.0;
};

struct OutputIndices {
  std::string name, units;
  ShapleyResult shapley;
  std::optional<SobolResult> sobol;  // with vehicle inputs only
  double noise_variance = 0.0;       // Monte Carlo noise of one evaluation (0: deterministic)
  bool constant = false;             // zero variance: no indices (normalised ones left 0)
};

struct StudyResult {
  std::vector<StudyInput> inputs;         // Shapley inputs: drivers, then vehicle inputs
  std::vector<std::string> sobol_inputs;  // vehicle inputs, then "drivers" (the group)
  std::vector<OutputIndices> outputs;
  std::size_t batches = 0;
  std::size_t runs = 0;  // closed-loop runs (or stability evaluations without run outputs)
  std::size_t shapley_evaluations = 0, sobol_evaluations = 0;
  std::size_t permutations = 0, variance_points = 0, sobol_rows = 0;
  std::size_t replicates = 1;
  bool converged = false;   // every interval narrower than target_width
  std::string stop_reason;  // "converged: ..." or "max_runs: ..."
  double widest = 0.0;      // the widest interval of a normalised index
  std::string widest_what;  // which ("shapley sdlp k_y")
};

struct StudyProgress {
  std::size_t batch = 0, runs = 0, max_runs = 0;
  double widest = 0.0, target = 0.0;
  std::string widest_what;
};

struct StudyOptions {
  std::function<void(const StudyProgress&)> progress;  // after each batch
  const engine::Kernel* kernel = nullptr;              // nullptr: engine::default_kernel()
};

// Refuses (std::invalid_argument naming the key) what the study cannot do: population.source
// other than "fit", population.adaptation other than "fixed", sweep axes, fewer than two
// inputs, replicates < 2 with a run output, a max_runs smaller than one batch.
void validate_study(const Config& cfg);

// The sensitivity study of `config`, resolved as study::resolve_study resolves a sweep's, with
// validate_study after the configuration's checks and before the sweep's (so a study with
// sweep axes or another adaptation rule is refused as a sensitivity study first); one variant
// (the base), no drivers (run_study samples its own from the population model), no time-step
// check. `options` gives the command's hooks (output paths, warnings); its study_checks,
// drivers and time_step are set here.
study::Study resolve_study(Config config, std::string base_dir, study::ResolveOptions options = {});

StudyResult run_study(const Config& cfg, const population::PopulationModel& model,
                      const StudyOptions& options = {});

// Runs and evaluations of one batch (Shapley + Sobol) for cfg.
std::size_t runs_per_batch(const Config& cfg);

// /inputs, /outputs, /shapley, /sobol (with vehicle inputs) and the root attributes of a
// "drivepop.sensitivity" file (docs/guide/results-format.md), written as "<path>.part" and renamed
// when complete.
inline constexpr std::string_view kSensitivityFormat = "drivepop.sensitivity";
inline constexpr std::int64_t kSensitivityFormatVersion = 1;
void write_study(const std::string& path, const Config& cfg, const StudyResult& result,
                 const std::string& command);

}  // namespace drivepop::analysis::sensitivity
