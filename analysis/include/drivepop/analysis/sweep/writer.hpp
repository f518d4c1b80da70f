#pragma once
// Writing a sweep: the file's lifecycle (docs/guide/sweeps.md, "Interruptions and resume"), its
// layout (docs/guide/results-format.md) and the checkpoints.
//
// * A sweep creates "<out>.part.new" (every group, dataset and attribute it will write during
//   the run, at full size, with fixed storage), closes it and renames it to "<out>.part": a
//   "<out>.part" always has complete metadata, and nothing writes HDF5 metadata to it after
//   that (docs/guide/distributed.md, "Crash consistency"). A kill while creating leaves only the
//   ".part.new", which is never resumed.
// * When every block is done, the summary is computed from "<out>.part" (read only), which is
//   copied to "<out>.part.finish"; /summary, the labels and complete = 1 are written to the
//   copy, which is renamed to <out>; then "<out>.part" is removed. An interrupted sweep never
//   touches an earlier file under <out>.
// * A complete <out> is not replaced unless force; a "<out>.part" of an interrupted sweep is
//   not discarded unless force (or continued, resume).
// * A block's cells and counts are written, then flushed and synced; only then its block_done
//   flag is set (and becomes durable with the next flush). Resume recomputes every block not
//   marked.
// * The summary is a reduction of the blocks' counts (/checkpoint/block_counts) and exact SDLP
//   order statistics streamed from the written /runs (reduce.hpp), per variant.

#include <cstddef>
#include <functional>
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

// The interrupted sweep's file is damaged (cannot be opened, or a finished block does not
// match its checksum): a file's content, not the command line, is at fault.
class DamagedPartError : public SweepFileError {
 public:
  using SweepFileError::SweepFileError;
};

enum class StartMode { fresh, resume };

// The sweep's files besides <path> and part_path(path): the one being created (renamed to the
// .part when complete) and the finishing copy (renamed to <path>).
std::string creating_path(const std::string& path);   // path + ".part.new"
std::string finishing_path(const std::string& path);  // path + ".part.finish"

// Refuses (SweepFileError) before any work: fresh without force when <path> or <path>.part
// exists; resume when there is neither <path>.part nor <path>.part.new. With force, a fresh
// start removes <path>.part. Returns how to start: resume, or fresh (also for a resume of a
// sweep killed while creating its file, which had done nothing yet).
StartMode check_output(const std::string& path, StartMode mode, bool force);
// Before a resume, reading <path>.part without writing it: refuses (SweepFileError) a complete
// results file under the .part name and a file without block checksums (an earlier drivepop),
// and (DamagedPartError) one that cannot be opened or whose finished blocks do not all match
// their checksums (verify_blocks), naming the first bad block. Every message ends in the
// --force advice.
void verify_resumable(const std::string& path);
// Removes what a kill can leave besides the .part: <path>.part.new and <path>.part.finish
// (never results; run_sweep calls it after check_output).
void remove_leftovers(const std::string& path);

class SweepWriter {
 public:
  // A fresh file <path>.part: root attributes, /drivers, /variants, /runs, /adaptation,
  // /checkpoint (identity `id`), written as <path>.part.new, closed and renamed.
  static void create(const std::string& path, const ResultsHeader& header, const Config& cfg,
                     const std::vector<study::Variant>& variants, const SweepContext& ctx,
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
  // Flushes and syncs; the blocks written before are marked done (on disk with the next
  // flush).
  void checkpoint();
  ResultsWriter& results() noexcept { return w_; }

 private:
  SweepWriter(const std::string& path, const ResultsHeader& header, const Config& cfg,
              const std::vector<study::Variant>& variants, const SweepContext& ctx,
              const SweepPlan& plan, const CheckpointIdentity& id);
  ResultsWriter w_;
  SweepPlan plan_;
  std::optional<Checkpoint> cp_;
  std::optional<h5::Dataset> factor_set_, adapted_set_;
  std::vector<std::size_t> pending_;  // written, not yet marked done
  std::vector<std::uint8_t> done_on_open_;
};

struct FinishedSweep {
  std::vector<VariantSummary> summaries;
  std::vector<VariantCounts> counts;  // the merged per-variant counts
};

// Every block of <path>.part must be done (std::logic_error otherwise); it must be the sweep
// `id` (SweepFileError). Reads <path>.part without writing it: reduces the counts and streams
// the SDLP order statistics; copies it to <path>.part.finish, writes /summary, the labels and
// complete = 1 there, renames the copy to <path> and removes <path>.part. `extra_groups`, when
// given, writes further groups into the copy's root before complete = 1 (drivepop sweep:
// /stability); it is never called on <path>.part, and an exception from it leaves <path>.part
// whole (the copy is removed), so a later --resume finishes again.
FinishedSweep finish_sweep(const std::string& path, const SweepPlan& plan,
                           const CheckpointIdentity& id,
                           const std::vector<study::Variant>& variants,
                           const std::function<void(h5::Group&)>& extra_groups = {});

}  // namespace drivepop::analysis
