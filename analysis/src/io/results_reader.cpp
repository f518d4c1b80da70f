// Reading a results file (ResultsReader, results.hpp) and a drivers file.
#include "drivepop/analysis/io/results.hpp"
#include "results_schema.hpp"

namespace drivepop::analysis {

namespace {

using engine::RunMeasures;
using namespace results_schema;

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

}  // namespace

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
    if (ds.is_string()) {         // a list of courses: each variant's course.kind by name
      std::vector<std::string> names = ds.read_strings();
      if (!out.labels.empty() && names.size() != out.labels.size())
        throw FormatError("'" + path_ + "': /variants/" + name +
                          " must have shape (V = " + std::to_string(out.labels.size()) + ")");
      out.parameters.push_back({name, {}, "", std::move(names)});
      continue;
    }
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
