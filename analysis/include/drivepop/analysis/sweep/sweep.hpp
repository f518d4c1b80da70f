#pragma once
// The sweep runner (`drivepop sweep`, docs/guide/sweeps.md): drivers x vehicle (or condition)
// variants x replicates, in parallel with oneTBB over blocks of runs, written block by block to
// a checkpointed results file (OUT.part, renamed when complete; docs/guide/results-format.md),
// summarised per variant at the end; on one process or on MPI ranks (docs/guide/distributed.md).
//
// Reproducibility: run (v, n, r) is engine::simulate_run(ClosedLoop(variant v's vehicle, driver
// n adapted to it, variant v's environment and options), RunKey{seed, v, n, r}): the same bits
// as `drivepop simulate` of that driver on that variant with variant index v, whatever the
// thread count, block size or resume. The summary is a reduction of integer per-block partials
// and exact order statistics (reduce.hpp): the same bits whatever the order of the blocks.
//
// Parts: planning the blocks (plan.hpp), running one (block.hpp), reducing (reduce.hpp),
// writing and checkpointing (writer.hpp). Blocks are computed in parallel and written in
// order by a serial stage of a tbb::parallel_pipeline: one HDF5 call at a time, outside the
// compute stage.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/distributed/comm.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/adaptation.hpp"
#include "drivepop/analysis/sweep/summary.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/sampler.hpp"

namespace drivepop::analysis {

// One variant: the axis values (in axis order), its label and the full configuration.
struct SweepVariant {
  std::vector<double> values;
  std::string label;  // e.g. "speed_ft_per_s=80.67 gain_scale=0.001"
  Config config;
};

// Checks a sweep's configuration: validate(base) (which covers sweep.combine and the zipped
// axes' lengths), then that population.adaptation names a rule, every axis key
// is a numeric key that acts in this configuration (a vehicle key of the configured model),
// no key is swept twice, axis values are finite. Throws std::invalid_argument naming the key.
void validate_sweep(const Config& base);

// The variants: the full factorial of the axes (last axis fastest) or, with sweep.combine =
// "zip", the i-th value of every axis. No axis: one variant, the base configuration (label
// "base"). Every variant's configuration is validated; the error names the variant's values:
// "sweep variant 3 (vehicle.speed_ft_per_s = -1): vehicle.speed_ft_per_s = -1 violates ...".
std::vector<SweepVariant> expand_variants(const Config& base);

// /variants: one parameter per axis (its units from the key registry) and the labels.
Variants variants_table(const Config& base, const std::vector<SweepVariant>& variants);

// The drivers of a study: population.source = "fit" fits the population model to the ten
// subjects of Table 4 (no bootstrap) and samples population.n drivers with population.method
// and the configuration's seed; "file" reads the driver CSV population.file (every row;
// population.n is ignored), a relative name being taken relative to base_dir when given.
std::vector<engine::Driver> study_drivers(const Config& cfg, const std::string& base_dir = "");
// The two halves of study_drivers' "fit" source, for analyses that need them apart: the model
// fitted to Table 4's subjects (the configuration's seed, no bootstrap), and the sampling
// options (population.n, population.method, the seed).
population::PopulationModel study_population_model(const Config& cfg);
population::SampleOptions study_sample_options(const Config& cfg);

// The built-in default study of `drivepop sweep` without a configuration (docs/guide/sweeps.md):
// seed 1, 1000 drivers fitted and sampled (mc), the thesis vehicle (carson) at the default
// options, speed_ft_per_s x gain_scale = {0.5, 0.75, 1, 1.25, 1.5} x 80.67 ft/s by
// {0.5, 1, 1.5, 2, 2.5} x the default gain_scale, factorial: 25 variants.
Config default_study_config();

struct SweepOptions {
  std::string command;            // the results file's `command` attribute
  std::size_t block_drivers = 0;  // drivers per block; 0: about 4e6 steps per block
  // Polled before each block is started: true stops the sweep cleanly (blocks in flight are
  // finished and written, the file keeps complete = 0, no summary is written).
  std::function<bool()> cancelled;
  // Called from the serial writer stage after each block: runs done, runs total.
  std::function<void(std::size_t, std::size_t)> progress;
  // The run kernel (the seam of the batched kernel); nullptr: engine::default_kernel().
  const engine::Kernel* kernel = nullptr;
  // Continue the interrupted sweep of "<path>.part" (same configuration, seed, drivers and
  // software version, else refused naming what differs): only blocks not done are computed.
  bool resume = false;
  // Replace a complete <path> (when this sweep completes) or discard "<path>.part".
  bool force = false;
  // The ranks sharing the sweep (docs/guide/distributed.md); nullptr: this process alone. Every
  // rank calls run_sweep with the same arguments; blocks go to ranks by block_owner().
  Comm* comm = nullptr;
  // Further groups of the finished file, written on rank 0 into the finishing copy (never into
  // OUT.part, whose metadata do not change mid-run: docs/guide/distributed.md) just before it is
  // marked complete: `drivepop sweep` writes /stability there (app/cmd_sweep.cpp). It must be
  // a pure function of the configuration and the drivers, so that a resumed sweep writes the
  // same bits as an uninterrupted one.
  std::function<void(h5::Group& root)> finish_groups;
};

struct SweepReport {
  bool complete = false;
  int rank = 0, ranks = 1;  // summaries are filled on rank 0 only
  std::size_t variants = 0, drivers = 0, replicates = 1;
  std::size_t runs_total = 0, runs_done = 0;
  std::size_t runs_resumed = 0;  // runs already done in the file when this session started
  std::size_t blocks = 0, block_drivers = 0;
  std::size_t unadapted = 0;  // (variant, driver) pairs the rule could not adapt
  double seconds = 0.0;       // wall time of the runs
  std::uint64_t steps = 0;    // steps taken in this session, all ranks (a diverged run stops at
                              // its divergence)
  std::vector<SweepVariant> variant_list;
  std::vector<VariantSummary> summaries;  // per variant, only when complete
};

// Runs the sweep of cfg over drivers into `path` (docs/guide/results-format.md and
// docs/guide/sweeps.md): written as "<path>.part" with checkpoints, renamed to `path` when complete
// (writer.hpp). Throws on bad configuration (before the file is created), SweepFileError when the
// output cannot be written as asked (exists, nothing to resume, another sweep), and on I/O errors.
SweepReport run_sweep(const Config& cfg, const std::vector<engine::Driver>& drivers,
                      const std::string& path, const SweepOptions& options = {});

// The stability map as text: a per-variant table and, for a two-axis factorial sweep, a grid
// of the stable fraction (rows: first axis, columns: second axis).
std::string format_stability_map(const SweepReport& report);

}  // namespace drivepop::analysis
