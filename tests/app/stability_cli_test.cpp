// drivepop stability: a complete labelled file under --out (atomic: nothing under the name on
// failure), the same bits for 1 and 2 threads, bad options refused in one line.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <tuple>

#include "drivepop/analysis/io/h5.hpp"
#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;
namespace h5 = drivepop::analysis::h5;

namespace {

class StabilityCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_stability_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "study.toml") << "seed = 7\n[population]\nn = 40\n"
                                          "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
                                          "values = [60.0, 80.67, 120.0]\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) { return (dir_ / name).string(); }
  fs::path dir_;
};

}  // namespace

TEST_F(StabilityCli, WritesACompleteLabelledFileWithTheSameBitsOnAnyThreadCount) {
  const std::string args = "stability " + path("study.toml") +
                           " --boundary vehicle.gain_scale --boundary-range 1e-4,1e-2 "
                           "--bootstrap 30 --out ";
  const Result a = run(args + path("a.h5") + " --threads 1");
  ASSERT_EQ(a.status, 0) << a.out;
  const Result b = run(args + path("b.h5") + " --threads 2");
  ASSERT_EQ(b.status, 0) << b.out;
  EXPECT_FALSE(fs::exists(path("a.h5.part")));
  const h5::File fa = h5::File::open(path("a.h5")), fb = h5::File::open(path("b.h5"));
  EXPECT_EQ(fa.root().attribute<std::int64_t>("complete"), 1);
  for (const char* name :
       {"stability/lin_max_real", "stability/gain_margin_db", "stability/phase_margin_deg",
        "stability/delay_margin_s", "stability/limit_cycle_amplitude_ft",
        "stability/limit_cycle_freq_rad_per_s", "stability/boundary/critical",
        "stability/boundary/ci_low"}) {
    const h5::Array<double> x = fa.root().read<double>(name), y = fb.root().read<double>(name);
    ASSERT_EQ(x.data.size(), y.data.size()) << name;
    EXPECT_EQ(std::memcmp(x.data.data(), y.data.data(), x.data.size() * sizeof(double)), 0) << name;
  }
  const h5::Array<double> lmr = fa.root().read<double>("stability/lin_max_real");
  EXPECT_EQ(lmr.dims, (std::vector<hsize_t>{3, 40}));
  EXPECT_EQ(fa.root().read<double>("drivers/k_y").data.size(), 40u);
  EXPECT_NE(a.out.find("Stability boundary along vehicle.gain_scale"), std::string::npos);
}

// The course and the anticipation are deterministic inputs added to the loop (curvature through
// B_path, the feed-forward before the driver's hold): they move no pole and change no transfer
// function, so `drivepop stability` ignores them (docs/science/stability.md) and a study on a
// curve analyses the same loops, bit for bit, as on the straight road.
TEST_F(StabilityCli, TheCourseChangesNoMarginNorCycle) {
  std::ofstream(path("curve.toml"))
      << "seed = 7\n[population]\nn = 40\n[course]\nkind = \"clothoid_curve\"\n"
         "radius_ft = -800.0\n[anticipation]\ngain = 1.0\n"
         "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0, 80.67, 120.0]\n";
  const Result a = run("stability " + path("study.toml") + " --out " + path("a.h5"));
  ASSERT_EQ(a.status, 0) << a.out;
  const Result b = run("stability " + path("curve.toml") + " --out " + path("b.h5"));
  ASSERT_EQ(b.status, 0) << b.out;
  const h5::File fa = h5::File::open(path("a.h5")), fb = h5::File::open(path("b.h5"));
  for (const char* name :
       {"stability/lin_max_real", "stability/gain_margin_db", "stability/phase_margin_deg",
        "stability/delay_margin_s", "stability/limit_cycle_amplitude_ft",
        "stability/unstable_cycle_amplitude_ft"}) {
    const h5::Array<double> x = fa.root().read<double>(name), y = fb.root().read<double>(name);
    ASSERT_EQ(x.data.size(), y.data.size()) << name;
    EXPECT_EQ(std::memcmp(x.data.data(), y.data.data(), x.data.size() * sizeof(double)), 0) << name;
  }
}

TEST_F(StabilityCli, PopulationsAddLabelledIntervalsOverRefittedPopulations) {
  const Result r = run("stability " + path("study.toml") +
                       " --boundary vehicle.speed_ft_per_s --boundary-range 20,400 --bootstrap 20 "
                       "--populations 5 --out " +
                       path("p.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("then over the refitted populations"), std::string::npos) << r.out;
  const h5::File f = h5::File::open(path("p.h5"));
  const h5::Group g = f.root().open_group("stability/boundary");
  EXPECT_EQ(g.attribute<std::int64_t>("populations"), 5);
  const h5::Dataset pv = g.open_dataset("population_value");
  EXPECT_EQ(pv.dims(), (std::vector<hsize_t>{3, 5, 3}));
  EXPECT_EQ(pv.dimension_names(), (std::vector<std::string>{"variant", "population", "fraction"}));
  EXPECT_EQ(pv.units(), "ft/s");
  const h5::Dataset lo = g.open_dataset("population_ci_low");
  EXPECT_EQ(lo.dims(), (std::vector<hsize_t>{3, 3}));
  EXPECT_EQ(lo.dimension_names(), (std::vector<std::string>{"variant", "fraction"}));
  const auto v = pv.read<double>().data, l = lo.read<double>().data,
             h = g.read<double>("population_ci_high").data;
  for (std::size_t i = 0; i < l.size(); ++i) {
    double mn = INFINITY, mx = -INFINITY;  // the percentiles lie within the populations' values
    for (std::size_t p = 0; p < 5; ++p) {
      const double x = v[(i / 3 * 5 + p) * 3 + i % 3];
      mn = std::min(mn, x), mx = std::max(mx, x);
    }
    if (!std::isfinite(mn)) continue;  // a fraction not reached in the range
    EXPECT_GE(l[i], mn) << i;
    EXPECT_LE(h[i], mx) << i;
    EXPECT_LE(l[i], h[i]) << i;
  }
}

TEST_F(StabilityCli, BadOptionsAreRefusedInOneLineWithoutOutput) {
  for (const auto& [args, status, needle] : std::vector<std::tuple<std::string, int, std::string>>{
           {"--boundary simulation.dt_s", 2, "--boundary = \"simulation.dt_s\" violates"},
           {"--boundary vehicle.speed_ft_per_s --boundary-range 100,50", 2,
            "--boundary-range = 100,50 violates"},
           {"--boundary vehicle.speed_ft_per_s --boundary-range -5,50", 2,
            "vehicle.speed_ft_per_s = -5 violates"},
           {"--bootstrap 0", 2, "--bootstrap: 0 violates > 0"},
           {"--populations 4", 2, "--populations needs --boundary KEY"},
           {"--boundary vehicle.speed_ft_per_s --populations 1", 2,
            "--populations = 1 violates: >= 2"}}) {
    const Result r = run("stability " + path("study.toml") + " " + args + " --out " + path("o.h5"));
    EXPECT_EQ(r.status, status) << args << ": " << r.out;
    EXPECT_NE(r.out.find(needle), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_FALSE(fs::exists(path("o.h5")));
    EXPECT_FALSE(fs::exists(path("o.h5.part")));
  }
  const Result r = run("stability --out " + path("no/such/dir/x.h5"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("does not exist"), std::string::npos) << r.out;
}
