#include "drivepop/analysis/sweep/writer.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string_view>

#include "drivepop/analysis/io/labelled_array.hpp"
#include "drivepop/analysis/sweep/summary.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

namespace drivepop::analysis {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kCountRowsPerRead = 1 << 14;  // block_counts rows per read
constexpr std::size_t kSdlpCellsPerRead = 1 << 16;  // /runs cells per read of a pass

void write_adaptation_group(h5::Group& root, study::AdaptationRule rule,
                            const std::vector<double>& characteristic, std::size_t V,
                            std::size_t N) {
  h5::Group ag = root.create_group("adaptation");
  ag.set_attribute("rule", to_string(rule));
  ag.set_attribute("description",
                   "k_y and k_psi of driver n on variant v are the sampled gains times "
                   "gain_factor[v, n], chosen to keep reference_characteristic[n] of the "
                   "reference (un-swept) vehicle; adapted = 0: the rule could not be met and "
                   "the sampled gains were used (docs/sweeps.md)");
  ag.write("reference_characteristic", std::span<const double>(characteristic), {}, "rad/s")
      .set_attribute("description", rule == study::AdaptationRule::kCrossover
                                        ? "gain crossover frequency of the driver's loop"
                                        : "natural frequency of the least damped mode");
  // Written block by block during the sweep: fixed storage, like /runs.
  (void)ag.create_fixed_dataset<double>("gain_factor", {V, N}, "1");
  (void)ag.create_fixed_dataset<std::uint8_t>("adapted", {V, N}, {}, std::uint8_t{0});
}

void write_variants_attributes(h5::Group& root, const Config& cfg, study::AdaptationRule rule) {
  root.set_attribute("adaptation", to_string(rule));
  root.set_attribute("sweep_combine", to_string(cfg.sweep_combine));
  h5::Group vg = root.open_group("variants");
  vg.set_attribute("adaptation", to_string(rule));
  vg.set_attribute("combine", to_string(cfg.sweep_combine));
  std::string axes;
  for (const auto& a : cfg.sweep_axes) axes += (axes.empty() ? "" : ",") + std::string(a.key());
  vg.set_attribute("axes", axes);
  vg.set_attribute("description",
                   "one dataset per sweep axis (the configuration key), value per variant; "
                   "variant v is the RunKey variant index of its runs");
}

void write_summary_counts(h5::Group& root, const std::vector<VariantSummary>& sums,
                          const std::vector<VariantCounts>& counts) {
  std::vector<std::int64_t> runs_n, stable_n, diverged_n, sdlp_n, lane_n, unadapted_n;
  for (std::size_t v = 0; v < sums.size(); ++v) {
    runs_n.push_back(static_cast<std::int64_t>(sums[v].runs));
    stable_n.push_back(static_cast<std::int64_t>(sums[v].stable));
    diverged_n.push_back(static_cast<std::int64_t>(sums[v].diverged));
    sdlp_n.push_back(static_cast<std::int64_t>(sums[v].sdlp_runs));
    lane_n.push_back(static_cast<std::int64_t>(sums[v].lane_exceed));
    unadapted_n.push_back(static_cast<std::int64_t>(counts[v].unadapted));
  }
  h5::Group sg = root.open_group("summary");
  sg.set_attribute("ci_level", kConfidenceLevel);
  sg.set_attribute("ci_method",
                   "fractions: Wilson score interval; sdlp_p50/p95: distribution-free "
                   "order-statistic interval (binomial ranks); see docs/sweeps.md");
  sg.set_attribute("sdlp_censoring",
                   "a variant with sdlp_runs = 0 (every run diverged) has sdlp_p50, sdlp_p95 "
                   "and their bounds set to simulation.divergence_bound_ft");
  sg.write("runs", std::span<const std::int64_t>(runs_n))
      .set_attribute("description", "runs of the variant (drivers x replicates)");
  sg.write("stable_count", std::span<const std::int64_t>(stable_n))
      .set_attribute("description", "drivers whose linear loop is stable (lin_max_real < 0)");
  sg.write("diverged_count", std::span<const std::int64_t>(diverged_n))
      .set_attribute("description", "runs that diverged");
  sg.write("sdlp_runs", std::span<const std::int64_t>(sdlp_n))
      .set_attribute("description", "non-diverged runs the SDLP percentiles are over");
  sg.write("lane_exceed_count", std::span<const std::int64_t>(lane_n))
      .set_attribute("description", "runs that left the lane (or diverged)");
  sg.write("unadapted_count", std::span<const std::int64_t>(unadapted_n))
      .set_attribute("description",
                     "drivers the adaptation rule could not adapt (kept as "
                     "sampled); 0 with adaptation = fixed");
}

// The per-variant counts: the sum of every block's row of /checkpoint/block_counts.
std::vector<VariantCounts> reduce_counts(const Checkpoint& cp, const SweepPlan& plan) {
  std::vector<VariantCounts> out(plan.variants);
  const std::size_t F = cp.fields();
  for (std::size_t b0 = 0; b0 < plan.blocks(); b0 += kCountRowsPerRead) {
    const std::size_t b1 = std::min(plan.blocks(), b0 + kCountRowsPerRead);
    const std::vector<std::int64_t> rows = cp.read_counts(b0, b1);
    for (std::size_t b = b0; b < b1; ++b)
      out[plan.block(b).variant] +=
          VariantCounts::from_array(std::span<const std::int64_t>(rows).subspan((b - b0) * F, F));
  }
  return out;
}

// The values of /runs/<name> of variant v over the runs that enter the SDLP percentiles (not
// diverged, finite SDLP) and, for another measure than sdlp, are not NaN, read in slabs.
constexpr const char* kSdlpName = "sdlp";
SdlpSource measure_from_file(const h5::Group& runs, const SweepPlan& plan, std::size_t v,
                             const char* name) {
  return [&runs, &plan, v, name](const std::function<void(std::span<const double>)>& sink) {
    const h5::Dataset sdlp = runs.open_dataset("sdlp"), div = runs.open_dataset("diverged"),
                      value = runs.open_dataset(name);
    const std::size_t R = plan.replicates, step = std::max<std::size_t>(1, kSdlpCellsPerRead / R);
    std::vector<double> keep;
    for (std::size_t n0 = 0; n0 < plan.drivers; n0 += step) {
      const std::size_t nd = std::min(plan.drivers - n0, step);
      std::vector<hsize_t> off = {v, n0}, cnt = {1, nd};
      if (sdlp.dims().size() == 3) off.push_back(0), cnt.push_back(R);
      const std::vector<double> s = sdlp.read_slab<double>(off, cnt);
      h5::cancel_point("summarizing the finished sweep");
      const std::vector<std::uint8_t> d = div.read_slab<std::uint8_t>(off, cnt);
      const std::vector<double> x = value.read_slab<double>(off, cnt);
      keep.clear();
      for (std::size_t i = 0; i < s.size(); ++i)
        if (d[i] == 0 && std::isfinite(s[i]) &&
            (std::string_view(name) == kSdlpName || !std::isnan(x[i])))
          keep.push_back(x[i]);
      sink(keep);
    }
  };
}

// from copied to to (replaced) in slices of 16 MiB, a cancel_point() before each.
void copy_cancellable(const std::string& from, const std::string& to) {
  std::ifstream in(from, std::ios::binary);
  std::ofstream out(to, std::ios::binary | std::ios::trunc);
  if (!in || !out) throw std::runtime_error("cannot copy '" + from + "' to '" + to + "'");
  std::vector<char> buf(std::size_t{16} << 20);
  while (in) {
    h5::cancel_point("copying '" + from + "'");
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    out.write(buf.data(), in.gcount());
  }
  out.flush();
  if (!in.eof() || !out) throw std::runtime_error("cannot copy '" + from + "' to '" + to + "'");
}

}  // namespace

std::string creating_path(const std::string& path) {
  return part_path(path) + ".new";
}

std::string finishing_path(const std::string& path) {
  return part_path(path) + ".finish";
}

StartMode check_output(const std::string& path, StartMode mode, bool force) {
  const std::string part = part_path(path);
  const bool was_creating = fs::exists(creating_path(path));  // killed while creating
  if (mode == StartMode::resume) {
    if (fs::exists(part)) return StartMode::resume;
    if (was_creating) return StartMode::fresh;
    if (fs::exists(path))
      throw SweepFileError("nothing to resume: '" + path + "' exists and there is no '" + part +
                           "' of an interrupted sweep");
    throw SweepFileError("nothing to resume: no '" + part + "' of an interrupted sweep");
  }
  if (!force && fs::exists(path))
    throw SweepFileError("'" + path +
                         "' exists: --force replaces it (when the new sweep completes)");
  if (fs::exists(part)) {
    if (!force)
      throw SweepFileError("'" + part +
                           "' holds an interrupted sweep: --resume continues it, --force "
                           "starts again");
    fs::remove(part);
  }
  return StartMode::fresh;
}

void verify_resumable(const std::string& path) {
  const std::string part = part_path(path), force = "; --force starts again";
  std::optional<h5::File> file;
  try {
    file.emplace(h5::File::open(part));
  } catch (const h5::Error& e) {
    std::error_code ec;
    const bool empty = fs::file_size(part, ec) == 0 && !ec;
    throw DamagedPartError("cannot resume: '" + part + "' cannot be opened (damaged" +
                           (empty ? ": it is empty" : " by the interruption?") +
                           "): " + e.operation() + " failed" + force);
  }
  try {
    const h5::Group root = file->root();
    if (root.has_attribute("complete") && root.attribute<std::int64_t>("complete") == 1)
      throw SweepFileError(
          "cannot resume: '" + part +
          "' is a complete results file, not an interrupted sweep (rename it to '" + path +
          "' to keep it)" + force);
    const BlockVerdict v = verify_blocks(*file);
    if (v.status == BlockVerdict::Status::unverifiable)
      throw SweepFileError("cannot resume '" + part + "': " + v.reason + force);
    if (v.status == BlockVerdict::Status::damaged)
      throw DamagedPartError("cannot resume '" + part + "': damaged: " + v.reason + force);
  } catch (const SweepFileError&) {
    throw;
  } catch (const h5::Cancelled&) {  // a stop asked for while verifying: the .part as it was
    throw;
  } catch (const h5::Error& e) {
    throw DamagedPartError("cannot resume '" + part + "': damaged: " + e.brief() + force);
  } catch (const std::exception& e) {
    throw DamagedPartError("cannot resume '" + part + "': damaged: " + e.what() + force);
  }
}

void remove_leftovers(const std::string& path) {
  fs::remove(creating_path(path));   // a kill while creating: nothing computed yet
  fs::remove(finishing_path(path));  // a kill while finishing: the .part is still whole
}

void SweepWriter::create(const std::string& path, const ResultsHeader& header, const Config& cfg,
                         const std::vector<study::Variant>& variants, const SweepContext& ctx,
                         const SweepPlan& plan, const CheckpointIdentity& id) {
  try {
    SweepWriter w(path, header, cfg, variants, ctx, plan, id);
    w.cp_.reset();  // every object closed first: w_.close() then really closes the file
    w.factor_set_.reset();
    w.adapted_set_.reset();
    w.w_.close();
    h5::io_hook_point();
    h5::cancel_point("creating '" + creating_path(path) + "'");  // the last chance: not renamed
    fs::rename(creating_path(path), part_path(path));
  } catch (...) {
    std::error_code ec;
    fs::remove(creating_path(path), ec);
    throw;
  }
}

SweepWriter::SweepWriter(const std::string& path, const ResultsHeader& header, const Config& cfg,
                         const std::vector<study::Variant>& variants, const SweepContext& ctx,
                         const SweepPlan& plan, const CheckpointIdentity& id)
    : w_(path, header, ResultsWriter::Mode::checkpointed, creating_path(path)), plan_(plan) {
  h5::Group root = w_.file().root();
  w_.write_drivers(*ctx.drivers);
  w_.write_variants(variants_table(cfg, variants));
  write_variants_attributes(root, cfg, ctx.rule);
  w_.create_runs(plan.variants, plan.drivers, plan.replicates, plan.block_drivers);
  if (ctx.rule != study::AdaptationRule::kFixed)
    write_adaptation_group(root, ctx.rule, ctx.characteristic, plan.variants, plan.drivers);
  std::vector<std::string> covers = w_.run_dataset_paths();
  if (ctx.rule != study::AdaptationRule::kFixed)
    covers.insert(covers.end(), {"adaptation/gain_factor", "adaptation/adapted"});
  covers.emplace_back("checkpoint/block_counts");
  cp_.emplace(Checkpoint::create(w_.file(), id, VariantCounts::kFields, covers));
  if (ctx.rule != study::AdaptationRule::kFixed) {
    factor_set_ = root.open_dataset("adaptation/gain_factor");
    adapted_set_ = root.open_dataset("adaptation/adapted");
  }
  done_on_open_.assign(plan.blocks(), 0);
}

namespace {
ResultsWriter reopen(const std::string& path, const void* mpi_comm) try {
  return ResultsWriter(path, ResultsWriter::ResumeTag{}, mpi_comm);
} catch (const h5::Error& e) {
  throw DamagedPartError("cannot resume: '" + part_path(path) +
                         "' cannot be opened (damaged by the interruption?): " + e.brief() +
                         "; --force starts again");
}
}  // namespace

SweepWriter::SweepWriter(const std::string& path, const SweepPlan& plan,
                         const CheckpointIdentity& id, const void* mpi_comm)
    : w_(reopen(path, mpi_comm)), plan_(plan) {
  const std::string part = part_path(path);
  try {
    cp_.emplace(Checkpoint::open(w_.file()));
    const std::string diff = identity_difference(cp_->identity(), id);
    if (!diff.empty())
      throw SweepFileError("cannot resume '" + part + "': it is another sweep (" + diff +
                           "); --force starts again");
    h5::Group root = w_.file().root();
    if (root.is_group("adaptation")) {
      factor_set_ = root.open_dataset("adaptation/gain_factor");
      adapted_set_ = root.open_dataset("adaptation/adapted");
    }
    done_on_open_ = cp_->read_done();
  } catch (const SweepFileError&) {
    throw;
  } catch (const std::exception& e) {
    throw SweepFileError("cannot resume '" + part + "': " + e.what() + "; --force starts again");
  }
}

void SweepWriter::write(const BlockResult& b) {
  const BlockSpan& s = b.span;
  BlockHash hash;  // over what is written, in the order of block_fnv1a64's "covers"
  CourseRuns course;
  if (w_.segment_count() > 0) course.segments = b.segments;
  if (w_.has_gates()) course.gates = b.gates;
  w_.write_runs(RunBlock{s.variant, s.driver_begin, s.driver_end, 0, plan_.replicates}, b.runs,
                b.linear, &hash, course);
  if (factor_set_) {
    const std::vector<hsize_t> off = {s.variant, s.driver_begin}, cnt = {1, s.drivers()};
    factor_set_->write_slab(std::span<const double>(b.gain_factor), off, cnt);
    adapted_set_->write_slab(std::span<const std::uint8_t>(b.adapted), off, cnt);
    hash.add(std::span<const double>(b.gain_factor));
    hash.add(std::span<const std::uint8_t>(b.adapted));
  }
  const auto row = b.counts.to_array();
  cp_->write_counts(s.index, row);
  hash.add(std::span<const std::int64_t>(row));
  cp_->write_checksum(s.index, hash.value());
  pending_.push_back(s.index);
}

void SweepWriter::write_nothing() {
  w_.write_no_runs();
  if (factor_set_) {
    factor_set_->write_nothing();
    adapted_set_->write_nothing();
  }
  cp_->write_no_counts();
}

void SweepWriter::checkpoint() {
  w_.file().sync();  // the pending blocks' cells and counts are on disk
  cp_->mark_done(pending_);
  pending_.clear();
}

namespace {

// Reads the finished .part (never writing it): every block done, the merged counts and the
// per-variant summaries.
FinishedSweep summarize_part(const std::string& path, const SweepPlan& plan,
                             const CheckpointIdentity& id,
                             const std::vector<study::Variant>& variants) {
  const std::string part = part_path(path);
  const h5::File file = h5::File::open(part);
  const Checkpoint cp = Checkpoint::open(file);
  const std::string diff = identity_difference(cp.identity(), id);
  if (!diff.empty())
    throw SweepFileError("cannot finish '" + part + "': it is another sweep (" + diff + ")");
  const std::vector<std::uint8_t> done = cp.read_done();
  const auto missing = std::count(done.begin(), done.end(), std::uint8_t{0});
  if (missing > 0 || done.size() != plan.blocks())
    throw std::logic_error("finish_sweep: " + std::to_string(missing) + " blocks are not done");
  FinishedSweep out;
  out.counts = reduce_counts(cp, plan);
  const h5::Group runs = file.root().open_group("runs");
  for (std::size_t v = 0; v < plan.variants; ++v) {
    out.summaries.push_back(summarize_variant(out.counts[v],
                                              measure_from_file(runs, plan, v, kSdlpName),
                                              variants[v].simulation.divergence_bound_ft));
    summarize_field_medians(out.summaries.back(), [&](const FieldMedian& f) {
      return measure_from_file(runs, plan, v, f.name);
    });
  }
  return out;
}

// The (V, G) columns of write_segment_summary: each segment measure's median, then the SDLP's
// 95th percentile, the intervals of its 50th and 95th, and the departure fraction.
void write_segment_columns(h5::Group& sg, const std::vector<std::vector<double>>& cols,
                           std::size_t V, std::size_t G) {
  const std::vector<hsize_t> dims = {V, G};
  const auto put = [&](const std::string& name, const std::vector<double>& c,
                       std::string_view units, const std::string& d) {
    write_array(sg, name, std::span<const double>(c), dims, {std::string(units), d});
  };
  const std::size_t n = engine::kSegmentMeasureFields.size();
  for (std::size_t f = 0; f < n; ++f) {
    const auto& field = engine::kSegmentMeasureFields[f];
    put(std::string(field.name) + "_p50", cols[f], field.units,
        "median over the variant's non-diverged runs of " + std::string(field.name) + " (" +
            std::string(field.description) + ")");
  }
  put("segment_sdlp_p95", cols[n], "ft", "95th percentile of segment_sdlp");
  put("segment_sdlp_p50_ci_low", cols[n + 1], "ft",
      "lower order-statistic bound of segment_sdlp_p50");
  put("segment_sdlp_p50_ci_high", cols[n + 2], "ft",
      "upper order-statistic bound of segment_sdlp_p50");
  put("segment_sdlp_p95_ci_low", cols[n + 3], "ft",
      "lower order-statistic bound of segment_sdlp_p95");
  put("segment_sdlp_p95_ci_high", cols[n + 4], "ft",
      "upper order-statistic bound of segment_sdlp_p95");
  put("segment_lane_departure_prob", cols[n + 5], "1",
      "fraction of the variant's runs with a lane departure starting in the segment (diverged "
      "runs counted)");
}

// One variant's values of /runs/<name> (1, N, R[, G]) as a (cells x G) row-major array.
std::vector<double> variant_values(const h5::Group& runs, const std::string& name, std::size_t v) {
  const h5::Dataset ds = runs.open_dataset(name);
  std::vector<hsize_t> off(ds.dims().size(), 0), cnt = ds.dims();
  off[0] = v;
  cnt[0] = 1;
  return ds.read_slab<double>(off, cnt);
}

// /summary per segment of the course (/runs/segment_*, when present), shape (V, G), over each
// variant's non-diverged runs with a value: the median of every segment measure, the SDLP's
// 95th percentile and the percentiles' order-statistic intervals, the fraction of runs with a
// lane departure starting in the segment (diverged runs counted) with its Wilson interval; and
// with cone lanes the fraction of runs that passed every gate (diverged: not passed), (V).
void write_segment_summary(h5::Group& root, std::size_t V) {
  const h5::Group runs = root.open_group("runs");
  h5::Group sg = root.open_group("summary");
  if (runs.exists(engine::kSegmentMeasureFields[0].name)) {
    const std::vector<std::string> names = runs.read_strings("segment");
    const std::size_t G = names.size();
    write_array(sg, "segment", names,
                {"", "dimension scale segment: the names of /course's segments"})
        .make_scale("segment");
    std::vector<std::vector<double>> cols(engine::kSegmentMeasureFields.size() + 6,
                                          std::vector<double>(V * G));
    for (std::size_t v = 0; v < V; ++v) {
      const std::vector<double> div = [&] {
        const h5::Dataset d = runs.open_dataset("diverged");
        std::vector<hsize_t> off(d.dims().size(), 0), cnt = d.dims();
        off[0] = v, cnt[0] = 1;
        const std::vector<std::uint8_t> u = d.read_slab<std::uint8_t>(off, cnt);
        return std::vector<double>(u.begin(), u.end());
      }();
      const std::size_t cells = div.size();
      for (std::size_t f = 0; f < engine::kSegmentMeasureFields.size(); ++f) {
        const std::string name(engine::kSegmentMeasureFields[f].name);
        const std::vector<double> x = variant_values(runs, name, v);
        for (std::size_t g = 0; g < G; ++g) {
          std::vector<double> keep;
          std::size_t departed = 0;
          for (std::size_t i = 0; i < cells; ++i) {
            const double value = x[i * G + g];
            departed += div[i] != 0 || value > 0;
            if (div[i] == 0 && !std::isnan(value)) keep.push_back(value);
          }
          std::sort(keep.begin(), keep.end());
          const double nan = std::numeric_limits<double>::quiet_NaN();
          cols[f][v * G + g] = keep.empty() ? nan : quantile_sorted(keep, 0.5);
          const std::size_t extra = engine::kSegmentMeasureFields.size();
          if (name == "segment_sdlp") {
            const Bounds b50 =
                keep.empty() ? Bounds{nan, nan} : quantile_interval_sorted(keep, 0.5);
            const Bounds b95 =
                keep.empty() ? Bounds{nan, nan} : quantile_interval_sorted(keep, 0.95);
            cols[extra][v * G + g] = keep.empty() ? nan : quantile_sorted(keep, 0.95);
            cols[extra + 1][v * G + g] = b50.low, cols[extra + 2][v * G + g] = b50.high;
            cols[extra + 3][v * G + g] = b95.low, cols[extra + 4][v * G + g] = b95.high;
          }
          if (name == "segment_lane_departures")
            cols[extra + 5][v * G + g] =
                cells == 0 ? nan : static_cast<double>(departed) / static_cast<double>(cells);
        }
      }
    }
    write_segment_columns(sg, cols, V, G);
  }
  if (runs.exists(engine::kGateMeasureFields[0].name)) {
    std::vector<double> frac(V), lo(V), hi(V);
    for (std::size_t v = 0; v < V; ++v) {
      const std::vector<double> x = variant_values(runs, "all_gates_passed", v);
      std::size_t passed = 0;
      for (double p : x) passed += p == 1.0;
      frac[v] = x.empty() ? 0.0 : static_cast<double>(passed) / static_cast<double>(x.size());
      const Bounds b = x.empty() ? Bounds{} : wilson_interval(passed, x.size());
      lo[v] = b.low, hi[v] = b.high;
    }
    const std::string d =
        "fraction of the variant's runs that passed every gate (no cone hit; a "
        "diverged run did not)";
    write_array(sg, "all_gates_passed_frac", frac, {}, {"1", d});
    write_array(sg, "all_gates_passed_frac_ci_low", lo, {}, {"1", "lower Wilson bound of " + d});
    write_array(sg, "all_gates_passed_frac_ci_high", hi, {}, {"1", "upper Wilson bound of " + d});
  }
}

}  // namespace

FinishedSweep finish_sweep(const std::string& path, const SweepPlan& plan,
                           const CheckpointIdentity& id,
                           const std::vector<study::Variant>& variants,
                           const std::function<void(h5::Group&)>& extra_groups) {
  FinishedSweep out = summarize_part(path, plan, id, variants);
  const std::string copy = finishing_path(path);
  try {
    copy_cancellable(part_path(path), copy);
    h5::io_hook_point();
    ResultsWriter w(path, ResultsWriter::ResumeTag{}, nullptr, copy);
    w.write_summary(to_summary(out.summaries));
    {
      h5::Group root = w.file().root();  // closed before the file is
      write_summary_counts(root, out.summaries, out.counts);
      write_segment_summary(root, plan.variants);
      if (extra_groups) extra_groups(root);
    }
    w.finish();  // complete = 1, closed, renamed to path
  } catch (...) {
    std::error_code ec;
    fs::remove(copy, ec);
    throw;
  }
  h5::io_hook_point();
  fs::remove(part_path(path));
  return out;
}

}  // namespace drivepop::analysis
