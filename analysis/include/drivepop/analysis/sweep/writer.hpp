#pragma once
// Writing a sweep: the file's lifecycle (docs/sweeps.md, "Interruptions and resume"), its
// layout (docs/hdf5_layout.md) and the checkpoints.
//
// * A sweep writes "<out>.part" and renames it to <out> when the summary is written: an
//   interrupted sweep never touches an earlier file under <out>.
// * A complete <out> is not replaced unless force; a "<out>.part" of an interrupted sweep is
//   not discarded unless force (or continued, resume).
// * A block's cells and counts are written, then flushed; only then its block_done flag is
//   set (and becomes durable with the next flush). Resume recomputes every block not marked.
// * The summary is a reduction of the blocks' counts (/checkpoint/block_counts) and exact SDLP
//   order statistics streamed from the written /runs (reduce.hpp), per variant.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/block.hpp"
#include "drivepop/analysis/sweep/plan.hpp"
#include "drivepop/analysis/sweep/summary.hpp"

namespace drivepop::analysis {

// The results file cannot be written as asked (exists, nothing to resume, damaged, another
// sweep); the message is one line naming the file and what to do.
class SweepFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class StartMode { fresh, resume };

// Refuses (SweepFileError) before any work: fresh without force when <path> or <path>.part
// exists; resume when there is no <path>.part. With force, a fresh start removes <path>.part.
void check_output(const std::string& path, StartMode mode, bool force);

class SweepWriter {
 public:
  // A fresh file <path>.part: root attributes, /drivers, /variants, /runs, /adaptation,
  // /checkpoint (identity `id`), flushed.
  SweepWriter(const std::string& path, const ResultsHeader& header, const Config& cfg,
              const std::vector<SweepVariant>& variants, const SweepContext& ctx,
              const SweepPlan& plan, const CheckpointIdentity& id);
  // Reopens <path>.part and checks that it is the same sweep as `id` (SweepFileError naming
  // what differs, or that the file cannot be opened). With mpi_comm (a pointer to an
  // MPI_Comm): opened with parallel HDF5 on every rank, for collective writes.
  SweepWriter(const std::string& path, const SweepPlan& plan, const CheckpointIdentity& id,
              const void* mpi_comm = nullptr);

  // block_done as on disk (0/1 per block of the plan).
  const std::vector<std::uint8_t>& done_on_open() const noexcept { return done_on_open_; }

  void write(const BlockResult& block);
  // A rank's part in a collective write() when it has no block for this round.
  void write_nothing();
  // Flushes; the blocks written before are marked done (on disk with the next flush).
  void checkpoint();
  // Every block must be done (written in this or an earlier session): checkpoint, reduce the
  // counts, stream the SDLP order statistics, write /summary, set complete = 1, rename.
  std::vector<VariantSummary> finish(const std::vector<SweepVariant>& variants);

  // The merged per-variant counts, after finish().
  const std::vector<VariantCounts>& final_counts() const noexcept { return counts_; }
  ResultsWriter& results() noexcept { return w_; }

 private:
  ResultsWriter w_;
  SweepPlan plan_;
  std::optional<Checkpoint> cp_;
  std::optional<h5::Dataset> factor_set_, adapted_set_;
  std::vector<std::size_t> pending_;  // written, not yet marked done
  std::vector<std::uint8_t> done_on_open_;
  std::vector<VariantCounts> counts_;
};

}  // namespace drivepop::analysis
