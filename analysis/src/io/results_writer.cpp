// The results file's writer (ResultsWriter, results.hpp) and the drivers-only file.
#include <filesystem>
#include <system_error>

#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/course_group.hpp"
#include "drivepop/analysis/io/labelled_array.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "labels.hpp"
#include "results_schema.hpp"

namespace drivepop::analysis {

namespace {

using namespace results_schema;

// Indices into ResultsWriter::run_sets_: kRunFields, then diverged, samples, kLinFields.
constexpr std::size_t kDivergedSet = kRunFields.size();
constexpr std::size_t kSamplesSet = kDivergedSet + 1;
constexpr std::size_t kLinSet0 = kSamplesSet + 1;

void write_drivers_group(h5::File& file, const std::vector<engine::Driver>& drivers) {
  h5::Group group = file.root().create_group("drivers");
  std::vector<double> column(drivers.size());
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
    for (std::size_t i = 0; i < drivers.size(); ++i)
      column[i] = engine::driver_field(drivers[i], c);
    write_array(group, engine::kDriverColumns[c], column, {},
                {engine::kDriverUnits[c], kDriverDescriptions[c]});
  }
  group.set_attribute("description", "the sampled drivers, one row n per driver");
}

std::string sizes(std::size_t a, std::size_t b) {
  return std::to_string(a) + " != " + std::to_string(b);
}

}  // namespace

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
    labels::write_base_parameters(file_->root(), header.parameters);
    if (header.course) write_course(file_->root(), *header.course);
    if (!header.variant_courses.empty())
      write_variant_courses(file_->root(), header.variant_courses);
    course_ = header.course;
    variant_courses_ = header.variant_courses;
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
  if (group.exists(engine::kSegmentMeasureFields[0].name)) {
    for (const auto& f : engine::kSegmentMeasureFields)
      run_sets_.push_back(group.open_dataset(f.name));
    n_segments_ = run_sets_.back().dims().at(3);
  }
  if ((gates_ = group.exists(engine::kGateMeasureFields[0].name)))
    for (const auto& f : engine::kGateMeasureFields)
      run_sets_.push_back(group.open_dataset(f.name));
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
    const std::size_t n = p.names.empty() ? p.values.size() : p.names.size();
    if (n != v || (!p.names.empty() && !p.values.empty()))
      throw std::invalid_argument("ResultsWriter::write_variants: parameter '" + p.name + "' has " +
                                  std::to_string(n) + " values for " + std::to_string(v) +
                                  " labels (numbers or names, not both)");
  }
  h5::Group group = file().root().create_group("variants");
  for (const auto& p : variants.parameters) {
    const std::string d = "value of " + p.name + " in each variant";
    if (p.names.empty())
      write_array(group, p.name, p.values, {}, {p.units, d});
    else
      write_array(group, p.name, p.names, {{}, d + " (by name)"});
  }
  write_array(group, "label", variants.labels, {{}, "human-readable label of each variant"});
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
    label_array(run_sets_.back(), {{}, description});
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
  create_course_runs(group, {variants, drivers, replicates},
                     chunk.empty() ? chunk : std::vector<hsize_t>{chunk[0], chunk[1], chunk[2], 1});
  n_variants_ = variants;
  n_drivers_ = drivers;
  n_replicates_ = replicates;
  runs_created_ = true;
  labels::attach_scales(*file_, extents());  // an interrupted sweep's file is labelled too
}

void ResultsWriter::create_course_runs(h5::Group& group, const std::vector<hsize_t>& dims,
                                       std::vector<hsize_t> chunk) {
  const bool fixed = mode_ == Mode::checkpointed;
  auto create = [&](const auto& f, const std::vector<hsize_t>& d, const std::vector<hsize_t>& c) {
    run_sets_.push_back(
        fixed ? group.create_fixed_dataset<double>(f.name, d, f.units, std::optional<double>{})
              : group.create_dataset<double>(f.name, d, f.units, std::optional<double>{}, c));
    label_array(run_sets_.back(), {{}, f.description});
    if (!f.filter.empty()) run_sets_.back().set_attribute("filter", f.filter);
    if (!f.gap.empty()) run_sets_.back().set_attribute("gap", f.gap);
  };
  const engine::Course* segmented = course_.get();
  bool coned = course_ && !course_->cone_lanes().empty();
  if (!variant_courses_.empty()) {
    const SharedSegments shared = shared_segments(variant_courses_);
    segmented = shared.course;
    coned = shared.cone_lanes;
    if (!shared.why_not.empty()) group.set_attribute("per_segment", shared.why_not);
  }
  if (segmented && !segmented->segments().empty()) {
    n_segments_ = segmented->segments().size();
    std::vector<std::string> names;
    for (const engine::CourseSegment& seg : segmented->segments()) names.push_back(seg.name);
    write_array(group, "segment", names,
                {"", "dimension scale segment: the names of /course's segments, in order"})
        .make_scale("segment");
    std::vector<hsize_t> d = dims;
    d.push_back(n_segments_);
    if (!chunk.empty()) chunk.back() = n_segments_;
    for (const auto& f : engine::kSegmentMeasureFields) create(f, d, chunk);
  }
  if (coned) {
    gates_ = true;
    if (!chunk.empty()) chunk.pop_back();
    for (const auto& f : engine::kGateMeasureFields) create(f, dims, chunk);
  }
}

labels::Extents ResultsWriter::extents() const {
  labels::Extents e{n_variants_, n_drivers_, std::nullopt, std::nullopt};
  if (runs_created_) e.replicates = n_replicates_;
  if (n_segments_ > 0) e.segments = n_segments_;
  return e;
}

std::vector<std::string> ResultsWriter::run_dataset_paths() const {
  std::vector<std::string> out;
  for (const auto& ds : run_sets_) out.push_back(ds.path().substr(1));
  return out;
}

void ResultsWriter::write_runs(const RunBlock& b, std::span<const engine::RunMeasures> measures,
                               std::span<const LinearStabilityRow> linear, BlockHash* hash,
                               const CourseRuns& course) {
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
  if (course.segments.size() != measures.size() * n_segments_ ||
      course.gates.size() != (gates_ ? measures.size() : 0))
    throw std::invalid_argument(where + "course.segments.size() " +
                                sizes(course.segments.size(), measures.size() * n_segments_) +
                                " = cells x segments, course.gates.size() " +
                                sizes(course.gates.size(), gates_ ? measures.size() : 0));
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
  if (!linear.empty())
    for (std::size_t f = 0; f < kLinFields.size(); ++f) {
      for (std::size_t d = 0; d < nd; ++d)
        for (std::size_t r = 0; r < nr; ++r) column[d * nr + r] = linear[d].*kLinFields[f].member;
      run_sets_[kLinSet0 + f].write_slab(std::span<const double>(column), offset, count);
      if (hash) hash->add(std::span<const double>(column));
    }
  write_course_runs(offset, count, course, hash);
}

void ResultsWriter::write_course_runs(const std::vector<hsize_t>& offset,
                                      const std::vector<hsize_t>& count, const CourseRuns& course,
                                      BlockHash* hash) {
  std::size_t set = kLinSet0 + kLinFields.size();
  if (n_segments_ > 0) {
    std::vector<hsize_t> off = offset, cnt = count;
    off.push_back(0);
    cnt.push_back(n_segments_);
    std::vector<double> column(course.segments.size());
    for (const auto& f : engine::kSegmentMeasureFields) {
      for (std::size_t i = 0; i < column.size(); ++i) column[i] = course.segments[i].*f.member;
      run_sets_[set++].write_slab(std::span<const double>(column), off, cnt);
      if (hash) hash->add(std::span<const double>(column));
    }
  }
  if (!gates_) return;
  std::vector<double> column(course.gates.size());
  for (const auto& f : engine::kGateMeasureFields) {
    for (std::size_t i = 0; i < column.size(); ++i) column[i] = course.gates[i].*f.member;
    run_sets_[set++].write_slab(std::span<const double>(column), offset, count);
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
    write_array(group, name, c.value, {}, {f.units, d});
    if (!c.ci_low.empty())
      write_array(group, name + "_ci_low", c.ci_low, {},
                  {f.units, "lower confidence bound of " + name + " (" + d + ")"});
    if (!c.ci_high.empty())
      write_array(group, name + "_ci_high", c.ci_high, {},
                  {f.units, "upper confidence bound of " + name + " (" + d + ")"});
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
    labels::attach_scales(
        file, labels::Extents{std::nullopt, drivers.size(), std::nullopt, std::nullopt});
    file.root().set_attribute("complete", std::int64_t{1});
    file.flush();
    file.close();
  });
}

}  // namespace drivepop::analysis
