// drivepop sensitivity: a complete file under --out with the stop reason on stderr and in the
// file, progress on stderr unless -q; a bad configuration line refused in one line naming
// file:line, with exit status 1 and nothing under --out; without --out it is refused (exit 2)
// and nothing is written into the working directory.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"
#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;
namespace h5 = drivepop::analysis::h5;

namespace {

const char* kSensitivityStudy =
    "seed = 2\n[simulation]\nwarmup_s = 5.0\nduration_s = 10.0\nprecision = \"double\"\n"
    "[sensitivity]\noutputs = [\"sdlp\", \"lin_max_real\"]\n"
    "drivers = [\"k_y\", \"k_psi\"]\npermutations = 10\nvariance_samples = 50\n"
    "sobol_samples = 20\nbootstrap = 20\nmax_runs = 1000\n"
    "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 60\nhigh = 100\n";

class SensitivityCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_sensitivity_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::string path(const std::string& name) { return (dir_ / name).string(); }
  fs::path dir_;
};

}  // namespace

TEST_F(SensitivityCli, WritesACompleteFileAndSaysWhyItStopped) {
  const std::string cfg = write("s.toml", kSensitivityStudy);
  const Result r = run("sensitivity " + cfg + " --out " + path("s.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("sensitivity: batch 1, "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensitivity: max_runs: "), std::string::npos) << r.out;
  const h5::File f = h5::File::open(path("s.h5"));
  EXPECT_EQ(f.root().attribute<std::int64_t>("complete"), 1);
  EXPECT_EQ(f.root().string_attribute("stop_reason").rfind("max_runs: ", 0), 0u);
  EXPECT_FALSE(fs::exists(path("s.h5.part")));
  // Each output says whether its explained variance is resolved above the Monte Carlo noise:
  // lin_max_real, a deterministic function of the inputs, is.
  EXPECT_NE(r.out.find("resolved above noise"), std::string::npos) << r.out;
  const auto resolved = f.root().read<double>("resolved").data;
  const auto ex = f.root().read<double>("explained_variance").data;
  const auto lo = f.root().read<double>("explained_variance_ci_low").data;
  const auto hi = f.root().read<double>("explained_variance_ci_high").data;
  ASSERT_EQ(resolved.size(), 2u);
  EXPECT_EQ(resolved[1], 1.0);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_LE(lo[k], ex[k]) << k;
    EXPECT_GE(hi[k], ex[k]) << k;
    EXPECT_EQ(resolved[k], lo[k] > 0.0 ? 1.0 : 0.0) << k;
  }
  const Result quiet = run("sensitivity " + cfg + " -q --force --out " + path("s.h5"));
  ASSERT_EQ(quiet.status, 0) << quiet.out;
  EXPECT_EQ(quiet.out.find("sensitivity: batch"), std::string::npos) << quiet.out;
  EXPECT_NE(quiet.out.find("sensitivity: max_runs: "), std::string::npos) << quiet.out;
}

TEST_F(SensitivityCli, BadConfigurationLinesAreRefusedInOneLineWithoutOutput) {
  for (const auto& [text, needle] : std::vector<std::tuple<std::string, std::string>>{
           {"[sensitivity]\noutputs = [\"sdlp_ft\"]\n",
            "bad.toml:2: sensitivity.outputs = \"sdlp_ft\" violates one of \"sdlp\""},
           {"[sensitivity]\nreplicates = 1\n",
            "bad.toml:2: sensitivity.replicates = 1 violates sensitivity.replicates >= 2"},
           {"[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 0\nhigh = 50\n",
            "bad.toml:1: sensitivity.input 'vehicle.speed_ft_per_s' range [0, 50] violates: at 0"},
           {"[population]\nsource = \"file\"\nfile = \"d.csv\"\n[sensitivity]\n",
            "bad.toml:2: population.source = \"file\" violates: a sensitivity study draws"}}) {
    const std::string cfg = write("bad.toml", text);
    const Result r = run("sensitivity " + cfg + " --out " + path("o.h5"));
    EXPECT_EQ(r.status, 1) << text << ": " << r.out;
    EXPECT_NE(r.out.find(needle), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_FALSE(fs::exists(path("o.h5")));
    EXPECT_FALSE(fs::exists(path("o.h5.part")));
  }
}

TEST_F(SensitivityCli, WithoutOutItIsRefusedAndWritesNothingInTheWorkingDirectory) {
  write("s.toml", kSensitivityStudy);
  // Run in the test's folder: a default --out would land there.
  const std::string cmd =
      "cd '" + dir_.string() + "' && exec " + DRIVEPOP_BINARY + " sensitivity s.toml 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const Result r = drivepop::test::decode_wait_status(pclose(p), out);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--out is required"), std::string::npos) << r.out;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"s.toml"});
}
