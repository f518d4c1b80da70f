// The sweep runner: variants expand as documented, every cell equals a plain simulation of the
// same driver on the same variant, the stable fraction equals a count over eigenvalues of a
// loop assembled here from the vehicle's matrices, results do not depend on the thread count or
// block size, an interrupted sweep leaves a valid incomplete file, bad sweeps are refused by key.
#include "drivepop/analysis/sweep/sweep.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <hdf5.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/simulate.hpp"
#include "drivepop/analysis/sweep/writer.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/rng.hpp"

namespace fs = std::filesystem;
using namespace drivepop;

namespace {

// Per process: ctest runs the tests of this file in parallel processes.
std::string sweep_temp_path(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_sweep_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p.string();
}

// A short study: 2 speeds x 3 gains, 12 drivers, 2 replicates of 20 s after 5 s.
analysis::Config small_study() {
  analysis::Config c;
  c.seed = 42;
  c.simulation.warmup_s = 5.0;
  c.simulation.duration_s = 20.0;
  c.replicates = 2;
  c.population.n = 12;
  const double g = c.vehicle.carson.gain_scale;
  c.sweep_axes = {{analysis::resolve_param("vehicle.speed_ft_per_s"), {60.0, 110.0}},
                  {analysis::resolve_param("vehicle.gain_scale"), {0.8 * g, 1.6 * g, 2.6 * g}}};
  return c;
}

// Independent stability check: the threshold-free loop assembled from the vehicle's A, B and
// output rows, with the lag tau delta' = -(k_y y + k_psi psi) - delta; its eigenvalues by
// Eigen's general solver.
bool stable_by_eigenvalues(const engine::Vehicle& v, const engine::Driver& d) {
  const Eigen::Index n = v.states();
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 1, n + 1);
  m.topLeftCorner(n, n) = v.A();
  m.topRightCorner(n, 1) = v.B();
  m.bottomLeftCorner(1, n) = -(d.k_y * v.c_lat() + d.k_psi * v.c_yaw()) / d.tau;
  m(n, n) = -1.0 / d.tau;
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(m).eigenvalues();
  return ev.real().maxCoeff() < 0.0;
}

}  // namespace

class Sweep : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cfg_ = new analysis::Config(small_study());
    drivers_ = new std::vector<engine::Driver>(analysis::study::make_drivers(*cfg_));
    path_ = new std::string(sweep_temp_path("reference.h5"));
    report_ = new analysis::SweepReport(analysis::run_sweep(*cfg_, *drivers_, *path_));
  }
  static void TearDownTestSuite() {
    fs::remove_all(fs::path(*path_).parent_path());
    delete cfg_;
    delete drivers_;
    delete path_;
    delete report_;
  }
  static analysis::Config* cfg_;
  static std::vector<engine::Driver>* drivers_;
  static std::string* path_;
  static analysis::SweepReport* report_;
};
analysis::Config* Sweep::cfg_ = nullptr;
std::vector<engine::Driver>* Sweep::drivers_ = nullptr;
std::string* Sweep::path_ = nullptr;
analysis::SweepReport* Sweep::report_ = nullptr;

TEST_F(Sweep, EveryCellEqualsASimulationOfThatDriverOnThatVariant) {
  ASSERT_TRUE(report_->complete);
  const analysis::ResultsReader rd(*path_);
  EXPECT_TRUE(rd.info().complete);
  const analysis::RunsData runs = rd.runs();
  ASSERT_EQ(runs.variants, 6u);
  ASSERT_EQ(runs.drivers, drivers_->size());
  ASSERT_EQ(runs.replicates, 2u);
  for (std::size_t v = 0; v < runs.variants; ++v) {
    const analysis::SimulationOutput s = analysis::simulate_drivers(
        analysis::study::apply(*cfg_, report_->variant_list[v]), *drivers_, false, v);
    for (std::size_t n = 0; n < runs.drivers; ++n) {
      for (std::size_t r = 0; r < runs.replicates; ++r)
        EXPECT_TRUE(engine::bitwise_equal(runs.at(v, n, r), s.at(n, r)))
            << "variant " << v << " driver " << n << " replicate " << r;
      EXPECT_EQ(runs.linear[runs.index(v, n, 0)].max_real, s.linear[n].max_real);
    }
  }
}

TEST_F(Sweep, StableFractionIsACountOverEigenvalues) {
  const analysis::ResultsReader rd(*path_);
  const analysis::Summary sum = rd.summary();
  std::size_t some_unstable = 0, some_stable = 0;
  for (std::size_t v = 0; v < report_->variants; ++v) {
    const engine::Vehicle veh =
        analysis::make_vehicle(analysis::study::apply(*cfg_, report_->variant_list[v]).vehicle);
    std::size_t stable = 0;
    for (const auto& d : *drivers_) stable += stable_by_eigenvalues(veh, d) ? 1 : 0;
    EXPECT_EQ(report_->summaries[v].stable, stable) << "variant " << v;
    EXPECT_DOUBLE_EQ(sum.stable_fraction.value[v],
                     static_cast<double>(stable) / static_cast<double>(drivers_->size()));
    some_unstable += stable < drivers_->size();
    some_stable += stable > 0;
  }
  // The grid spans the stability boundary, so the count is not trivially all or nothing.
  EXPECT_GT(some_unstable, 0u);
  EXPECT_GT(some_stable, 0u);
}

TEST_F(Sweep, SummariesAreFiniteAndTheirIntervalsHoldTheEstimate) {
  const analysis::Summary sum = analysis::ResultsReader(*path_).summary();
  for (const auto* col : {&sum.stable_fraction, &sum.diverged_fraction, &sum.sdlp_p50,
                          &sum.sdlp_p95, &sum.lane_exceed_prob})
    for (std::size_t v = 0; v < col->value.size(); ++v) {
      EXPECT_TRUE(std::isfinite(col->value[v]));
      EXPECT_LE(col->ci_low[v], col->value[v]);
      EXPECT_GE(col->ci_high[v], col->value[v]);
    }
}

TEST_F(Sweep, ResultsDoNotDependOnThreadsOrBlockSize) {
  const analysis::RunsData ref = analysis::ResultsReader(*path_).runs();
  for (const auto& [threads, block] : {std::pair<int, std::size_t>{1, 5}, {2, 1}, {2, 7}}) {
    const tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                                 static_cast<std::size_t>(threads));
    const std::string p = sweep_temp_path("threads.h5");
    analysis::SweepOptions o;
    o.block_drivers = block;
    const analysis::SweepReport rep = analysis::run_sweep(*cfg_, *drivers_, p, o);
    EXPECT_EQ(rep.block_drivers, block);
    const analysis::RunsData runs = analysis::ResultsReader(p).runs();
    ASSERT_EQ(runs.measures.size(), ref.measures.size());
    for (std::size_t i = 0; i < ref.measures.size(); ++i)
      ASSERT_TRUE(engine::bitwise_equal(runs.measures[i], ref.measures[i]))
          << threads << " threads, blocks of " << block << ", cell " << i;
    const analysis::Summary a = analysis::ResultsReader(p).summary();
    const analysis::Summary b = analysis::ResultsReader(*path_).summary();
    EXPECT_EQ(a.sdlp_p95.value, b.sdlp_p95.value);
    EXPECT_EQ(a.lane_exceed_prob.ci_high, b.lane_exceed_prob.ci_high);
    fs::remove(p);
  }
}

TEST_F(Sweep, CancelledSweepLeavesAValidIncompletePartFile) {
  const std::string p = sweep_temp_path("cancelled.h5");
  analysis::SweepOptions o;
  o.block_drivers = 4;
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 2; };  // two blocks are started, then stop
  const analysis::SweepReport rep = analysis::run_sweep(*cfg_, *drivers_, p, o);
  EXPECT_FALSE(rep.complete);
  EXPECT_EQ(rep.runs_done, 2u * 4u * 2u);
  EXPECT_LT(rep.runs_done, rep.runs_total);
  EXPECT_FALSE(fs::exists(p));  // nothing looks complete under the output name
  const analysis::ResultsReader rd(analysis::part_path(p));
  EXPECT_FALSE(rd.info().complete);
  EXPECT_FALSE(rd.has_summary());
  // The blocks written are the first two (driver range 0, variants 0 and 1), equal to the
  // complete sweep's cells, and they are marked done.
  const analysis::RunsData runs = rd.runs(), ref = analysis::ResultsReader(*path_).runs();
  for (std::size_t v = 0; v < 2; ++v)
    for (std::size_t n = 0; n < 4; ++n)
      EXPECT_TRUE(engine::bitwise_equal(runs.at(v, n, 1), ref.at(v, n, 1)));
  const auto done = analysis::Checkpoint::open(rd.file()).read_done();
  ASSERT_EQ(done.size(), rep.blocks);
  EXPECT_EQ(done[0] + done[1], 2);
  EXPECT_EQ(std::count(done.begin(), done.end(), 1), 2);
  fs::remove(analysis::part_path(p));
}

namespace {

void expect_same_file(const std::string& a, const std::string& b) {
  const analysis::ResultsReader ra(a), rb(b);
  EXPECT_TRUE(ra.info().complete);
  const analysis::RunsData x = ra.runs(), y = rb.runs();
  ASSERT_EQ(x.measures.size(), y.measures.size());
  for (std::size_t i = 0; i < x.measures.size(); ++i) {
    ASSERT_TRUE(engine::bitwise_equal(x.measures[i], y.measures[i])) << "cell " << i;
    ASSERT_EQ(std::memcmp(&x.linear[i], &y.linear[i], sizeof x.linear[i]), 0) << "cell " << i;
  }
  const analysis::Summary s = ra.summary(), t = rb.summary();
  for (auto m : {&analysis::Summary::stable_fraction, &analysis::Summary::diverged_fraction,
                 &analysis::Summary::sdlp_p50, &analysis::Summary::sdlp_p95,
                 &analysis::Summary::lane_exceed_prob}) {
    EXPECT_EQ((s.*m).value, (t.*m).value);
    EXPECT_EQ((s.*m).ci_low, (t.*m).ci_low);
    EXPECT_EQ((s.*m).ci_high, (t.*m).ci_high);
  }
}

}  // namespace

TEST_F(Sweep, ResumedSweepEqualsTheUninterruptedOne) {
  const std::string p = sweep_temp_path("resumed.h5");
  analysis::SweepOptions o;
  o.block_drivers = 5;
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 4; };
  ASSERT_FALSE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  polls = 0;  // a second interruption, later
  o.resume = true;
  o.cancelled = [&] { return ++polls > 3; };
  const analysis::SweepReport second = analysis::run_sweep(*cfg_, *drivers_, p, o);
  ASSERT_FALSE(second.complete);
  EXPECT_EQ(second.runs_done, 7u * 5u * 2u);  // the first 7 blocks hold 5 drivers each
  o.cancelled = nullptr;
  o.block_drivers = 0;  // the file's block size is kept
  const analysis::SweepReport rep = analysis::run_sweep(*cfg_, *drivers_, p, o);
  ASSERT_TRUE(rep.complete);
  EXPECT_EQ(rep.block_drivers, 5u);
  EXPECT_FALSE(fs::exists(analysis::part_path(p)));
  expect_same_file(p, *path_);
  for (std::size_t v = 0; v < rep.summaries.size(); ++v)
    EXPECT_EQ(rep.summaries[v].stable, report_->summaries[v].stable);
  fs::remove(p);
}

// `interrupted` stops the stages around the blocks: asked at the first poll of the layout,
// run_sweep throws h5::Cancelled naming it and leaves neither a .part nor its .part.new; asked
// at the first poll of a resume's verification, the .part is left byte for byte.
TEST_F(Sweep, InterruptedWhileLayingOutOrVerifyingLeavesNothingTrustedChanged) {
  const std::string p = sweep_temp_path("interrupted.h5");
  analysis::SweepOptions o;
  o.block_drivers = 4;
  o.interrupted = [] { return true; };
  try {
    (void)analysis::run_sweep(*cfg_, *drivers_, p, o);
    ADD_FAILURE() << "the layout was not interrupted";
  } catch (const analysis::h5::Cancelled& e) {
    EXPECT_NE(std::string(e.what()).find(p + ".part.new"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p + ".part"));
  EXPECT_FALSE(fs::exists(p + ".part.new"));
  EXPECT_FALSE(fs::exists(p));

  std::atomic<int> polls{0};
  o.interrupted = nullptr;
  o.cancelled = [&] { return ++polls > 3; };  // a .part with finished blocks
  ASSERT_FALSE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  std::ifstream in(p + ".part", std::ios::binary);
  const std::string before{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  o.cancelled = nullptr;
  o.resume = true;
  o.interrupted = [] { return true; };
  try {
    (void)analysis::run_sweep(*cfg_, *drivers_, p, o);
    ADD_FAILURE() << "the verification was not interrupted";
  } catch (const analysis::h5::Cancelled& e) {
    EXPECT_NE(std::string(e.what()).find("verifying"), std::string::npos) << e.what();
  }
  std::ifstream again(p + ".part", std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(again), std::istreambuf_iterator<char>()),
            before);
  fs::remove(p + ".part");
}

TEST_F(Sweep, ResumeOfAnotherSweepIsRefusedNamingTheDifference) {
  const std::string p = sweep_temp_path("other.h5");
  analysis::SweepOptions o;
  o.block_drivers = 4;
  o.cancelled = [] { return true; };
  ASSERT_FALSE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  o.resume = true;
  auto refused = [&](const analysis::Config& c, const std::vector<engine::Driver>& d,
                     const std::string& needle) {
    try {
      (void)analysis::run_sweep(c, d, p, o);
      ADD_FAILURE() << "resume accepted; expected: " << needle;
    } catch (const analysis::SweepFileError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  analysis::Config c = *cfg_;
  c.seed = 43;
  refused(c, *drivers_, "seed: the file has 42, this sweep 43");
  c = *cfg_;
  c.simulation.duration_s = 21.0;
  refused(c, *drivers_, "configuration line");
  std::vector<engine::Driver> d = *drivers_;
  d[3].k_y *= 1.01;
  refused(*cfg_, d, "drivers");
  // Fresh starts are refused while the .part exists; --force starts again.
  o.resume = false;
  EXPECT_THROW((void)analysis::run_sweep(*cfg_, *drivers_, p, o), analysis::SweepFileError);
  o.force = true;
  o.cancelled = nullptr;
  EXPECT_TRUE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  fs::remove(p);
}

// The float-state normals' version is in the checkpoint: a float-state study's .part written
// with another version (here rewritten to 99, or without the attribute: written before it
// existed, version 1) is refused in one line naming it; a double-state study ignores it.
TEST_F(Sweep, ResumeRefusesAnotherFloatStream) {
  const std::string p = sweep_temp_path("stream.h5");
  const auto set_stream = [&](std::int64_t v) {  // v < 0: remove the attribute
    const hid_t f = H5Fopen(analysis::part_path(p).c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    ASSERT_GE(H5Adelete_by_name(f, "checkpoint", "float_stream", H5P_DEFAULT), 0);
    if (v >= 0) {
      const hid_t space = H5Screate(H5S_SCALAR);
      const hid_t a = H5Acreate_by_name(f, "checkpoint", "float_stream", H5T_STD_I64LE, space,
                                        H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT64, &v), 0);
      H5Aclose(a);
      H5Sclose(space);
    }
    H5Fclose(f);
  };
  for (engine::Precision prec : {engine::Precision::kFloat, engine::Precision::kDouble})
    for (std::int64_t v : {std::int64_t{99}, std::int64_t{-1}}) {
      analysis::Config c = *cfg_;
      c.simulation.precision = prec;
      analysis::SweepOptions o;
      o.block_drivers = 4;
      o.force = true;
      o.cancelled = [] { return true; };
      ASSERT_FALSE(analysis::run_sweep(c, *drivers_, p, o).complete);
      set_stream(v);
      o.force = false;
      o.resume = true;
      o.cancelled = nullptr;
      const std::int64_t file = v < 0 ? 1 : v;
      const bool refuse = prec == engine::Precision::kFloat && file != engine::kFloatStreamVersion;
      try {
        EXPECT_TRUE(analysis::run_sweep(c, *drivers_, p, o).complete);
        EXPECT_FALSE(refuse) << "resumed float stream " << file;
      } catch (const analysis::SweepFileError& e) {
        const std::string m = e.what();
        EXPECT_TRUE(refuse) << m;
        EXPECT_NE(
            m.find("float-state normals: the file's runs drew version " + std::to_string(file) +
                   ", this drivepop draws version " + std::to_string(engine::kFloatStreamVersion)),
            std::string::npos)
            << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
      }
      fs::remove(p);
      fs::remove(analysis::part_path(p));
    }
}

TEST_F(Sweep, ADamagedPartFileIsReportedInOneLine) {
  const std::string p = sweep_temp_path("damaged.h5");
  analysis::SweepOptions o;
  o.block_drivers = 4;
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 3; };
  ASSERT_FALSE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  // A file cut short (a full disk, a bad copy; a kill cannot do this: writer_test.cpp).
  fs::resize_file(analysis::part_path(p), fs::file_size(analysis::part_path(p)) / 3);
  o.resume = true;
  o.cancelled = nullptr;
  try {
    (void)analysis::run_sweep(*cfg_, *drivers_, p, o);
    ADD_FAILURE() << "a damaged .part was resumed";
  } catch (const analysis::SweepFileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cannot resume"), std::string::npos) << m;
    EXPECT_NE(m.find("--force starts again"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  o.resume = false;
  o.force = true;
  EXPECT_TRUE(analysis::run_sweep(*cfg_, *drivers_, p, o).complete);
  expect_same_file(p, *path_);
  fs::remove(p);
}

TEST_F(Sweep, ACompleteFileIsReplacedOnlyWithForceAndOnlyOnCompletion) {
  const std::string p = sweep_temp_path("keep.h5");
  fs::copy_file(*path_, p);
  analysis::SweepOptions o;
  EXPECT_THROW((void)analysis::run_sweep(*cfg_, *drivers_, p, o), analysis::SweepFileError);
  analysis::Config other = *cfg_;
  other.seed = 7;
  o.force = true;
  o.cancelled = [] { return true; };  // interrupted: the old file stays as it was
  ASSERT_FALSE(analysis::run_sweep(other, *drivers_, p, o).complete);
  EXPECT_EQ(analysis::ResultsReader(p).info().seed, 42u);
  expect_same_file(p, *path_);
  o.cancelled = nullptr;
  ASSERT_TRUE(analysis::run_sweep(other, *drivers_, p, o).complete);
  EXPECT_EQ(analysis::ResultsReader(p).info().seed, 7u);
  fs::remove(p);
}

TEST(SweepAdaptation, CrossoverRuleIsRecordedAndKeepsTheReferenceVariantUntouched) {
  analysis::Config c = small_study();
  c.population.n = 6;
  c.replicates = 1;
  c.population.adaptation = "crossover";
  const double g = c.vehicle.carson.gain_scale;
  c.sweep_axes = {{analysis::resolve_param("vehicle.gain_scale"), {g, 2.0 * g}}};
  const auto drivers = analysis::study::make_drivers(c);
  const std::string p = sweep_temp_path("adapted.h5");
  const analysis::SweepReport rep = analysis::run_sweep(c, drivers, p);
  ASSERT_TRUE(rep.complete);
  const analysis::ResultsReader rd(p);
  const analysis::h5::Group root = rd.file().root();
  EXPECT_EQ(root.string_attribute("adaptation"), "crossover");
  const std::vector<double> f = root.open_group("adaptation").read<double>("gain_factor").data;
  ASSERT_EQ(f.size(), 2u * drivers.size());
  for (std::size_t n = 0; n < drivers.size(); ++n) {
    EXPECT_EQ(f[n], 1.0);  // variant 0 is the reference vehicle
    // gain_scale multiplies eq. 27's whole transfer function: keeping the crossover halves
    // the gains on twice the gain.
    EXPECT_NEAR(f[drivers.size() + n], 0.5, 1e-9);
  }
  // Adapted, the doubled-gain variant is the reference loop: the same stability.
  const analysis::RunsData runs = rd.runs();
  for (std::size_t n = 0; n < drivers.size(); ++n)
    EXPECT_NEAR(runs.linear[runs.index(1, n)].max_real, runs.linear[runs.index(0, n)].max_real,
                1e-9);
  fs::remove(p);
}
