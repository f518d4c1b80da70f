#include "drivepop/analysis/io/results.hpp"

#include <array>
#include <ctime>
#include <filesystem>
#include <system_error>

#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/engine/stepper.hpp"
#include "labels.hpp"

#ifndef DRIVEPOP_VERSION
#define DRIVEPOP_VERSION "unknown"
#endif

namespace drivepop::analysis {

namespace {

using engine::RunMeasures;

// The double-valued per-run measures of /runs, in file order.
struct RunField {
  std::string_view name;
  std::string_view units;
  double RunMeasures::*member;
  std::string_view description;
  std::string_view filter = {};  // reversal rates: their pre-filter and gap (attributes)
  std::string_view gap = {};
};

constexpr std::string_view kGap =
    "reversals of more than [measures] reversal_gap_deg (default 0.5 deg; the value is in the "
    "root attribute config, or in /variants if swept)";

constexpr std::array<RunField, 19> kRunFields = {{
    {"ms_steer", "deg^2", &RunMeasures::ms_steer, "mean square of total steering delta"},
    {"ms_steer_lp", "deg^2", &RunMeasures::ms_steer_lp, "mean square of 1/(1+s) * delta"},
    {"ms_steer_hp", "deg^2", &RunMeasures::ms_steer_hp, "mean square of delta - lowpass"},
    {"ms_delta_l", "deg^2", &RunMeasures::ms_delta_l, "mean square of the correction delta_L"},
    {"ms_delta_h", "deg^2", &RunMeasures::ms_delta_h, "mean square of make-work delta_H"},
    {"ms_lat", "ft^2", &RunMeasures::ms_lat, "mean square of lateral position y"},
    {"ms_yaw", "deg^2", &RunMeasures::ms_yaw, "mean square of yaw psi"},
    {"sdlp", "ft", &RunMeasures::sdlp, "standard deviation of lateral position"},
    {"mean_lat", "ft", &RunMeasures::mean_lat, "mean lateral position"},
    {"max_abs_lat", "ft", &RunMeasures::max_abs_lat, "maximum |y| over the window"},
    {"lane_exceed_frac", "1", &RunMeasures::lane_exceed_frac,
     "fraction of window samples with |y| > lane margin"},
    {"srr", "1/min", &RunMeasures::srr,
     "steering reversal rate (SAE J2944, Markkula & Engstrom 2006) of the total steering delta",
     "2nd-order Butterworth low-pass (bilinear, prewarped), applied twice causally, cut-off "
     "[measures] reversal_lowpass_hz (default 0.6 Hz)",
     kGap},
    {"srr_unfiltered", "1/min", &RunMeasures::srr_unfiltered,
     "steering reversal rate of the raw total steering (alternating changes of direction from "
     "the running extreme; format 1 files' srr)",
     "none", kGap},
    {"tlc_p50", "s", &RunMeasures::tlc_p50,
     "median time to line crossing (Godthelp; histogram of 8 bins per octave, bin centre; "
     "inf: >= 128 s or moving away from both edges)"},
    {"tlc_p05", "s", &RunMeasures::tlc_p05,
     "5th percentile of time to line crossing (as tlc_p50; 0: a wheel over an edge)"},
    {"tlc_below_1s_frac", "1", &RunMeasures::tlc_below_1s_frac,
     "fraction of window samples with time to line crossing < 1 s"},
    {"lane_departures", "1", &RunMeasures::lane_departures,
     "lane departures: intervals with |y| > (lane.width_ft - lane.vehicle_width_ft) / 2"},
    {"lane_departure_mean_s", "s", &RunMeasures::lane_departure_mean_s,
     "mean duration of the lane departures (0 if none)"},
    {"diverged_at_s", "s", &RunMeasures::diverged_at_s, "time of divergence (NaN: none)"},
}};

struct LinField {
  std::string_view name;
  std::string_view units;
  double LinearStabilityRow::*member;
  std::string_view description;
};

constexpr std::array<LinField, 3> kLinFields = {{
    {"lin_max_real", "1/s", &LinearStabilityRow::max_real,
     "largest real part of the linear loop's eigenvalues (< 0: stable)"},
    {"lin_damping", "1", &LinearStabilityRow::damping, "damping ratio of the least damped mode"},
    {"lin_freq", "rad/s", &LinearStabilityRow::freq_rad_per_s,
     "natural frequency of the least damped mode"},
}};

// Indices into ResultsWriter::run_sets_: kRunFields, then diverged, samples, kLinFields.
constexpr std::size_t kDivergedSet = kRunFields.size();
constexpr std::size_t kSamplesSet = kDivergedSet + 1;
constexpr std::size_t kLinSet0 = kSamplesSet + 1;

struct SummaryField {
  std::string_view name;
  std::string_view units;
  SummaryColumn Summary::*member;
  std::string_view description;
  bool optional = false;  // may be left empty by a writer (not written then)
};

constexpr std::array<SummaryField, 10> kSummaryFields = {{
    {"stable_fraction", "1", &Summary::stable_fraction,
     "fraction of the drivers whose linear loop is stable (lin_max_real < 0)"},
    {"diverged_fraction", "1", &Summary::diverged_fraction, "fraction of the runs that diverged"},
    {"sdlp_p50", "ft", &Summary::sdlp_p50, "median SDLP over the runs that did not diverge"},
    {"sdlp_p95", "ft", &Summary::sdlp_p95,
     "95th percentile of SDLP over the runs that did not diverge"},
    {"lane_exceed_prob", "1", &Summary::lane_exceed_prob,
     "fraction of the runs that left the lane at least once"},
    {"srr_p50", "1/min", &Summary::srr_p50,
     "median steering reversal rate (filtered, SAE J2944) over the runs that did not diverge",
     true},
    {"tlc_p50", "s", &Summary::tlc_p50,
     "median over the runs that did not diverge of their median time to line crossing", true},
    {"tlc_below_1s_frac_p50", "1", &Summary::tlc_below_1s_frac_p50,
     "median over the runs that did not diverge of their fraction of time with TLC < 1 s", true},
    {"lane_departures_p50", "1", &Summary::lane_departures_p50,
     "median count of lane departures over the runs that did not diverge", true},
    {"lane_departure_mean_s_p50", "s", &Summary::lane_departure_mean_s_p50,
     "median over the runs that did not diverge of their mean lane-departure duration", true},
}};

// The description of each /drivers column, in engine::kDriverColumns order.
constexpr std::array<std::string_view, 7> kDriverDescriptions = {
    "gain on lateral-position error e = y - y_m",
    "gain on yaw angle",
    "lateral-position threshold: the gate switches at |e| >= y0",
    "yaw threshold",
    "time constant of the driver's first-order lag",
    "mean square of make-work steering delta_H",
    "mean square of the reference drift y_m",
};
static_assert(kDriverDescriptions.size() == engine::kDriverColumns.size());

void write_drivers_group(h5::File& file, const std::vector<engine::Driver>& drivers) {
  h5::Group group = file.root().create_group("drivers");
  std::vector<double> column(drivers.size());
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    for (std::size_t i = 0; i < drivers.size(); ++i)
      column[i] = engine::driver_field(drivers[i], c);
    group
        .write(engine::kDriverColumns[c], std::span<const double>(column), {},
               engine::kDriverUnits[c])
        .set_attribute("description", kDriverDescriptions[c]);
  }
  group.set_attribute("description", "the sampled drivers, one row n per driver");
}

std::vector<engine::Driver> read_drivers_group(const h5::File& file, const std::string& path) {
  h5::Group root = file.root();
  if (!root.is_group("drivers")) throw FormatError("'" + path + "' has no /drivers group");
  h5::Group group = root.open_group("drivers");
  std::vector<engine::Driver> drivers;
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    const std::string_view name = engine::kDriverColumns[c];
    if (!group.exists(name))
      throw FormatError("'" + path + "': /drivers/" + std::string(name) + " is missing");
    const h5::Array<double> a = group.read<double>(name);
    if (a.dims.size() != 1)
      throw FormatError("'" + path + "': /drivers/" + std::string(name) + " must be 1-D");
    if (c == 0) drivers.resize(a.data.size());
    if (a.data.size() != drivers.size())
      throw FormatError("'" + path + "': /drivers/" + std::string(name) + " has " +
                        std::to_string(a.data.size()) + " values, /drivers/k_y has " +
                        std::to_string(drivers.size()));
    for (std::size_t i = 0; i < drivers.size(); ++i)
      engine::driver_field(drivers[i], c) = a.data[i];
  }
  return drivers;
}

std::string sizes(std::size_t a, std::size_t b) {
  return std::to_string(a) + " != " + std::to_string(b);
}

}  // namespace

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void write_root_attributes(h5::File& file, std::string_view format, std::int64_t version,
                           const ResultsHeader& header) {
  h5::Group root = file.root();
  root.set_attribute("format", format);
  root.set_attribute("format_version", version);
  root.set_attribute("software_version", software_version());
  root.set_attribute("seed", header.seed);
  root.set_attribute("config", header.config_text);
  root.set_attribute("command", header.command);
  root.set_attribute("created_utc", utc_now());
  // The batched kernel's instruction-set path of the process that created the file (every path
  // gives the same bits: docs/performance.md).
  root.set_attribute("simd_path", engine::to_string(engine::default_kernel_path()));
  root.set_attribute("complete", std::int64_t{0});
}

std::string_view software_version() noexcept {
  return DRIVEPOP_VERSION;
}

// ---- atomic writing -----------------------------------------------------------------------

std::string part_path(const std::string& path) {
  return path + ".part";
}

void write_atomically(const std::string& path,
                      const std::function<void(const std::string& part)>& write) {
  const std::string part = part_path(path);
  try {
    write(part);
    std::filesystem::rename(part, path);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(part, ec);
    throw;
  }
}

// ---- ResultsWriter ------------------------------------------------------------------------

ResultsWriter::ResultsWriter(const std::string& path, const ResultsHeader& header, Mode mode,
                             const std::string& write_path)
    : path_(path),
      write_path_(mode == Mode::in_place                              ? path
                  : mode == Mode::checkpointed && !write_path.empty() ? write_path
                                                                      : part_path(path)),
      mode_(mode) {
  try {
    file_.emplace(h5::File::create(write_path_));
    write_root_attributes(*file_, kResultsFormat, kResultsFormatVersion, header);
    labels::write_base_parameters(file_->root(), header.config_text);
    file_->flush();
  } catch (...) {
    file_.reset();
    if (mode_ != Mode::in_place) {
      std::error_code ec;
      std::filesystem::remove(write_path_, ec);
    }
    throw;
  }
}

ResultsWriter::ResultsWriter(const std::string& path, ResumeTag, const void* mpi_comm,
                             const std::string& write_path)
    : path_(path),
      write_path_(write_path.empty() ? part_path(path) : write_path),
      mode_(Mode::checkpointed) {
  file_.emplace(mpi_comm ? h5::File::open_parallel(write_path_, mpi_comm)
                         : h5::File::open(write_path_, h5::Access::read_write));
  const FileInfo info = read_file_info(*file_);
  require_format(info, kResultsFormat, kResultsFormatVersion, write_path_);
  open_runs();
}

void ResultsWriter::open_runs() {
  h5::Group root = file_->root();
  if (!root.is_group("runs") || !root.is_group("drivers"))
    throw FormatError("'" + write_path_ + "' has no /runs or /drivers to resume");
  h5::Group group = root.open_group("runs");
  run_sets_.clear();
  for (const auto& f : kRunFields) {
    if (!group.exists(f.name))  // a sweep begun by a drivepop before the measure existed
      throw FormatError("'" + write_path_ + "' has no /runs/" + std::string(f.name) +
                        ": it was begun by an earlier drivepop and cannot be resumed by this "
                        "one (run the sweep again)");
    run_sets_.push_back(group.open_dataset(f.name));
  }
  run_sets_.push_back(group.open_dataset("diverged"));
  run_sets_.push_back(group.open_dataset("samples"));
  for (const auto& f : kLinFields) run_sets_.push_back(group.open_dataset(f.name));
  const std::vector<hsize_t> dims = run_sets_.front().dims();
  if (dims.size() != 2 && dims.size() != 3)
    throw FormatError("'" + write_path_ + "': /runs/ms_steer must have shape (V, N) or (V, N, R)");
  n_variants_ = dims[0];
  n_drivers_ = dims[1];
  n_replicates_ = dims.size() == 3 ? dims[2] : 1;
  runs_created_ = true;
}

void ResultsWriter::close_datasets() noexcept {
  run_sets_.clear();
}

ResultsWriter::~ResultsWriter() {
  if (finished_) return;
  close_datasets();
  if (mode_ != Mode::atomic && file_) {
    try {
      file_->flush();
    } catch (...) {  // a destructor cannot report: the file keeps complete = 0
    }
  }
  file_.reset();
  if (mode_ == Mode::atomic) {
    std::error_code ec;
    std::filesystem::remove(write_path_, ec);
  }
}

h5::File& ResultsWriter::file() {
  if (!file_) throw std::logic_error("ResultsWriter: '" + path_ + "' is finished and closed");
  return *file_;
}

void ResultsWriter::write_drivers(const std::vector<engine::Driver>& drivers) {
  if (n_drivers_ && *n_drivers_ != drivers.size())
    throw std::invalid_argument("ResultsWriter::write_drivers: " + std::to_string(drivers.size()) +
                                " drivers, but /runs has N = " + std::to_string(*n_drivers_));
  write_drivers_group(file(), drivers);
  n_drivers_ = drivers.size();
}

void ResultsWriter::write_variants(const Variants& variants) {
  const std::size_t v = variants.labels.size();
  if (n_variants_ && *n_variants_ != v)
    throw std::invalid_argument("ResultsWriter::write_variants: " + std::to_string(v) +
                                " labels, but V = " + std::to_string(*n_variants_));
  for (const auto& p : variants.parameters) {
    if (p.name.empty() || p.name == "label" || p.name.find('/') != std::string::npos)
      throw std::invalid_argument("ResultsWriter::write_variants: parameter name '" + p.name +
                                  "' must be non-empty, not 'label' and without '/'");
    if (p.values.size() != v)
      throw std::invalid_argument("ResultsWriter::write_variants: parameter '" + p.name + "' has " +
                                  std::to_string(p.values.size()) + " values for " +
                                  std::to_string(v) + " labels");
  }
  h5::Group group = file().root().create_group("variants");
  for (const auto& p : variants.parameters)
    group.write(p.name, std::span<const double>(p.values), {}, p.units)
        .set_attribute("description", "value of " + p.name + " in each variant");
  group.write_strings("label", variants.labels)
      .set_attribute("description", "human-readable label of each variant");
  n_variants_ = v;
}

void ResultsWriter::create_runs(std::size_t variants, std::size_t drivers, std::size_t replicates,
                                std::size_t chunk_drivers) {
  if (runs_created_) throw std::logic_error("ResultsWriter::create_runs: /runs exists already");
  if (replicates == 0)
    throw std::invalid_argument("ResultsWriter::create_runs: replicates = 0 must be >= 1");
  if (n_variants_ && *n_variants_ != variants)
    throw std::invalid_argument("ResultsWriter::create_runs: V = " + std::to_string(variants) +
                                " but /variants has " + std::to_string(*n_variants_));
  if (n_drivers_ && *n_drivers_ != drivers)
    throw std::invalid_argument("ResultsWriter::create_runs: N = " + std::to_string(drivers) +
                                " but /drivers has " + std::to_string(*n_drivers_));
  const std::vector<hsize_t> dims = {variants, drivers, replicates};
  std::vector<hsize_t> chunk;
  if (chunk_drivers > 0 && variants > 0 && drivers > 0)
    chunk = {1, std::min<hsize_t>(drivers, chunk_drivers), replicates};
  h5::Group group = file().root().create_group("runs");
  group.set_attribute("dims", "variant, driver, replicate");
  run_sets_.clear();
  const bool fixed = mode_ == Mode::checkpointed;
  auto create = [&]<class T>(std::string_view name, std::string_view units, std::optional<T> fill,
                             std::string_view description) {
    run_sets_.push_back(fixed ? group.create_fixed_dataset<T>(name, dims, units, fill)
                              : group.create_dataset<T>(name, dims, units, fill, chunk));
    run_sets_.back().set_attribute("description", description);
  };
  for (const auto& f : kRunFields) {
    create(f.name, f.units, std::optional<double>{}, f.description);
    if (!f.filter.empty()) run_sets_.back().set_attribute("filter", f.filter);
    if (!f.gap.empty()) run_sets_.back().set_attribute("gap", f.gap);
  }
  create("diverged", {}, std::optional<std::uint8_t>{0},
         "1 if the run diverged (its measures are NaN)");
  create("samples", {}, std::optional<std::int64_t>{-1},
         "samples in the measurement window; -1: cell not written");
  for (const auto& f : kLinFields) create(f.name, f.units, std::optional<double>{}, f.description);
  n_variants_ = variants;
  n_drivers_ = drivers;
  n_replicates_ = replicates;
  runs_created_ = true;
  labels::attach_scales(*file_, extents());  // an interrupted sweep's file is labelled too
}

labels::Extents ResultsWriter::extents() const {
  labels::Extents e{n_variants_, n_drivers_, std::nullopt};
  if (runs_created_) e.replicates = n_replicates_;
  return e;
}

std::vector<std::string> ResultsWriter::run_dataset_paths() const {
  std::vector<std::string> out;
  for (const auto& ds : run_sets_) out.push_back(ds.path().substr(1));
  return out;
}

void ResultsWriter::write_runs(const RunBlock& b, std::span<const engine::RunMeasures> measures,
                               std::span<const LinearStabilityRow> linear, BlockHash* hash) {
  if (!runs_created_) throw std::logic_error("ResultsWriter::write_runs before create_runs");
  const std::string where = "ResultsWriter::write_runs: ";
  if (b.variant >= *n_variants_)
    throw std::invalid_argument(where + "variant " + std::to_string(b.variant) + " out of [0, " +
                                std::to_string(*n_variants_) + ")");
  if (b.driver_begin > b.driver_end || b.driver_end > *n_drivers_)
    throw std::invalid_argument(where + "drivers [" + std::to_string(b.driver_begin) + ", " +
                                std::to_string(b.driver_end) + ") out of [0, " +
                                std::to_string(*n_drivers_) + ")");
  if (b.replicate_begin > b.replicate_end || b.replicate_end > n_replicates_)
    throw std::invalid_argument(where + "replicates [" + std::to_string(b.replicate_begin) + ", " +
                                std::to_string(b.replicate_end) + ") out of [0, " +
                                std::to_string(n_replicates_) + ")");
  const std::size_t nd = b.driver_end - b.driver_begin;
  const std::size_t nr = b.replicate_end - b.replicate_begin;
  if (measures.size() != nd * nr)
    throw std::invalid_argument(where + "measures.size() " + sizes(measures.size(), nd * nr) +
                                " = drivers x replicates of the block");
  if (!linear.empty() && linear.size() != nd)
    throw std::invalid_argument(where + "linear.size() " + sizes(linear.size(), nd) +
                                " = drivers of the block");
  if (hash && linear.empty())
    throw std::invalid_argument(where + "a block's checksum needs its linear rows");
  if (measures.empty()) return;

  const std::vector<hsize_t> offset = {b.variant, b.driver_begin, b.replicate_begin};
  const std::vector<hsize_t> count = {1, nd, nr};
  std::vector<double> column(measures.size());
  for (std::size_t f = 0; f < kRunFields.size(); ++f) {
    for (std::size_t i = 0; i < measures.size(); ++i) column[i] = measures[i].*kRunFields[f].member;
    run_sets_[f].write_slab(std::span<const double>(column), offset, count);
    if (hash) hash->add(std::span<const double>(column));
  }
  std::vector<std::uint8_t> diverged(measures.size());
  std::vector<std::int64_t> samples(measures.size());
  for (std::size_t i = 0; i < measures.size(); ++i) {
    diverged[i] = measures[i].diverged ? 1 : 0;
    samples[i] = measures[i].samples;
  }
  run_sets_[kDivergedSet].write_slab(std::span<const std::uint8_t>(diverged), offset, count);
  run_sets_[kSamplesSet].write_slab(std::span<const std::int64_t>(samples), offset, count);
  if (hash) {
    hash->add(std::span<const std::uint8_t>(diverged));
    hash->add(std::span<const std::int64_t>(samples));
  }
  if (linear.empty()) return;
  for (std::size_t f = 0; f < kLinFields.size(); ++f) {
    for (std::size_t d = 0; d < nd; ++d)
      for (std::size_t r = 0; r < nr; ++r) column[d * nr + r] = linear[d].*kLinFields[f].member;
    run_sets_[kLinSet0 + f].write_slab(std::span<const double>(column), offset, count);
    if (hash) hash->add(std::span<const double>(column));
  }
}

void ResultsWriter::write_no_runs() {
  if (!runs_created_) throw std::logic_error("ResultsWriter::write_no_runs before create_runs");
  for (auto& ds : run_sets_) ds.write_nothing();
}

void ResultsWriter::write_summary(const Summary& summary) {
  const std::size_t v = summary.stable_fraction.value.size();
  if (n_variants_ && *n_variants_ != v)
    throw std::invalid_argument("ResultsWriter::write_summary: " + std::to_string(v) +
                                " values, but V = " + std::to_string(*n_variants_));
  for (const auto& f : kSummaryFields) {
    const SummaryColumn& c = summary.*f.member;
    const std::string name(f.name);
    if (f.optional && c.value.empty()) continue;
    if (c.value.size() != v)
      throw std::invalid_argument("ResultsWriter::write_summary: " + name + " has " +
                                  std::to_string(c.value.size()) + " values, expected " +
                                  std::to_string(v));
    if ((!c.ci_low.empty() && c.ci_low.size() != v) ||
        (!c.ci_high.empty() && c.ci_high.size() != v))
      throw std::invalid_argument("ResultsWriter::write_summary: " + name +
                                  "_ci_low/_ci_high must be empty or have " + std::to_string(v) +
                                  " values");
  }
  h5::Group group = file().root().create_group("summary");
  for (const auto& f : kSummaryFields) {
    const SummaryColumn& c = summary.*f.member;
    const std::string name(f.name);
    const std::string d(f.description);
    if (f.optional && c.value.empty()) continue;
    group.write(name, std::span<const double>(c.value), {}, f.units)
        .set_attribute("description", d);
    if (!c.ci_low.empty())
      group.write(name + "_ci_low", std::span<const double>(c.ci_low), {}, f.units)
          .set_attribute("description", "lower confidence bound of " + name + " (" + d + ")");
    if (!c.ci_high.empty())
      group.write(name + "_ci_high", std::span<const double>(c.ci_high), {}, f.units)
          .set_attribute("description", "upper confidence bound of " + name + " (" + d + ")");
  }
  n_variants_ = v;
}

void ResultsWriter::flush() {
  file().flush();
}

void ResultsWriter::close() {
  if (finished_) return;
  if (mode_ == Mode::atomic)
    throw std::logic_error("ResultsWriter::close: an atomic write is finished or discarded");
  close_datasets();
  h5::File& f = file();
  f.flush();
  f.close();
  file_.reset();
  finished_ = true;  // nothing more to do, also for the destructor (the file is kept)
}

void ResultsWriter::finish() {
  if (finished_) return;
  h5::File& f = file();
  labels::label_results(f, extents());
  if (const std::vector<std::string> bad = labels::unlabelled(f); !bad.empty()) {
    std::string list;
    for (const std::string& b : bad) list += (list.empty() ? "" : "; ") + b;
    throw std::logic_error("ResultsWriter::finish: '" + path_ +
                           "' has datasets that are not labelled: " + list);
  }
  f.root().set_attribute("complete", std::int64_t{1});
  for (auto& ds : run_sets_) ds.close();
  run_sets_.clear();
  f.flush();
  f.close();
  file_.reset();
  if (mode_ != Mode::in_place)
    std::filesystem::rename(write_path_, path_);  // on throw: ~ removes (atomic) or keeps
  finished_ = true;
}

// ---- drivers file -------------------------------------------------------------------------

void write_drivers_file(const std::string& path, const std::vector<engine::Driver>& drivers,
                        std::uint64_t seed, const std::string& config_text) {
  write_atomically(path, [&](const std::string& part) {
    h5::File file = h5::File::create(part);
    write_root_attributes(file, kDriversFormat, kDriversFormatVersion,
                          ResultsHeader{seed, config_text, ""});
    write_drivers_group(file, drivers);
    labels::attach_scales(file, labels::Extents{std::nullopt, drivers.size(), std::nullopt});
    file.root().set_attribute("complete", std::int64_t{1});
    file.flush();
    file.close();
  });
}

// ---- reading ------------------------------------------------------------------------------

FileInfo read_file_info(const h5::File& file) {
  const h5::Group root = file.root();
  if (!root.has_attribute("format"))
    throw FormatError("'" + file.path() +
                      "' is not a drivepop file: its root has no 'format' attribute");
  FileInfo info;
  info.format = root.string_attribute("format");
  if (!root.has_attribute("format_version"))
    throw FormatError("'" + file.path() + "' (" + info.format +
                      ") has no 'format_version' attribute");
  info.format_version = root.attribute<std::int64_t>("format_version");
  auto text = [&](const char* name) {
    return root.has_attribute(name) ? root.string_attribute(name) : std::string();
  };
  info.software_version = text("software_version");
  info.config_text = text("config");
  info.command = text("command");
  info.created_utc = text("created_utc");
  if (root.has_attribute("seed")) info.seed = root.attribute<std::uint64_t>("seed");
  info.complete = root.has_attribute("complete") && root.attribute<std::int64_t>("complete") == 1;
  return info;
}

void require_results_format(const FileInfo& info, const std::string& path) {
  if (info.format == kResultsFormat && info.format_version == 1) return;  // still read
  if (info.format == kResultsFormat && info.format_version != kResultsFormatVersion)
    throw FormatError("'" + path + "': " + info.format + " format_version " +
                      std::to_string(info.format_version) + " is not supported (drivepop " +
                      std::string(software_version()) + " reads versions 1 and " +
                      std::to_string(kResultsFormatVersion) + ")");
  require_format(info, kResultsFormat, kResultsFormatVersion, path);
}

void require_format(const FileInfo& info, std::string_view format, std::int64_t version,
                    const std::string& path) {
  if (info.format != format)
    throw FormatError("'" + path + "' is a '" + info.format + "' file, expected '" +
                      std::string(format) + "'");
  if (info.format_version != version)
    throw FormatError("'" + path + "': " + info.format + " format_version " +
                      std::to_string(info.format_version) + " is not supported (drivepop " +
                      std::string(software_version()) + " reads version " +
                      std::to_string(version) + ")");
}

DriversFile read_drivers_file(const std::string& path) {
  const h5::File file = h5::File::open(path);
  DriversFile out;
  out.info = read_file_info(file);
  if (out.info.format == kResultsFormat)
    require_results_format(out.info, path);
  else
    require_format(out.info, kDriversFormat, kDriversFormatVersion, path);
  out.drivers = read_drivers_group(file, path);
  return out;
}

ResultsReader::ResultsReader(const std::string& path)
    : path_(path), file_(h5::File::open(path)), info_(read_file_info(file_)) {
  require_results_format(info_, path_);
}

bool ResultsReader::has_drivers() const {
  return file_.root().is_group("drivers");
}
bool ResultsReader::has_variants() const {
  return file_.root().is_group("variants");
}
bool ResultsReader::has_runs() const {
  return file_.root().is_group("runs");
}
bool ResultsReader::has_summary() const {
  return file_.root().is_group("summary");
}

std::vector<engine::Driver> ResultsReader::drivers() const {
  return read_drivers_group(file_, path_);
}

Variants ResultsReader::variants() const {
  const h5::Group group = file_.root().open_group("variants");
  Variants out;
  out.labels = group.exists("label") ? group.read_strings("label") : std::vector<std::string>{};
  for (const std::string& name : group.children()) {
    if (name == "label" || group.is_group(name)) continue;
    const h5::Dataset ds = group.open_dataset(name);
    if (ds.is_scale()) continue;  // version 2: the `variant` dimension scale
    h5::Array<double> a = ds.read<double>();
    if (a.dims.size() != 1 || (!out.labels.empty() && a.data.size() != out.labels.size()))
      throw FormatError("'" + path_ + "': /variants/" + name +
                        " must have shape (V = " + std::to_string(out.labels.size()) + ")");
    out.parameters.push_back({name, std::move(a.data), ds.units()});
  }
  return out;
}

RunsData ResultsReader::runs() const {
  const h5::Group group = file_.root().open_group("runs");
  RunsData out;
  // Version 1 dropped the replicate axis when R = 1; version 2 is always (V, N, R).
  const std::vector<hsize_t> dims = group.open_dataset(kRunFields[0].name).dims();
  const bool v1 = info_.format_version == 1;
  if (v1 ? (dims.size() != 2 && dims.size() != 3) : dims.size() != 3)
    throw FormatError("'" + path_ + "': /runs/ms_steer must have shape " +
                      (v1 ? "(V, N) or (V, N, R)" : "(V, N, R)"));
  auto read_shaped = [&]<class T>(std::string_view name, std::vector<T>& data) {
    h5::Array<T> a = group.read<T>(name);
    std::vector<hsize_t> expect = {out.variants, out.drivers};
    if (dims.size() == 3) expect.push_back(out.replicates);
    if (a.dims != expect)
      throw FormatError("'" + path_ + "': /runs/" + std::string(name) +
                        " does not have the shape of /runs/ms_steer");
    data = std::move(a.data);
  };
  out.variants = dims[0];
  out.drivers = dims[1];
  out.replicates = dims.size() == 3 ? dims[2] : 1;
  const std::size_t cells = out.variants * out.drivers * out.replicates;
  out.measures.assign(cells, engine::RunMeasures{});
  out.linear.assign(cells, LinearStabilityRow{});
  std::vector<double> column;
  // Files before srr_unfiltered (format 1, and format 2 before it) counted srr on the raw
  // steering: read there as srr_unfiltered, their filtered srr is unknown (NaN).
  const bool raw_srr = !group.exists("srr_unfiltered");
  for (const auto& f : kRunFields) {
    if (!group.exists(f.name)) continue;  // e.g. a measure added after this reader
    read_shaped(f.name, column);
    double RunMeasures::*member =
        raw_srr && f.member == &RunMeasures::srr ? &RunMeasures::srr_unfiltered : f.member;
    for (std::size_t i = 0; i < cells; ++i) out.measures[i].*member = column[i];
  }
  std::vector<std::uint8_t> diverged;
  read_shaped("diverged", diverged);
  for (std::size_t i = 0; i < cells; ++i) out.measures[i].diverged = diverged[i] != 0;
  if (group.exists("samples")) {
    std::vector<std::int64_t> samples;
    read_shaped("samples", samples);
    for (std::size_t i = 0; i < cells; ++i) out.measures[i].samples = samples[i];
  }
  for (const auto& f : kLinFields) {
    if (!group.exists(f.name)) continue;
    read_shaped(f.name, column);
    for (std::size_t i = 0; i < cells; ++i) out.linear[i].*f.member = column[i];
  }
  return out;
}

Summary ResultsReader::summary() const {
  const h5::Group group = file_.root().open_group("summary");
  Summary out;
  for (const auto& f : kSummaryFields) {
    SummaryColumn& c = out.*f.member;
    const std::string name(f.name);
    if (!group.exists(name)) continue;  // e.g. a column added after the file was written
    c.value = group.read<double>(name).data;
    if (group.exists(name + "_ci_low")) c.ci_low = group.read<double>(name + "_ci_low").data;
    if (group.exists(name + "_ci_high")) c.ci_high = group.read<double>(name + "_ci_high").data;
  }
  return out;
}

}  // namespace drivepop::analysis
