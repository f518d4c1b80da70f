// Tests of the results file (analysis/src/io/results_writer.cpp, results_reader.cpp): layout of
// docs/guide/results-format.md, round trips, units, the complete flag, atomic output, format
// checks, and that h5py and h5dump read what we write.

#include "drivepop/analysis/io/results.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "drivepop/engine/measure_catalogue.hpp"

using namespace drivepop::analysis;
namespace engine = drivepop::engine;
namespace fs = std::filesystem;

namespace {

class ResultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("drivepop_results_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::vector<engine::Driver> make_drivers(std::size_t n) {
  std::vector<engine::Driver> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = static_cast<double>(i);
    d[i] = engine::Driver{1.0 + x, 0.5 + 0.1 * x, 0.2 * x, 0.1 * x, 0.5, 4.0 + x, 0.25 * x};
  }
  return d;
}

engine::RunMeasures make_measures(std::size_t v, std::size_t n, std::size_t r) {
  const double base =
      1000.0 * static_cast<double>(v) + 10.0 * static_cast<double>(n) + static_cast<double>(r);
  engine::RunMeasures m;
  m.ms_steer = base + 0.1;
  m.ms_steer_lp = base + 0.2;
  m.ms_steer_hp = base + 0.3;
  m.ms_delta_l = base + 0.4;
  m.ms_delta_h = base + 0.5;
  m.ms_lat = base + 0.6;
  m.ms_yaw = base + 0.7;
  m.sdlp = base + 0.8;
  m.mean_lat = -base;
  m.max_abs_lat = base + 0.9;
  m.lane_exceed_frac = 0.01;
  m.srr = 12.5;
  m.srr_unfiltered = 30.25;
  m.tlc_p50 = 4.0625;
  m.tlc_p05 = base > 1.0 ? 0.0 : std::numeric_limits<double>::infinity();
  m.tlc_below_1s_frac = 0.125;
  m.lane_departures = 2.0;
  m.lane_departure_mean_s = 0.75;
  m.samples = 25000;
  if (n == 1) {  // a diverged run: measures stay NaN
    m = engine::RunMeasures{};
    m.diverged = true;
    m.diverged_at_s = 3.25;
    m.samples = 0;
  }
  return m;
}

ResultsHeader make_header() {
  return ResultsHeader{42u, "seed = 42\n[simulation]\ndt_s = 0.01\n", "drivepop sweep study.toml"};
}

Variants make_variants() {
  return Variants{{{"vehicle.speed_ft_per_s", {60.0, 80.67, 100.0}, "ft/s"},
                   {"vehicle.gain_scale", {0.1, 0.1, 0.2}, ""}},
                  {"slow", "thesis", "fast"}};
}

Summary make_summary(std::size_t v) {
  Summary s;
  for (SummaryColumn* c :
       {&s.stable_fraction, &s.diverged_fraction, &s.sdlp_p50, &s.sdlp_p95, &s.lane_exceed_prob})
    c->value.assign(v, 0.5);
  s.stable_fraction.ci_low.assign(v, 0.4);
  s.stable_fraction.ci_high.assign(v, 0.6);
  return s;
}

// Writes a complete results file: V = 3, N = 4, R replicates, blocks of two drivers.
void write_results(const std::string& path, std::size_t R,
                   ResultsWriter::Mode mode = ResultsWriter::Mode::in_place) {
  const std::size_t V = 3, N = 4;
  ResultsWriter w(path, make_header(), mode);
  w.write_drivers(make_drivers(N));
  w.write_variants(make_variants());
  w.create_runs(V, N, R);
  for (std::size_t v = 0; v < V; ++v)
    for (std::size_t d0 = 0; d0 < N; d0 += 2) {
      std::vector<engine::RunMeasures> m;
      std::vector<LinearStabilityRow> lin;
      for (std::size_t n = d0; n < d0 + 2; ++n) {
        for (std::size_t r = 0; r < R; ++r) m.push_back(make_measures(v, n, r));
        lin.push_back({-0.1 * static_cast<double>(n + 1), 0.3, 2.0 + static_cast<double>(v)});
      }
      w.write_runs(RunBlock{v, d0, d0 + 2, 0, R}, m, lin);
    }
  w.write_summary(make_summary(V));
  w.finish();
}

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

void expect_same_measures(const engine::RunMeasures& a, const engine::RunMeasures& b) {
  EXPECT_TRUE(same(a.ms_steer, b.ms_steer));
  EXPECT_TRUE(same(a.ms_steer_lp, b.ms_steer_lp));
  EXPECT_TRUE(same(a.ms_steer_hp, b.ms_steer_hp));
  EXPECT_TRUE(same(a.ms_delta_l, b.ms_delta_l));
  EXPECT_TRUE(same(a.ms_delta_h, b.ms_delta_h));
  EXPECT_TRUE(same(a.ms_lat, b.ms_lat));
  EXPECT_TRUE(same(a.ms_yaw, b.ms_yaw));
  EXPECT_TRUE(same(a.sdlp, b.sdlp));
  EXPECT_TRUE(same(a.mean_lat, b.mean_lat));
  EXPECT_TRUE(same(a.max_abs_lat, b.max_abs_lat));
  EXPECT_TRUE(same(a.lane_exceed_frac, b.lane_exceed_frac));
  EXPECT_TRUE(same(a.srr, b.srr));
  EXPECT_TRUE(same(a.srr_unfiltered, b.srr_unfiltered));
  EXPECT_TRUE(same(a.tlc_p50, b.tlc_p50));
  EXPECT_TRUE(same(a.tlc_p05, b.tlc_p05));
  EXPECT_TRUE(same(a.tlc_below_1s_frac, b.tlc_below_1s_frac));
  EXPECT_TRUE(same(a.lane_departures, b.lane_departures));
  EXPECT_TRUE(same(a.lane_departure_mean_s, b.lane_departure_mean_s));
  EXPECT_EQ(a.diverged, b.diverged);
  EXPECT_TRUE(same(a.diverged_at_s, b.diverged_at_s));
  EXPECT_EQ(a.samples, b.samples);
}

// First interpreter on the machine that can import h5py and numpy, or "".
std::string python_with_h5py() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import h5py, numpy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

// ---- layout and round trip ----------------------------------------------------------------

TEST_F(ResultsTest, RootAttributesFollowTheContract) {
  const std::string path = file("r.h5");
  write_results(path, 1);
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  EXPECT_EQ(root.string_attribute("format"), "drivepop.results");
  EXPECT_EQ(root.attribute<std::int64_t>("format_version"), 2);
  EXPECT_EQ(root.string_attribute("software_version"), software_version());
  EXPECT_NE(software_version(), "unknown") << "DRIVEPOP_VERSION must reach the library";
  EXPECT_EQ(root.attribute<std::uint64_t>("seed"), 42u);
  EXPECT_EQ(root.string_attribute("config"), make_header().config_text);
  EXPECT_EQ(root.string_attribute("command"), "drivepop sweep study.toml");
  const std::string created = root.string_attribute("created_utc");
  EXPECT_EQ(created.size(), 20u) << created;  // 2024-05-01T12:34:56Z
  EXPECT_EQ(created.back(), 'Z');
  EXPECT_EQ(root.attribute<std::int64_t>("complete"), 1);
  EXPECT_EQ(root.children(), (std::vector<std::string>{"drivers", "runs", "summary", "variants"}));
}

TEST_F(ResultsTest, EveryDatasetWithUnitsCarriesThem) {
  const std::string path = file("r.h5");
  write_results(path, 1);
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c)
    EXPECT_EQ(root.open_dataset("drivers/" + std::string(engine::kDriverColumns[c])).units(),
              engine::kDriverUnits[c]);
  const std::vector<std::pair<std::string, std::string>> runs = {{"ms_steer", "deg^2"},
                                                                 {"ms_steer_lp", "deg^2"},
                                                                 {"ms_steer_hp", "deg^2"},
                                                                 {"ms_delta_l", "deg^2"},
                                                                 {"ms_delta_h", "deg^2"},
                                                                 {"ms_lat", "ft^2"},
                                                                 {"ms_yaw", "deg^2"},
                                                                 {"sdlp", "ft"},
                                                                 {"mean_lat", "ft"},
                                                                 {"max_abs_lat", "ft"},
                                                                 {"lane_exceed_frac", "1"},
                                                                 {"srr", "1/min"},
                                                                 {"srr_unfiltered", "1/min"},
                                                                 {"tlc_p50", "s"},
                                                                 {"tlc_p05", "s"},
                                                                 {"tlc_below_1s_frac", "1"},
                                                                 {"lane_departures", "1"},
                                                                 {"lane_departure_mean_s", "s"},
                                                                 {"diverged_at_s", "s"},
                                                                 {"lin_max_real", "1/s"},
                                                                 {"lin_damping", "1"},
                                                                 {"lin_freq", "rad/s"}};
  for (const auto& [name, units] : runs) {
    const h5::Dataset d = root.open_dataset("runs/" + name);
    EXPECT_EQ(d.units(), units) << name;
    EXPECT_EQ(d.dims(), (std::vector<hsize_t>{3, 4, 1})) << name;  // R = 1 keeps its axis
  }
  EXPECT_EQ(root.open_dataset("runs/diverged").dims(), (std::vector<hsize_t>{3, 4, 1}));
  // Both reversal rates state their pre-filter and gap.
  for (const char* name : {"runs/srr", "runs/srr_unfiltered"}) {
    const h5::Dataset d = root.open_dataset(name);
    ASSERT_TRUE(d.has_attribute("filter") && d.has_attribute("gap")) << name;
    EXPECT_NE(d.string_attribute("gap").find("reversal_gap_deg"), std::string::npos);
  }
  EXPECT_NE(root.open_dataset("runs/srr").string_attribute("filter").find("Butterworth"),
            std::string::npos);
  EXPECT_EQ(root.open_dataset("runs/srr_unfiltered").string_attribute("filter"), "none");
  EXPECT_EQ(root.open_dataset("variants/vehicle.speed_ft_per_s").units(), "ft/s");
  EXPECT_FALSE(root.open_dataset("variants/vehicle.gain_scale").has_attribute("units"));
  EXPECT_EQ(root.open_dataset("summary/sdlp_p95").units(), "ft");
  EXPECT_EQ(root.open_dataset("summary/stable_fraction_ci_low").units(), "1");
  EXPECT_FALSE(root.exists("summary/sdlp_p50_ci_low")) << "not given, not written";
}

// The float64 columns of /runs are the engine's catalogue of measures, each with its units and
// description as written, and the results-format reference lists the same columns with the
// same units in the same order (docs/guide/results-format.md, "/runs").
TEST_F(ResultsTest, RunsColumnsAreTheCatalogueAndTheDocumentedOnes) {
  std::vector<std::pair<std::string_view, std::string_view>> catalogue;
  const std::string path = file("r.h5");
  write_results(path, 1);
  const h5::File f = h5::File::open(path);
  const h5::Group runs = f.root().open_group("runs");
  auto check = [&](const auto& table) {
    for (const auto& field : table) {
      catalogue.emplace_back(field.name, field.units);
      const h5::Dataset d = runs.open_dataset(field.name);
      EXPECT_EQ(d.units(), field.units) << field.name;
      EXPECT_EQ(d.string_attribute("description"), field.description) << field.name;
      EXPECT_EQ(d.has_attribute("filter"), !field.filter.empty()) << field.name;
      if (!field.gap.empty()) {
        EXPECT_EQ(d.string_attribute("gap"), field.gap) << field.name;
      }
    }
  };
  check(engine::kRunMeasureFields);
  check(engine::kLinearStabilityFields);
  std::ifstream doc(std::string(DRIVEPOP_SOURCE_DIR) + "/docs/guide/results-format.md");
  ASSERT_TRUE(doc) << "docs/guide/results-format.md";
  std::vector<std::pair<std::string, std::string>> documented;
  bool in_runs = false;
  for (std::string line; std::getline(doc, line);) {
    if (line.rfind("## ", 0) == 0 || line.rfind("### ", 0) == 0)
      in_runs = line.find("`/runs`") != std::string::npos;
    // | `name` | float64 | `units` | meaning |
    if (!in_runs || line.find("| float64 |") == std::string::npos) continue;
    const auto a = line.find('`'), b = line.find('`', a + 1);
    const auto c = line.find('`', line.find("| float64 |")), d = line.find('`', c + 1);
    documented.emplace_back(line.substr(a + 1, b - a - 1), line.substr(c + 1, d - c - 1));
  }
  ASSERT_EQ(documented.size(), catalogue.size());
  for (std::size_t i = 0; i < catalogue.size(); ++i) {
    EXPECT_EQ(documented[i].first, catalogue[i].first);
    EXPECT_EQ(documented[i].second, catalogue[i].second) << documented[i].first;
  }
}

TEST_F(ResultsTest, ReaderReadsBackDriversVariantsRunsAndSummary) {
  for (std::size_t R : {std::size_t{1}, std::size_t{3}}) {
    const std::string path = file("r" + std::to_string(R) + ".h5");
    write_results(path, R);
    const ResultsReader reader(path);
    EXPECT_TRUE(reader.info().complete);
    EXPECT_EQ(reader.info().seed, 42u);
    EXPECT_EQ(reader.info().command, "drivepop sweep study.toml");
    EXPECT_TRUE(reader.has_drivers() && reader.has_variants() && reader.has_runs() &&
                reader.has_summary());

    const auto drivers = reader.drivers();
    const auto expected = make_drivers(4);
    ASSERT_EQ(drivers.size(), expected.size());
    for (std::size_t i = 0; i < drivers.size(); ++i)
      for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c)
        EXPECT_EQ(engine::driver_field(drivers[i], c), engine::driver_field(expected[i], c));

    const Variants v = reader.variants();
    EXPECT_EQ(v.labels, make_variants().labels);
    ASSERT_EQ(v.parameters.size(), 2u);
    EXPECT_EQ(v.parameters[1].name, "vehicle.speed_ft_per_s");  // name order
    EXPECT_EQ(v.parameters[1].values, (std::vector<double>{60.0, 80.67, 100.0}));
    EXPECT_EQ(v.parameters[1].units, "ft/s");

    const RunsData runs = reader.runs();
    EXPECT_EQ(runs.variants, 3u);
    EXPECT_EQ(runs.drivers, 4u);
    EXPECT_EQ(runs.replicates, R);
    const std::vector<hsize_t> shape = {3, 4, R};
    EXPECT_EQ(reader.file().root().open_dataset("runs/sdlp").dims(), shape);
    EXPECT_EQ(reader.file().root().open_dataset("runs/lin_freq").dims(), shape);
    for (std::size_t vi = 0; vi < 3; ++vi)
      for (std::size_t n = 0; n < 4; ++n)
        for (std::size_t r = 0; r < R; ++r) {
          SCOPED_TRACE(testing::Message() << "v=" << vi << " n=" << n << " r=" << r);
          expect_same_measures(runs.at(vi, n, r), make_measures(vi, n, r));
          const LinearStabilityRow& lin = runs.linear[runs.index(vi, n, r)];
          EXPECT_EQ(lin.max_real, -0.1 * static_cast<double>(n + 1));
          EXPECT_EQ(lin.damping, 0.3);
          EXPECT_EQ(lin.freq_rad_per_s, 2.0 + static_cast<double>(vi));
        }
    EXPECT_TRUE(runs.at(0, 1).diverged);

    const Summary s = reader.summary();
    EXPECT_EQ(s.sdlp_p50.value, std::vector<double>(3, 0.5));
    EXPECT_EQ(s.stable_fraction.ci_high, std::vector<double>(3, 0.6));
    EXPECT_TRUE(s.sdlp_p50.ci_low.empty());
  }
}

TEST_F(ResultsTest, LargeRunsDatasetsAreCompressed) {
  const std::string path = file("big.h5");
  ResultsWriter w(path, make_header());
  w.create_runs(4, 2000, 1);
  w.finish();
  const h5::File f = h5::File::open(path);
  const h5::Dataset d = f.root().open_dataset("runs/sdlp");
  EXPECT_TRUE(d.is_chunked());
  EXPECT_TRUE(d.has_filter(H5Z_FILTER_DEFLATE));
  EXPECT_LT(fs::file_size(path), 4u * 2000u * 8u) << "unwritten NaN cells must cost nothing";
}

// ---- the complete flag and interrupted sweeps ---------------------------------------------

TEST_F(ResultsTest, InterruptedInPlaceSweepLeavesReadableFileWithCompleteZero) {
  const std::string path = file("sweep.h5");
  {
    ResultsWriter w(path, make_header());
    w.write_drivers(make_drivers(4));
    w.create_runs(2, 4, 1);
    const std::vector<engine::RunMeasures> m = {make_measures(0, 0, 0), make_measures(0, 1, 0)};
    w.write_runs(RunBlock{0, 0, 2}, m);
    {
      const h5::File during = h5::File::open(path);  // shares the open file
      EXPECT_EQ(during.root().attribute<std::int64_t>("complete"), 0);
    }
    // no finish(): the sweep is interrupted
  }
  const ResultsReader reader(path);
  EXPECT_FALSE(reader.info().complete);
  const RunsData runs = reader.runs();
  expect_same_measures(runs.at(0, 0), make_measures(0, 0, 0));
  EXPECT_TRUE(runs.at(0, 1).diverged);
  EXPECT_TRUE(std::isnan(runs.at(1, 3).sdlp));
  EXPECT_FALSE(runs.at(1, 3).diverged);
  EXPECT_EQ(runs.at(1, 3).samples, -1) << "unwritten cells are marked";
  EXPECT_TRUE(std::isnan(runs.linear[runs.index(0, 0)].max_real)) << "no linear rows given";
}

// ---- atomic output ------------------------------------------------------------------------

TEST_F(ResultsTest, AtomicWriterRenamesOnFinishOnly) {
  const std::string path = file("atomic.h5");
  write_results(path, 1, ResultsWriter::Mode::atomic);
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(part_path(path)));
  EXPECT_TRUE(ResultsReader(path).info().complete);
}

TEST_F(ResultsTest, AtomicWriterLeavesNothingOnException) {
  const std::string path = file("atomic.h5");
  std::ofstream(path) << "previous results";  // an older file under the name is kept intact
  EXPECT_THROW(
      {
        ResultsWriter w(path, make_header(), ResultsWriter::Mode::atomic);
        EXPECT_EQ(w.writing_path(), path + ".part");
        EXPECT_TRUE(fs::exists(path + ".part"));
        w.write_drivers(make_drivers(3));
        w.create_runs(1, 3, 1);
        w.write_runs(RunBlock{5, 0, 1}, std::vector<engine::RunMeasures>(1));  // bad variant
      },
      std::invalid_argument);
  EXPECT_FALSE(fs::exists(path + ".part"));
  EXPECT_EQ(slurp(path), "previous results");
}

TEST_F(ResultsTest, WriteAtomicallyRemovesThePartFileWhenTheBodyThrows) {
  const std::string path = file("x.h5");
  EXPECT_THROW(write_atomically(path,
                                [](const std::string& part) {
                                  h5::File f = h5::File::create(part);
                                  f.root().write_scalar("x", 1.0);
                                  f.root().write_scalar("x", 2.0);  // throws h5::Error
                                }),
               h5::Error);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".part"));
  write_atomically(path, [](const std::string& part) { h5::File::create(part).close(); });
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".part"));
}

// ---- drivers file -------------------------------------------------------------------------

TEST_F(ResultsTest, DriversFileRoundTripsAndIsRefusedAsResults) {
  const std::string path = file("drivers.h5");
  const auto drivers = make_drivers(7);
  write_drivers_file(path, drivers, 7u, "seed = 7\n");
  EXPECT_FALSE(fs::exists(path + ".part"));
  const DriversFile back = read_drivers_file(path);
  EXPECT_EQ(back.info.format, "drivepop.drivers");
  EXPECT_EQ(back.info.format_version, 1);
  EXPECT_EQ(back.info.seed, 7u);
  EXPECT_EQ(back.info.config_text, "seed = 7\n");
  EXPECT_TRUE(back.info.complete);
  ASSERT_EQ(back.drivers.size(), 7u);
  EXPECT_EQ(back.drivers[6].ms_delta_h, drivers[6].ms_delta_h);
  EXPECT_EQ(back.drivers[3].k_psi, drivers[3].k_psi);
  {
    const h5::File f = h5::File::open(path);
    EXPECT_EQ(f.root().open_dataset("drivers/k_y").units(), "deg/ft");
    EXPECT_EQ(f.root().children(), std::vector<std::string>{"drivers"});
  }
  try {
    ResultsReader reader(path);
    FAIL() << "a drivers file must not pass as results";
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("drivepop.drivers"), std::string::npos) << what;
    EXPECT_NE(what.find("expected 'drivepop.results'"), std::string::npos) << what;
  }
  // The /drivers of a results file are read by read_drivers_file as well.
  const std::string results = file("r.h5");
  write_results(results, 1);
  EXPECT_EQ(read_drivers_file(results).drivers.size(), 4u);
}

// ---- format checks ------------------------------------------------------------------------

TEST_F(ResultsTest, ReaderRefusesAnotherVersion) {
  const std::string path = file("v3.h5");
  write_results(path, 1);
  {
    h5::File f = h5::File::open(path, h5::Access::read_write);
    f.root().set_attribute("format_version", std::int64_t{3});
  }
  try {
    ResultsReader reader(path);
    FAIL() << "version 3 must be refused";
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("format_version 3 is not supported"), std::string::npos) << what;
    EXPECT_NE(what.find("reads versions 1 and 2"), std::string::npos) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
  }
}

TEST_F(ResultsTest, ReaderRefusesFilesThatAreNotDrivepopFiles) {
  const std::string plain = file("plain.h5");
  h5::File::create(plain).close();
  try {
    ResultsReader reader(plain);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("no 'format' attribute"), std::string::npos) << e.what();
  }
  const std::string other = file("other.h5");
  {
    h5::File f = h5::File::create(other);
    f.root().set_attribute("format", "openmc.statepoint");
    f.root().set_attribute("format_version", std::int64_t{1});
  }
  EXPECT_THROW(ResultsReader{other}, FormatError);
  EXPECT_THROW(read_drivers_file(other), FormatError);
  const std::string csv = file("drivers.csv");
  std::ofstream(csv) << "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n";
  EXPECT_THROW(ResultsReader{csv}, h5::Error);
  EXPECT_THROW(ResultsReader{file("missing.h5")}, h5::Error);
}

// ---- argument checks ----------------------------------------------------------------------

TEST_F(ResultsTest, WriterChecksShapesAndRanges) {
  ResultsWriter w(file("args.h5"), make_header());
  w.write_drivers(make_drivers(4));
  EXPECT_THROW(w.create_runs(2, 5, 1), std::invalid_argument);  // N != drivers
  EXPECT_THROW(w.create_runs(2, 4, 0), std::invalid_argument);
  w.create_runs(2, 4, 2);
  EXPECT_THROW(w.create_runs(2, 4, 2), std::logic_error);
  const std::vector<engine::RunMeasures> two(2);
  EXPECT_THROW(w.write_runs(RunBlock{0, 3, 5, 0, 1}, two), std::invalid_argument);
  EXPECT_THROW(w.write_runs(RunBlock{0, 0, 2, 0, 2}, two), std::invalid_argument);  // needs 4
  EXPECT_THROW(w.write_runs(RunBlock{0, 0, 2, 1, 3}, two), std::invalid_argument);
  const std::vector<LinearStabilityRow> lin(3);
  EXPECT_THROW(w.write_runs(RunBlock{0, 0, 2, 0, 1}, two, lin), std::invalid_argument);
  EXPECT_NO_THROW(w.write_runs(RunBlock{1, 2, 4, 1, 2}, two));
  Variants v = make_variants();  // V = 3 != 2
  EXPECT_THROW(w.write_variants(v), std::invalid_argument);
  v = Variants{{{"a/b", {1, 2}, ""}}, {"x", "y"}};
  EXPECT_THROW(w.write_variants(v), std::invalid_argument);
  EXPECT_THROW(w.write_summary(make_summary(3)), std::invalid_argument);
  w.finish();
  EXPECT_THROW(w.file(), std::logic_error);
}

// ---- other readers ------------------------------------------------------------------------

TEST_F(ResultsTest, H5pyReadsRootAttributesAsStrAndTheShapes) {
  const std::string py = python_with_h5py();
  if (py.empty()) GTEST_SKIP() << "python3 with h5py not available";
  const std::string path = file("py.h5");
  write_results(path, 3);
  const std::string script = file("check.py");
  std::ofstream(script) << R"(import sys, h5py
f = h5py.File(sys.argv[1], "r")
a = f.attrs
assert a["format"] == "drivepop.results", a["format"]
assert isinstance(a["format"], str) and isinstance(a["config"], str)
assert int(a["format_version"]) == 2 and int(a["seed"]) == 42 and int(a["complete"]) == 1
assert a["command"] == "drivepop sweep study.toml"
assert f["drivers/k_y"].shape == (4,), f["drivers/k_y"].shape
assert f["drivers/k_y"].attrs["units"] == "deg/ft"
assert f["runs/sdlp"].shape == (3, 4, 3), f["runs/sdlp"].shape
assert f["runs/sdlp"].attrs["units"] == "ft"
assert f["runs/diverged"].dtype == "uint8"
assert f["runs/diverged"][0, 1, 0] == 1
assert abs(f["runs/sdlp"][2, 3, 1] - 2031.8) < 1e-9, f["runs/sdlp"][2, 3, 1]
assert f["variants/label"].asstr()[:].tolist() == ["slow", "thesis", "fast"]
assert f["summary/stable_fraction"].shape == (3,)
print("ok")
)";
  const std::string out = file("py.out");
  const int rc = std::system((py + " " + script + " " + path + " >" + out + " 2>&1").c_str());
  EXPECT_EQ(rc, 0) << slurp(out);
  EXPECT_NE(slurp(out).find("ok"), std::string::npos) << slurp(out);
}

TEST_F(ResultsTest, H5dumpReadsTheHeader) {
  if (std::system("command -v h5dump >/dev/null 2>&1") != 0) GTEST_SKIP() << "h5dump missing";
  const std::string path = file("dump.h5");
  write_results(path, 1);
  const std::string out = file("dump.out");
  const int rc = std::system(("h5dump -H " + path + " >" + out + " 2>&1").c_str());
  const std::string text = slurp(out);
  EXPECT_EQ(rc, 0) << text;
  for (const char* needle : {"GROUP \"runs\"", "DATASET \"ms_steer\"", "ATTRIBUTE \"units\"",
                             "ATTRIBUTE \"format\"", "H5T_IEEE_F64LE", "( 3, 4, 1 )"})
    EXPECT_NE(text.find(needle), std::string::npos) << needle << "\n" << text;
}
