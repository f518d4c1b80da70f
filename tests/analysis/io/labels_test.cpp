// Tests of the labelled layout of format version 2 (analysis/src/io/labels.cpp): dimension
// scales on every axis, descriptions, the variants' coordinates, the factorial grid, the base
// parameters (the rows the study builds), the layering rule of io/ (it includes nothing of
// configuration), finish() refusing an unlabelled dataset, and reading a version-1 file written by
// drivepop before version 2 (tests/analysis/io/data/v1_sweep_r1.h5, from v1_sweep_r1.toml).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/config/param.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/study/study.hpp"

using namespace drivepop::analysis;
namespace engine = drivepop::engine;
namespace fs = std::filesystem;

namespace {

class LabelsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_labels_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::vector<engine::Driver> drivers(std::size_t n) {
  std::vector<engine::Driver> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i].k_y = 1.0 + static_cast<double>(i);
  return out;
}

// A 2 x 3 factorial grid (last axis fastest), as a sweep writes it.
Variants grid_variants() {
  Variants v;
  v.parameters = {{"vehicle.gain_scale", {1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3}, "1"},
                  {"gust.ms_deg2", {1.0, 2.0, 4.0, 1.0, 2.0, 4.0}, "deg^2"}};
  for (std::size_t i = 0; i < 6; ++i) v.labels.push_back("v" + std::to_string(i));
  return v;
}

const char* kSweepConfig = R"(seed = 5
[simulation]
dt_s = 0.02
replicates = 2
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.001, 0.002]
[[sweep.axis]]
parameter = "gust.ms_deg2"
values = [1.0, 2.0, 4.0]
)";

Config sweep_config() {
  return parse_config(kSweepConfig, "kSweepConfig");
}

// The header a sweep of kSweepConfig writes: the study builds the rows of its base parameters.
ResultsHeader sweep_header() {
  return study::results_header(sweep_config(), "test");
}

// Writes V = 6 (the grid), N = 5, R = 2, with the sweep's /variants attributes; extra(w) may
// add datasets before finish().
void write_grid(const std::string& path, const std::function<void(ResultsWriter&)>& extra = {},
                const std::string& combine = "factorial") {
  ResultsWriter w(path, sweep_header());
  w.write_drivers(drivers(5));
  w.write_variants(grid_variants());
  h5::Group vg = w.file().root().open_group("variants");
  vg.set_attribute("axes", "vehicle.gain_scale,gust.ms_deg2");
  vg.set_attribute("combine", combine);
  w.create_runs(6, 5, 2);
  Summary s;
  for (SummaryColumn* c :
       {&s.stable_fraction, &s.diverged_fraction, &s.sdlp_p50, &s.sdlp_p95, &s.lane_exceed_prob})
    for (std::size_t v = 0; v < 6; ++v) c->value.push_back(0.1 * static_cast<double>(v));
  w.write_summary(s);
  if (extra) extra(w);
  w.finish();
}

std::vector<std::string> dims_of(const h5::File& f, const std::string& path) {
  return f.root().open_dataset(path).dimension_names();
}

using Names = std::vector<std::string>;

}  // namespace

TEST_F(LabelsTest, EveryDatasetOfTheLabelledGroupsHasADescriptionAndAScalePerAxis) {
  const std::string path = file("grid.h5");
  write_grid(path, [](ResultsWriter& w) {  // what a sweep adds through file()
    std::vector<std::int64_t> counts(6, 10);
    w.file().root().open_group("summary").write("sdlp_runs", std::span<const std::int64_t>(counts));
  });
  const h5::File f = h5::File::open(path);
  std::size_t checked = 0;
  for (const char* group : {"drivers", "variants", "runs", "summary"}) {
    const h5::Group g = f.root().open_group(group);
    for (const std::string& name : g.children()) {
      const h5::Dataset ds = g.open_dataset(name);
      SCOPED_TRACE(ds.path());
      EXPECT_TRUE(ds.has_attribute("description"));
      if (!ds.is_scale()) {  // a scale is its own dimension
        for (const std::string& d : ds.dimension_names()) EXPECT_FALSE(d.empty());
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 40u);
  EXPECT_EQ(dims_of(f, "/runs/sdlp"), (Names{"variant", "driver", "replicate"}));
  EXPECT_EQ(dims_of(f, "/runs/diverged"), (Names{"variant", "driver", "replicate"}));
  EXPECT_EQ(dims_of(f, "/runs/label"), (Names{"variant"}));
  EXPECT_EQ(dims_of(f, "/summary/stable_fraction"), (Names{"variant"}));
  EXPECT_EQ(dims_of(f, "/summary/sdlp_runs"), (Names{"variant"}));
  EXPECT_EQ(dims_of(f, "/drivers/k_y"), (Names{"driver"}));
  EXPECT_EQ(dims_of(f, "/variants/gust.ms_deg2"), (Names{"variant"}));
  EXPECT_EQ(f.root().open_dataset("/summary/sdlp_runs").string_attribute("description"),
            "non-diverged runs the SDLP percentiles are over");
  // The scales hold the indices 0..n-1.
  EXPECT_EQ(f.root().read<std::int64_t>("runs/replicate").data, (std::vector<std::int64_t>{0, 1}));
  EXPECT_EQ(f.root().read<std::int64_t>("drivers/driver").data,
            (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(f.root().read<std::int64_t>("summary/variant").data.size(), 6u);
  EXPECT_TRUE(f.root().open_dataset("runs/variant").is_scale());
}

TEST_F(LabelsTest, TheVariantsCoordinatesAndTheFactorialGridSitBesideTheData) {
  const std::string path = file("grid.h5");
  write_grid(path);
  const h5::File f = h5::File::open(path);
  for (const char* g : {"runs", "summary"}) {
    SCOPED_TRACE(g);
    const h5::Group group = f.root().open_group(g);
    EXPECT_EQ(group.read<double>("gust.ms_deg2").data, grid_variants().parameters[1].values);
    EXPECT_EQ(group.open_dataset("gust.ms_deg2").units(), "deg^2");
    EXPECT_EQ(group.read_strings("label"), grid_variants().labels);
    EXPECT_EQ(group.string_attribute("grid_axes"), "vehicle.gain_scale,gust.ms_deg2");
    EXPECT_EQ(group.int_array_attribute("grid_shape"), (std::vector<std::int64_t>{2, 3}));
  }
  EXPECT_EQ(f.root().open_dataset("summary/sdlp_p95").string_attribute("coordinates"),
            "label vehicle.gain_scale gust.ms_deg2");
  EXPECT_EQ(f.root().open_group("variants").int_array_attribute("grid_shape"),
            (std::vector<std::int64_t>{2, 3}));
}

TEST_F(LabelsTest, AZippedSweepHasNoGridAndAFactorialOneMustBeAGrid) {
  const std::string zip = file("zip.h5");
  write_grid(zip, {}, "zip");
  {
    const h5::File f = h5::File::open(zip);
    EXPECT_FALSE(f.root().open_group("summary").has_attribute("grid_shape"));
    EXPECT_TRUE(f.root().exists("summary/gust.ms_deg2"));  // still a coordinate along variant
  }
  // Axis values out of row-major order are not the grid the attributes claim.
  const std::string bad = file("bad.h5");
  ResultsWriter w(bad, sweep_header());
  Variants v = grid_variants();
  std::swap(v.parameters[1].values[0], v.parameters[1].values[3]);
  std::swap(v.parameters[0].values[0], v.parameters[0].values[3]);
  w.write_variants(v);
  h5::Group vg = w.file().root().open_group("variants");
  vg.set_attribute("axes", "vehicle.gain_scale,gust.ms_deg2");
  vg.set_attribute("combine", "factorial");
  try {
    w.finish();
    FAIL() << "a factorial sweep whose variants are not its grid must be refused";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("complete grid"), std::string::npos) << e.what();
  }
}

TEST_F(LabelsTest, FinishRefusesADatasetWithoutDescriptionOrScale) {
  const std::string path = file("bad.h5");
  try {
    write_grid(path, [](ResultsWriter& w) {
      const std::vector<double> x(6, 1.0);
      w.file().root().open_group("summary").write("undocumented", std::span<const double>(x));
      w.file().root().open_group("runs").write("odd_shape", std::span<const double>(x), {2, 3});
    });
    FAIL() << "finish() must refuse unlabelled datasets";
  } catch (const std::logic_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/summary/undocumented: no description"), std::string::npos) << what;
    EXPECT_NE(what.find("/runs/odd_shape: axis 0 has no dimension scale"), std::string::npos)
        << what;
  }
  const h5::File f = h5::File::open(path);  // in place: left as it is, marked incomplete
  EXPECT_EQ(f.root().attribute<std::int64_t>("complete"), 0);
}

TEST_F(LabelsTest, AnInterruptedSweepsRunsAreLabelledToo) {
  const std::string path = file("part.h5");
  {
    ResultsWriter w(path, sweep_header());
    w.write_drivers(drivers(5));
    w.write_variants(grid_variants());
    w.create_runs(6, 5, 2);
  }  // destroyed unfinished: complete = 0
  const h5::File f = h5::File::open(path);
  EXPECT_EQ(f.root().attribute<std::int64_t>("complete"), 0);
  EXPECT_EQ(dims_of(f, "/runs/samples"), (Names{"variant", "driver", "replicate"}));
  EXPECT_EQ(dims_of(f, "/drivers/tau"), (Names{"driver"}));
  EXPECT_EQ(dims_of(f, "/variants/label"), (Names{"variant"}));
}

TEST_F(LabelsTest, BaseParametersAreNumericRootAttributesAndSweptKeysAreNot) {
  const std::string path = file("grid.h5");
  write_grid(path);
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  EXPECT_EQ(root.attribute<double>("simulation.dt_s"), 0.02);          // from the config text
  EXPECT_EQ(root.attribute<double>("vehicle.speed_ft_per_s"), 80.67);  // its default
  EXPECT_EQ(root.attribute<std::int64_t>("simulation.replicates"), 2);
  EXPECT_FALSE(root.has_attribute("vehicle.gain_scale")) << "swept: its values are in /variants";
  EXPECT_FALSE(root.has_attribute("gust.ms_deg2"));
  EXPECT_FALSE(root.has_attribute("vehicle.mass_kg")) << "a key of another vehicle model";
  EXPECT_FALSE(root.has_attribute("gust.ms_ft2_per_s4")) << "the mean square of another entry";
}

// The rows are the study's values: each one is the configuration's value of its key (read through
// the key's handle), with the key's units, and the file holds each row as given.
TEST_F(LabelsTest, TheRowsWrittenAreTheStudysValues) {
  const Config cfg = sweep_config();
  const std::vector<ParameterRow> rows = study::base_parameters(cfg);
  ASSERT_FALSE(rows.empty());
  const std::string path = file("grid.h5");
  write_grid(path);
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  for (const ParameterRow& row : rows) {
    SCOPED_TRACE(row.key);
    if (row.key == "simulation.replicates") {
      EXPECT_EQ(std::get<std::int64_t>(row.value), cfg.replicates);
      EXPECT_EQ(root.attribute<std::int64_t>(row.key), cfg.replicates);
      continue;
    }
    const std::optional<Param> p = find_param(row.key);
    ASSERT_TRUE(p.has_value());
    EXPECT_EQ(std::get<double>(row.value), p->get(cfg));
    EXPECT_EQ(row.units, p->units());
    EXPECT_EQ(root.attribute<double>(row.key), p->get(cfg));
  }
  EXPECT_EQ(rows.back().key, "simulation.replicates");
  // Set a value in the configuration: its row follows (the rows are not defaults).
  Config changed = cfg;
  resolve_param("simulation.dt_s").set(changed, 0.005);
  bool seen = false;
  for (const ParameterRow& row : study::base_parameters(changed))
    if (row.key == "simulation.dt_s") seen = std::get<double>(row.value) == 0.005;
  EXPECT_TRUE(seen);
}

// io/ writes the rows it is handed and knows nothing of configuration: no file of the io room
// includes a header of config/ (or any other room of analysis/ but io/ itself).
TEST(IoLayering, IoIncludesNothingOfConfiguration) {
  const fs::path src = DRIVEPOP_SOURCE_DIR;
  std::size_t files = 0;
  for (const fs::path& dir : std::vector<fs::path>{src / "analysis/src/io",
                                                   src / "analysis/include/drivepop/analysis/io"}) {
    ASSERT_TRUE(fs::is_directory(dir)) << dir;
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      if (!entry.is_regular_file()) continue;
      ++files;
      std::ifstream in(entry.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        if (line.find("#include") == std::string::npos) continue;
        const std::string where = entry.path().string() + ":" + std::to_string(n) + ": " + line;
        EXPECT_EQ(line.find("config/"), std::string::npos) << where;
        const std::size_t a = line.find("drivepop/analysis/");
        if (a != std::string::npos) {
          EXPECT_EQ(line.compare(a, 21, "drivepop/analysis/io/"), 0) << where;
        }
      }
    }
  }
  EXPECT_GT(files, 10u);  // the scan saw the room (labels.cpp, results_writer.cpp, ...)
}

TEST_F(LabelsTest, AVersion1FileIsStillRead) {
  const std::string path = std::string(DRIVEPOP_TEST_DATA_DIR) + "/io/data/v1_sweep_r1.h5";
  const ResultsReader reader(path);
  EXPECT_EQ(reader.info().format_version, 1);
  EXPECT_TRUE(reader.info().complete);
  const RunsData runs = reader.runs();
  EXPECT_EQ(runs.variants, 6u);  // 2 gains x 3 gusts of v1_sweep_r1.toml
  EXPECT_EQ(runs.drivers, 4u);
  EXPECT_EQ(runs.replicates, 1u);
  // Independently: the raw (V, N) dataset of version 1, cell by cell.
  const h5::Array<double> sdlp = reader.file().root().read<double>("runs/sdlp");
  ASSERT_EQ(sdlp.dims, (std::vector<hsize_t>{6, 4}));
  for (std::size_t v = 0; v < 6; ++v)
    for (std::size_t n = 0; n < 4; ++n) EXPECT_EQ(runs.at(v, n).sdlp, sdlp.data[v * 4 + n]);
  // Its srr counted reversals of the raw steering: read as srr_unfiltered; the filtered srr
  // (and the measures added since) are unknown, NaN.
  const h5::Array<double> srr = reader.file().root().read<double>("runs/srr");
  for (std::size_t v = 0; v < 6; ++v)
    for (std::size_t n = 0; n < 4; ++n) {
      EXPECT_EQ(runs.at(v, n).srr_unfiltered, srr.data[v * 4 + n]);
      EXPECT_TRUE(std::isnan(runs.at(v, n).srr));
      EXPECT_TRUE(std::isnan(runs.at(v, n).tlc_p50));
    }
  const Variants variants = reader.variants();
  ASSERT_EQ(variants.parameters.size(), 2u);
  EXPECT_EQ(variants.parameters[0].name, "gust.ms_deg2");  // name order
  EXPECT_EQ(variants.parameters[0].values, (std::vector<double>{1, 2, 4, 1, 2, 4}));
  EXPECT_EQ(variants.parameters[1].values,
            (std::vector<double>{0.0009, 0.0009, 0.0009, 0.0018, 0.0018, 0.0018}));
  EXPECT_EQ(reader.summary().stable_fraction.value.size(), 6u);
  EXPECT_EQ(read_drivers_file(path).drivers.size(), 4u);
}

TEST_F(LabelsTest, AVersion2FileReadsBackWithoutItsScalesAsParameters) {
  const std::string path = file("grid.h5");
  write_grid(path);
  const ResultsReader reader(path);
  EXPECT_EQ(reader.info().format_version, 2);
  const Variants v = reader.variants();
  ASSERT_EQ(v.parameters.size(), 2u) << "the `variant` scale is not a parameter";
  EXPECT_EQ(reader.runs().replicates, 2u);
  EXPECT_EQ(reader.drivers().size(), 5u);
}
