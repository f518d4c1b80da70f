#include "drivepop/analysis/sweep/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include "drivepop/analysis/distributed/comm.hpp"
#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/analysis/sweep/block.hpp"
#include "drivepop/analysis/sweep/plan.hpp"
#include "drivepop/analysis/sweep/writer.hpp"
#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/support/format.hpp"

namespace drivepop::analysis {
namespace {

// The seconds between checkpoints (set_checkpoint_interval): at most one H5Fflush a second.
std::atomic<double> g_checkpoint_interval_s{1.0};

double flush_interval_s() {
  return g_checkpoint_interval_s.load();
}

void validate_drivers(const std::vector<engine::Driver>& drivers) {
  if (drivers.empty()) throw std::invalid_argument("sweep: no drivers");
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    try {
      engine::validate(drivers[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("sweep: driver " + std::to_string(i) + ": " + e.what());
    }
  }
}

SweepPlan plan_of(const Config& cfg, const std::vector<study::Variant>& variants, std::size_t N,
                  std::size_t block_drivers) {
  std::int64_t max_steps = 1;
  for (const auto& v : variants)
    max_steps = std::max(max_steps, engine::steps_per_run(v.simulation));
  return plan_sweep(variants.size(), N, static_cast<std::size_t>(cfg.replicates), block_drivers,
                    max_steps);
}

// The blocks this rank computes in this session, in index order: those not done it owns.
std::vector<std::size_t> blocks_to_run(const SweepPlan& plan, const std::vector<std::uint8_t>& done,
                                       int rank, int ranks) {
  std::vector<std::size_t> out;
  for (std::size_t b = 0; b < done.size(); ++b)
    if (!done[b] && block_owner(plan, b, ranks) == rank) out.push_back(b);
  return out;
}

std::size_t runs_of(const SweepPlan& plan, const std::vector<std::uint8_t>& done) {
  std::size_t runs = 0;
  for (std::size_t b = 0; b < done.size(); ++b)
    if (done[b]) runs += plan.block(b).drivers() * plan.replicates;
  return runs;
}

// A round of the writer: this rank's block, or none (a rank with fewer blocks still takes
// part in every collective write of a distributed sweep).
struct Round {
  std::optional<BlockSpan> span;
  std::optional<BlockResult> result;
};

// Computes this rank's blocks in parallel and writes them in order from one serial stage (one
// HDF5 call at a time), in `rounds` rounds (every rank the same number), checkpointing at most
// about once a second. A stop (cancelled) is agreed by all ranks at a round, after which
// nothing more is written. Returns the runs this rank wrote.
std::size_t run_blocks(const SweepContext& ctx, const SweepPlan& plan,
                       const std::vector<std::size_t>& mine, std::size_t rounds, SweepWriter& out,
                       const SweepOptions& opt, Comm& comm, std::size_t runs_before,
                       SweepReport& rep) {
  const bool distributed = comm.distributed();
  std::size_t next = 0, written = 0;
  std::atomic<bool> stopping{false};
  auto last_flush = std::chrono::steady_clock::now();
  const std::size_t tokens =
      2 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  auto cancelled = [&] { return opt.cancelled && opt.cancelled(); };
  // Items are slots of a ring of `tokens` rounds: items enter and leave the pipeline in order
  // (both serial stages are in order) and at most `tokens` are in flight, so a slot is free again
  // when it comes round. Raw pointers pass between stages as they are, so each stage's bracket
  // (engine/parallel.hpp: the hand-offs ThreadSanitizer cannot see inside libtbb) covers every
  // access to its item; the serial stages also bracket their own state.
  std::vector<Round> ring(tokens);
  auto start = [&](tbb::flow_control& fc) -> Round* {
    const engine::HandOff stage(&next);
    // Serial: stop starting blocks at once; distributed: only once all ranks agreed.
    if (next >= rounds || stopping.load() || (!distributed && cancelled())) {
      fc.stop();
      return nullptr;
    }
    Round* r = &ring[next % tokens];
    const engine::HandOff item(r);
    *r = Round{};
    if (next < mine.size()) r->span = plan.block(mine[next]);
    ++next;
    return r;
  };
  auto compute = [&](Round* r) {
    const engine::HandOff item(r);
    if (r->span && !stopping.load()) r->result.emplace(run_block(ctx, *r->span, plan.replicates));
    return r;
  };
  auto write = [&](Round* r) {
    const engine::HandOff stage(&written), item(r);
    std::optional<BlockResult> result = std::move(r->result);
    r->result.reset();            // the slot keeps no results until it comes round
    if (stopping.load()) return;  // agreed stop: later rounds are dropped
    if (result) {
      out.write(*result);
      rep.steps += result->steps;
      rep.unadapted += result->counts.unadapted;
      written += result->runs.size();
    } else {
      out.write_nothing();
    }
    const auto now = std::chrono::steady_clock::now();
    bool flush = std::chrono::duration<double>(now - last_flush).count() >= flush_interval_s();
    if (distributed) {  // every round, all ranks agree on stop and flush
      const bool stop = comm.any(cancelled());
      flush = comm.any(flush);
      if (stop) {
        out.checkpoint();
        stopping.store(true);
        return;
      }
    }
    if (flush) {
      out.checkpoint();
      last_flush = now;
    }
    if (opt.progress)
      opt.progress(std::min(plan.runs(), runs_before + written * comm.size()), plan.runs());
  };
  const engine::ForkJoinEdges edges;
  edges.fork();
  tbb::parallel_pipeline(
      tokens, tbb::make_filter<void, Round*>(tbb::filter_mode::serial_in_order,
                                             engine::pipeline_stage(edges, start)) &
                  tbb::make_filter<Round*, Round*>(tbb::filter_mode::parallel,
                                                   engine::pipeline_stage(edges, compute)) &
                  tbb::make_filter<Round*, void>(tbb::filter_mode::serial_in_order,
                                                 engine::pipeline_stage(edges, write)));
  edges.join();
  return written;
}

std::size_t runs_of_blocks(const SweepPlan& plan, const std::vector<std::size_t>& blocks) {
  std::size_t runs = 0;
  for (std::size_t b : blocks) runs += plan.block(b).drivers() * plan.replicates;
  return runs;
}

// Rank 0 prepares the file (checks the output, creates <path>.part or checks the resumed
// one's identity) and learns which blocks are done; every rank gets the outcome.
struct Prepared {
  SweepPlan plan;
  CheckpointIdentity id;
  std::vector<std::uint8_t> done;
};

Prepared prepare(const Config& cfg, const std::vector<engine::Driver>& drivers,
                 const std::string& path, const SweepOptions& opt, const SweepReport& rep,
                 const SweepContext& ctx, Comm& comm) {
  Prepared p;
  p.plan = plan_of(cfg, rep.variant_list, drivers.size(), opt.block_drivers);
  p.id = {cfg.seed,        std::string(software_version()),
          to_toml(cfg),    drivers_hash(drivers),
          p.plan.blocks(), p.plan.block_drivers};
  if (cfg.simulation.precision == engine::Precision::kFloat)
    p.id.float_stream = engine::kFloatStreamVersion;
  StartMode mode = opt.resume ? StartMode::resume : StartMode::fresh;
  std::string error;
  bool damaged = false;
  std::uint64_t block_drivers = p.plan.block_drivers;
  if (comm.rank() == 0) {
    const h5::CancelScope stop(opt.interrupted);  // while creating or verifying
    try {
      mode = check_output(path, mode, opt.force);
      remove_leftovers(path);
      if (mode == StartMode::resume) {  // the file's block size (results do not depend on it)
        verify_resumable(path);
        std::uint64_t stored = 0;
        try {
          stored = Checkpoint::open(h5::File::open(part_path(path))).identity().block_drivers;
        } catch (const std::exception&) {  // the resume below says what is wrong
        }
        if (opt.block_drivers == 0 && stored > 0) {
          p.plan = plan_of(cfg, rep.variant_list, drivers.size(), stored);
          p.id.blocks = p.plan.blocks();
          p.id.block_drivers = p.plan.block_drivers;
        }
        p.done = SweepWriter(path, p.plan, p.id).done_on_open();
        if (opt.started) opt.started();
      } else {
        if (opt.started) opt.started();
        SweepWriter::create(path, study::results_header(cfg, rep.variant_list, opt.command), cfg,
                            rep.variant_list, ctx, p.plan, p.id);
        p.done.assign(p.plan.blocks(), 0);
      }
      block_drivers = p.plan.block_drivers;
    } catch (const std::exception& e) {
      error = e.what();
      damaged = dynamic_cast<const DamagedPartError*>(&e) != nullptr;
      if (!comm.distributed()) throw;
    }
  }
  if (!comm.distributed()) return p;
  error = comm.broadcast_string(error, 0);
  if (comm.max(damaged ? 1u : 0u) > 0) throw DamagedPartError(error);
  if (!error.empty()) throw SweepFileError(error);
  std::vector<unsigned char> bytes(p.done.begin(), p.done.end());
  comm.broadcast(bytes, 0);
  block_drivers = comm.max(comm.rank() == 0 ? block_drivers : 0);
  p.plan = plan_of(cfg, rep.variant_list, drivers.size(), block_drivers);
  p.id.blocks = p.plan.blocks();
  p.id.block_drivers = p.plan.block_drivers;
  p.done.assign(bytes.begin(), bytes.end());
  return p;
}

// The sweep of cfg's variants (already expanded and checked) over drivers.
SweepReport run_variants(const Config& cfg, std::vector<study::Variant> variants,
                         const std::vector<engine::Driver>& drivers, const std::string& path,
                         const SweepOptions& opt) {
  SweepReport rep;
  rep.variant_list = std::move(variants);
  rep.sweep_axes = cfg.sweep_axes;
  rep.sweep_combine = cfg.sweep_combine;
  validate_drivers(drivers);
  Comm& comm = opt.comm ? *opt.comm : serial_comm();
  rep.rank = comm.rank();
  rep.ranks = comm.size();
  const SweepContext ctx = make_context(cfg, rep.variant_list, drivers, opt.kernel);
  const Prepared p = prepare(cfg, drivers, path, opt, rep, ctx, comm);
  const SweepPlan& plan = p.plan;
  rep.variants = plan.variants, rep.drivers = plan.drivers, rep.replicates = plan.replicates;
  rep.runs_total = plan.runs();
  rep.block_drivers = plan.block_drivers;
  rep.blocks = plan.blocks();

  // Every rank opens the file (serial: reopens the one rank 0 prepared) and writes its blocks.
  std::optional<SweepWriter> out;
  out.emplace(path, plan, p.id, comm.distributed() ? comm.native() : nullptr);
  h5::set_collective_writes(comm.distributed());
  const std::vector<std::size_t> mine = blocks_to_run(plan, p.done, comm.rank(), comm.size());
  const std::size_t rounds = comm.max(mine.size());
  const std::size_t runs_before = runs_of(plan, p.done);
  rep.runs_resumed = runs_before;
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t written = 0;
  try {
    written = run_blocks(ctx, plan, mine, rounds, *out, opt, comm, runs_before, rep);
    out->checkpoint();
    out->checkpoint();  // the last blocks' done flags reach the disk too
  } catch (...) {
    h5::set_collective_writes(false);
    throw;
  }
  out.reset();  // collective close
  h5::set_collective_writes(false);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const bool all_written = !comm.any(written < runs_of_blocks(plan, mine));
  rep.steps = comm.sum(rep.steps);  // every rank's steps of this session
  rep.runs_done = runs_before + (all_written ? plan.runs() - runs_before : written);
  if (!all_written) return rep;  // cancelled: <path>.part keeps complete = 0
  // The reduction streams /runs: one process, the serial driver, on rank 0; the other ranks wait
  // in the collective that says whether it finished. A stop on rank 0 (mpirun and srun pass
  // SIGTERM to every rank) is honoured there as in a serial sweep, every rank then reports the
  // interruption.
  bool finished = false;
  if (comm.rank() == 0) {
    std::optional<FinishedSweep> fin_or;
    try {
      const h5::CancelScope stop(opt.interrupted);
      fin_or.emplace(finish_sweep(path, plan, p.id, rep.variant_list, opt.finish_groups));
    } catch (const h5::Cancelled&) {
      // <path>.part kept whole, every block done: --resume finishes it
    }
    if (fin_or) {
      rep.summaries = std::move(fin_or->summaries);
      rep.unadapted = 0;
      for (const auto& c : fin_or->counts) rep.unadapted += c.unadapted;
      finished = true;
    }
  }
  rep.complete = comm.any(finished);
  return rep;
}

}  // namespace

void set_checkpoint_interval(double seconds) noexcept {
  g_checkpoint_interval_s.store(seconds);
}

SweepReport run_sweep(const Config& cfg, const std::vector<engine::Driver>& drivers,
                      const std::string& path, const SweepOptions& opt) {
  return run_variants(cfg, study::expand_variants(cfg), drivers, path, opt);
}

SweepReport run_sweep(const study::Study& s, const std::string& path, const SweepOptions& opt) {
  return run_variants(s.config, s.variants, s.drivers, path, opt);
}

std::string format_stability_map(const SweepReport& rep) {
  std::ostringstream os;
  char buf[256];
  int width = 7;  // the label column fits the longest label
  for (const auto& v : rep.variant_list)
    width = std::max(width, static_cast<int>(std::min<std::size_t>(v.label.size(), 160)));
  std::snprintf(buf, sizeof buf, "%-4s %-*s %-22s %-9s %-9s %-9s %s\n", "#", width, "variant",
                "stable % [95% CI]", "diverged", "SDLP p50", "SDLP p95", "lane exceed");
  os << buf;
  for (std::size_t v = 0; v < rep.summaries.size(); ++v) {
    const VariantSummary& s = rep.summaries[v];
    char stable[64];
    std::snprintf(stable, sizeof stable, "%5.1f [%5.1f, %5.1f]", 100 * s.stable_fraction,
                  100 * s.stable_ci.low, 100 * s.stable_ci.high);
    std::snprintf(buf, sizeof buf, "%-4zu %-*s %-22s %7.1f%%  %6.3f ft %6.3f ft %6.1f%%%s\n", v,
                  width, rep.variant_list[v].label.c_str(), stable, 100 * s.diverged_fraction,
                  s.sdlp_p50, s.sdlp_p95, 100 * s.lane_exceed_prob,
                  s.sdlp_runs == 0 ? "  (all diverged: SDLP censored)" : "");
    os << buf;
  }
  if (rep.sweep_axes.size() == 2 && rep.sweep_combine == SweepCombine::kFactorial &&
      !rep.summaries.empty()) {
    const auto& a = rep.sweep_axes[0];
    const auto& b = rep.sweep_axes[1];
    os << "\nStable fraction (%) of the drivers; rows " << a.key() << ", columns " << b.key()
       << "\n";
    int rows = 12;  // the row labels' width: a number's, or the longest course name
    for (std::size_t i = 0; i < a.size(); ++i)
      rows = std::max(rows, static_cast<int>(a.text(i).size()));
    std::snprintf(buf, sizeof buf, "%*s", rows, "");
    os << buf;
    for (std::size_t j = 0; j < b.size(); ++j) {
      std::snprintf(buf, sizeof buf, " %9s", b.text(j).c_str());
      os << buf;
    }
    os << "\n";
    for (std::size_t i = 0; i < a.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%*s", rows, a.text(i).c_str());
      os << buf;
      for (std::size_t j = 0; j < b.size(); ++j) {
        std::snprintf(buf, sizeof buf, " %9.1f",
                      100 * rep.summaries[i * b.size() + j].stable_fraction);
        os << buf;
      }
      os << "\n";
    }
  }
  return os.str();
}

}  // namespace drivepop::analysis
