#pragma once
// The drivepop results file (docs/guide/results-format.md): format "drivepop.results",
// format_version 2 (version 1 files are still read), and the drivers-only file "drivepop.drivers",
// format_version 1. Written and read through the one thin HDF5 layer (h5.hpp).
//
// Version 2 files are labelled arrays: every dataset of /drivers, /variants, /runs, /summary and
// /adaptation has a `description` and a dimension scale (variant, driver, replicate) on every
// axis, so netCDF-4 readers (h5netcdf, xarray) open each group as a labelled dataset. The writer
// attaches the scales itself to every dataset of those groups whose shape matches, including
// datasets a caller added through file(); finish() refuses a file where one is left unlabelled.
//
// Two ways of writing, both leaving nothing misleading under the output name:
// * one-shot commands (simulate, sample, stability) write atomically: the file is written as
//   "<path>.part" and renamed to <path> by finish() only; if anything throws before, the .part
//   file is removed (ResultsWriter::Mode::atomic, write_atomically(), write_drivers_file()).
// * Mode::in_place writes under the output name: the root attribute `complete` is 0 while the
//   file is written and becomes 1 in finish(); an interrupted write leaves a readable file
//   with complete = 0, its unwritten run cells at their fill values (NaN, samples = -1).
// * the long sweep writes with checkpoints (Mode::checkpointed, docs/guide/distributed.md): like
//   atomic it writes "<path>.part" and renames it in finish(), but an unfinished .part is kept
//   (complete = 0, /checkpoint says which blocks are done) so that `--resume` can reopen it
//   (the ResumeTag constructor). An earlier complete file under <path> stays untouched until
//   the rename.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "drivepop/analysis/io/atomic_file.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/engine/course.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/segment_measures.hpp"
#include "drivepop/engine/stability.hpp"

namespace drivepop::analysis {

class BlockHash;  // checkpoint.hpp

namespace labels {
struct Extents;
}

inline constexpr std::string_view kResultsFormat = "drivepop.results";
inline constexpr std::int64_t kResultsFormatVersion = 2;
inline constexpr std::string_view kDriversFormat = "drivepop.drivers";
inline constexpr std::int64_t kDriversFormatVersion = 1;

// The software version written to `software_version` (DRIVEPOP_VERSION of the build).
std::string_view software_version() noexcept;

// One base parameter of a results file: a numeric root attribute named by its configuration key
// (double, or int64 for a count such as simulation.replicates). units: the key's units, as the
// key registry gives them; the key's suffix spells them too and the file stores no more (an HDF5
// attribute carries no attributes of its own). The study builds these rows; io writes them as
// given and knows nothing of configuration.
struct ParameterRow {
  std::string key;  // "simulation.dt_s"
  std::variant<double, std::int64_t> value;
  std::string units;  // "s"
};

// What a run of drivepop puts at the root of its file besides format and version.
struct ResultsHeader {
  std::uint64_t seed = 0;
  std::string config_text;  // the full configuration (TOML) the run used
  std::string command;      // the command line, e.g. "drivepop sweep study.toml"
  // Written by ResultsWriter only (a results file), in order: the study's un-swept parameters
  // (study::results_header builds them).
  std::vector<ParameterRow> parameters = {};
  // Written by ResultsWriter only: /course (io/course_group.hpp), when given.
  std::shared_ptr<const engine::Course> course = nullptr;
  // Written by ResultsWriter only, when the variants drive different courses (course null): one
  // per variant (null: the straight road), /course/variant_<v>; the per-segment /runs datasets
  // when every variant's course has the same segment names, else /runs@per_segment says why not.
  std::vector<std::shared_ptr<const engine::Course>> variant_courses = {};
};

// The current time, ISO 8601 UTC ("2024-05-01T12:34:56Z"), as written to `created_utc`.
std::string utc_now();

// Writes the root attributes of a drivepop file (format, format_version, software_version,
// seed, config, command, created_utc, complete = 0): one writer for every file type.
void write_root_attributes(h5::File& file, std::string_view format, std::int64_t version,
                           const ResultsHeader& header);

// The root attributes of a drivepop file, as read back.
struct FileInfo {
  std::string format;
  std::int64_t format_version = 0;
  std::string software_version;
  std::uint64_t seed = 0;
  std::string config_text;
  std::string command;
  std::string created_utc;  // ISO 8601, "2024-05-01T12:34:56Z"
  bool complete = false;
};

// A file that is not the drivepop file expected: wrong or missing `format`, unsupported
// `format_version`, missing or inconsistent datasets. The message names the file.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Linear stability of one (variant, driver) pair: max_real (1/s, < 0: stable), the damping
// ratio and natural frequency (rad/s) of the least damped mode; NaN until set.
using LinearStabilityRow = engine::LinearStability;

// One vehicle or condition parameter of the variants: /variants/<name>, shape (V).
struct VariantParameter {
  std::string name;  // e.g. "vehicle.speed_ft_per_s" (no '/', not "label")
  std::vector<double> values;
  std::string units;  // e.g. "ft/s"; "" for none
  // A string parameter instead (course.kind: each variant's course by name; `values` empty):
  // written as a string dataset (V), units "".
  std::vector<std::string> names = {};
};

struct Variants {
  std::vector<VariantParameter> parameters;
  std::vector<std::string> labels;  // /variants/label, one per variant
};

// A block of /runs cells: one variant, drivers [driver_begin, driver_end), replicates
// [replicate_begin, replicate_end). Its measures are ordered driver-major, replicate fastest
// (the row-major order of the (V, N, R) datasets).
struct RunBlock {
  std::size_t variant = 0;
  std::size_t driver_begin = 0;
  std::size_t driver_end = 0;
  std::size_t replicate_begin = 0;
  std::size_t replicate_end = 1;
};

// One /summary statistic, shape (V); ci_low/ci_high are optional (empty: not written).
struct SummaryColumn {
  std::vector<double> value;
  std::vector<double> ci_low;
  std::vector<double> ci_high;
};

struct Summary {
  SummaryColumn stable_fraction;    // fraction of drivers with lin_max_real < 0, "1"
  SummaryColumn diverged_fraction;  // fraction of runs that diverged, "1"
  SummaryColumn sdlp_p50;           // median SDLP over the non-diverged runs, ft
  SummaryColumn sdlp_p95;           // 95th percentile of SDLP, ft
  SummaryColumn lane_exceed_prob;   // fraction of runs that ever left the lane, "1"
  // Medians over the non-diverged runs of the field's measures (no intervals).
  SummaryColumn srr_p50;                    // 1/min
  SummaryColumn tlc_p50;                    // s
  SummaryColumn tlc_below_1s_frac_p50;      // "1"
  SummaryColumn lane_departures_p50;        // "1"
  SummaryColumn lane_departure_mean_s_p50;  // s
};

// Everything of /runs read back; cells in row-major (V, N, R) order.
struct RunsData {
  std::size_t variants = 0;
  std::size_t drivers = 0;
  std::size_t replicates = 1;
  std::vector<engine::RunMeasures> measures;
  std::vector<LinearStabilityRow> linear;  // same shape as measures
  std::size_t index(std::size_t v, std::size_t n, std::size_t r = 0) const {
    return (v * drivers + n) * replicates + r;
  }
  const engine::RunMeasures& at(std::size_t v, std::size_t n, std::size_t r = 0) const {
    return measures.at(index(v, n, r));
  }
};

// One block's measures per segment of the course and its gates (engine::CourseOutput's, read
// only), for ResultsWriter::write_runs.
struct CourseRuns {
  std::span<const engine::SegmentMeasures> segments = {};
  std::span<const engine::GateMeasures> gates = {};
};

class ResultsWriter {
 public:
  enum class Mode { in_place, atomic, checkpointed };
  struct ResumeTag {};

  // Creates the file (in_place: path; atomic: path + ".part"), truncating an existing one, and
  // writes the root attributes with complete = 0 and header.parameters, each as a numeric root
  // attribute named by its key.
  // write_path (checkpointed only): the file to create instead of "<path>.part" (a sweep
  // creates "<path>.part.new" and renames it to "<path>.part" once it is complete and closed).
  ResultsWriter(const std::string& path, const ResultsHeader& header, Mode mode = Mode::in_place,
                const std::string& write_path = {});
  // Reopens the kept "<path>.part" of an unfinished checkpointed write, read-write, with its
  // /runs datasets (Mode::checkpointed). Throws h5::Error if HDF5 cannot open it, FormatError
  // if it is not a results file with /runs.
  // With mpi_comm (a pointer to an MPI_Comm): opened on every rank with parallel HDF5, for
  // collective slab writes (h5::File::open_parallel). write_path: the file to open instead of
  // "<path>.part" (a sweep's finishing copy); finish() renames it to path.
  ResultsWriter(const std::string& path, ResumeTag, const void* mpi_comm = nullptr,
                const std::string& write_path = {});
  // Unfinished: in_place and checkpointed close the file as it is (complete = 0); atomic
  // removes the .part.
  ~ResultsWriter();
  ResultsWriter(const ResultsWriter&) = delete;
  ResultsWriter& operator=(const ResultsWriter&) = delete;

  // /drivers/{k_y,...,ms_y_m}, shape (N), with units (engine::kDriverColumns/kDriverUnits).
  void write_drivers(const std::vector<engine::Driver>& drivers);
  // /variants/<parameter> (V) with units and /variants/label (V).
  void write_variants(const Variants& variants);
  // Creates every /runs dataset, shape (V, N, R) (R = 1 included), filled with NaN (diverged 0,
  // samples -1) so that unwritten cells are recognisable, and the dimension scales of
  // /drivers, /variants and /runs. Mode::checkpointed: fixed storage (h5.hpp,
  // create_fixed_dataset: contiguous, unfiltered, allocated at creation), so that writing
  // cells later changes no HDF5 metadata (docs/guide/distributed.md, "Crash consistency");
  // chunk_drivers is then ignored. Otherwise chunked and compressed from the layer's threshold:
  // chunk_drivers > 0: chunks of (1, chunk_drivers, R), one per block of (one variant,
  // chunk_drivers drivers, every replicate); 0: the layer's default chunks.
  void create_runs(std::size_t variants, std::size_t drivers, std::size_t replicates = 1,
                   std::size_t chunk_drivers = 0);
  // Writes one block of cells (see RunBlock). linear has one row per driver of the block (it
  // does not depend on the replicate and is written to every replicate of the block) or is
  // empty (lin_* stay NaN). Throws std::invalid_argument on sizes or ranges out of /runs.
  // With hash: every dataset's elements of the block are added to it as written, in the order
  // of run_dataset_paths() (linear must then be given).
  //
  // A course with segments (the header's, shared by every variant): /runs/segment_<measure>
  // (V, N, R, G) of kSegmentMeasureFields along the scale /runs/segment (the segment names), and
  // with cone lanes /runs/cones_hit, /runs/all_gates_passed (V, N, R); course then holds the
  // block's segments (run-major: cell i's segment j at i * G + j) and gates (throws if not).
  void write_runs(const RunBlock& block, std::span<const engine::RunMeasures> measures,
                  std::span<const LinearStabilityRow> linear = {}, BlockHash* hash = nullptr,
                  const CourseRuns& course = {});
  // The /runs datasets write_runs writes, in its order, as paths from the root ("runs/sdlp").
  std::vector<std::string> run_dataset_paths() const;
  // G of /runs/segment_* (0: none written) and whether /runs/cones_hit is.
  std::size_t segment_count() const noexcept { return n_segments_; }
  bool has_gates() const noexcept { return gates_; }
  // Takes part in the collective writes of a write_runs() with nothing of its own (parallel
  // HDF5: the same calls as a block with linear rows).
  void write_no_runs();
  // /summary/{stable_fraction,...} shape (V), plus <name>_ci_low/_ci_high when given.
  void write_summary(const Summary& summary);

  void flush();
  // Closes an unfinished file now (flushed, complete = 0), throwing if HDF5 refuses; the
  // writer cannot be used afterwards (what the destructor does, with errors reported).
  void close();
  // Labels the file (dimension scales on every matching dataset of the labelled groups, the
  // variants' coordinates in /runs and /summary, a factorial grid's grid_axes/grid_shape),
  // throws std::logic_error if a dataset of those groups still lacks a description or a scale,
  // then sets complete = 1, flushes and closes the file; atomic: renames path.part to path.
  void finish();
  bool finished() const noexcept { return finished_; }

  const std::string& path() const noexcept { return path_; }                // the final name
  const std::string& writing_path() const noexcept { return write_path_; }  // being written
  // The open file, to add groups beyond the contract (e.g. /history). Throws after finish().
  h5::File& file();

 private:
  void close_datasets() noexcept;
  void open_runs();
  void create_course_runs(h5::Group& group, const std::vector<hsize_t>& dims,
                          std::vector<hsize_t> chunk);
  void write_course_runs(const std::vector<hsize_t>& offset, const std::vector<hsize_t>& count,
                         const CourseRuns& course, BlockHash* hash);
  labels::Extents extents() const;
  std::string path_;
  std::string write_path_;
  Mode mode_;
  bool finished_ = false;
  std::optional<h5::File> file_;
  std::vector<h5::Dataset> run_sets_;  // open /runs datasets, see results.cpp kRunFields order
  std::optional<std::size_t> n_variants_, n_drivers_;
  std::size_t n_replicates_ = 1;
  bool runs_created_ = false;
  std::shared_ptr<const engine::Course> course_;  // the header's (null: none, or per variant)
  std::vector<std::shared_ptr<const engine::Course>> variant_courses_;  // the header's
  std::size_t n_segments_ = 0;  // G of the /runs/segment_* datasets (0: none)
  bool gates_ = false;          // /runs/cones_hit, all_gates_passed exist
};

// A drivers-only file: /drivers plus the root attributes (format "drivepop.drivers", version
// 1, complete = 1), written atomically.
void write_drivers_file(const std::string& path, const std::vector<engine::Driver>& drivers,
                        std::uint64_t seed, const std::string& config_text);

// Reads the root attributes of any drivepop file (missing `format` throws FormatError).
FileInfo read_file_info(const h5::File& file);

// Throws FormatError unless the file is drivepop.results of version 1 or 2.
void require_results_format(const FileInfo& info, const std::string& path);

// Throws FormatError unless info.format == format and info.format_version == version.
void require_format(const FileInfo& info, std::string_view format, std::int64_t version,
                    const std::string& path);

struct DriversFile {
  FileInfo info;
  std::vector<engine::Driver> drivers;
};
// Reads /drivers of a drivers file (or of a results file, whose /drivers has the same layout).
DriversFile read_drivers_file(const std::string& path);

// Reads a results file; the constructor refuses any format but drivepop.results version 1 or
// 2 (a version-1 /runs of shape (V, N) is read as R = 1).
// A file with complete = 0 is read as it is (check info().complete).
class ResultsReader {
 public:
  explicit ResultsReader(const std::string& path);
  const FileInfo& info() const noexcept { return info_; }
  const std::string& path() const noexcept { return path_; }

  bool has_drivers() const;
  bool has_variants() const;
  bool has_runs() const;
  bool has_summary() const;

  std::vector<engine::Driver> drivers() const;
  Variants variants() const;
  RunsData runs() const;
  Summary summary() const;
  const h5::File& file() const noexcept { return file_; }

 private:
  std::string path_;
  h5::File file_;
  FileInfo info_;
};

}  // namespace drivepop::analysis
