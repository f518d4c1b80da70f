// The drivepop binary: bad input gets one clear line and exit status 1, nothing is left
// under the output name, and good input writes a complete file.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "drivepop/analysis/io/results.hpp"

#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::string path(const std::string& name) { return (dir_ / name).string(); }
  // Runs a command expected to fail: status 1 (bad input), exactly one line, containing `needle`,
  // and no output file (nor its .part) left behind.
  void expect_refused(const std::string& args, const std::string& needle) {
    const Result r = run(args + " --out " + path("out.h5"));
    EXPECT_EQ(r.status, 1) << args;
    EXPECT_NE(r.out.find(needle), std::string::npos) << "output: " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "output: " << r.out;
    EXPECT_FALSE(fs::exists(path("out.h5")));
    EXPECT_FALSE(fs::exists(path("out.h5.part")));
  }
  fs::path dir_;
};

const char* kHeader = "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n";

}  // namespace

TEST_F(Cli, VersionAndHelp) {
  EXPECT_EQ(run("--version").status, 0);
  EXPECT_NE(run("--version").out.find("drivepop 0."), std::string::npos);
  for (const char* c : {"simulate", "bench", "fit", "sample"}) {
    const Result r = run(std::string(c) + " --help");
    EXPECT_EQ(r.status, 0) << c;
    EXPECT_NE(r.out.find("--"), std::string::npos) << c;
  }
}

TEST_F(Cli, SimulateWritesACompleteFile) {
  const std::string drivers = file("d.csv", std::string(kHeader) +
                                                "0.54,1.13,0.59,0.28,0.5,0.0552,0.1847\n"
                                                "0.56,1.30,0,0,0.5,0.0834,0.2990\n");
  const std::string cfg =
      file("c.toml", "seed = 9\n[simulation]\nduration_s = 30.0\nwarmup_s = 5.0\n");
  const Result r = run("simulate --drivers " + drivers + " --config " + cfg + " --history --out " +
                       path("out.h5"));
  ASSERT_EQ(r.status, 0) << r.out;
  drivepop::analysis::ResultsReader rd(path("out.h5"));
  EXPECT_TRUE(rd.info().complete);
  EXPECT_EQ(rd.info().seed, 9u);
  EXPECT_NE(rd.info().config_text.find("duration_s = 30"), std::string::npos);
  const auto runs = rd.runs();
  EXPECT_EQ(runs.variants, 1u);
  EXPECT_EQ(runs.drivers, 2u);
  EXPECT_EQ(runs.at(0, 1).samples, 3000);
  EXPECT_TRUE(rd.file().root().exists("history/1/y"));
  EXPECT_EQ(rd.file().root().open_dataset("history/1/psi").units(), "deg");
  EXPECT_FALSE(fs::exists(path("out.h5.part")));
}

TEST_F(Cli, SimulateRefusesBadDriverFiles) {
  expect_refused("simulate --drivers " + path("missing.csv"), "missing.csv: cannot open");
  expect_refused(
      "simulate --drivers " + file("a.csv", std::string(kHeader) + "0.5,1,0,0,0,0.1,0.1\n"),
      "a.csv: driver row 1: tau = 0 violates tau > 0");
  expect_refused(
      "simulate --drivers " + file("b.csv", std::string(kHeader) + "0.5,1,0,0,0.5,-0.1,0.1\n"),
      "ms_delta_h = -0.1 violates ms_delta_h >= 0");
  expect_refused(
      "simulate --drivers " + file("c.csv", std::string(kHeader) + "0.5,nan,0,0,0.5,0.1,0.1\n"),
      "c.csv:2: column 'k_psi' value 'nan' is not a finite number");
  expect_refused(
      "simulate --drivers " + file("d.csv", std::string(kHeader) + "0.5,1,0,0,0.5,0.1\n"),
      "d.csv:2: has 6 fields, header has 7");
  expect_refused("simulate --drivers " +
                     file("e.csv", "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_ym\n1,1,0,0,0.5,0,0\n"),
                 "e.csv: missing column 'ms_y_m'");
}

TEST_F(Cli, SimulateRefusesBadConfigs) {
  expect_refused("simulate --config " + file("a.toml", "[simulation]\ndt_s = 0.0\n"),
                 "a.toml:2: simulation.dt_s = 0 violates 0 < dt_s <= 1");
  expect_refused("simulate --config " + file("b.toml", "[vehicle]\nspeed_fps = 80.0\n"),
                 "b.toml:2: vehicle.speed_fps: unknown key (allowed here: speed_ft_per_s, ");
  expect_refused("simulate --config " + file("c.toml", "[gust]\nms_deg2 = \"big\"\n"),
                 "c.toml:2: gust.ms_deg2 = \"big\" violates type number");
  expect_refused("simulate --config " + file("d.toml", "[gust]\nms_deg2 = -0.2\n"),
                 "gust.ms_deg2 = -0.2 violates ms_deg2 >= 0");
  expect_refused(
      "simulate --config " + file("e.toml", "[gust]\nkind = \"storm\"\n"),
      "e.toml:2: gust.kind = \"storm\" violates one of \"noise\" \"step\" \"sine\" \"none\"");
  expect_refused("simulate --config " + file("f.toml", "[gust]\nms_deg2 = nan\n"),
                 "gust.ms_deg2 = nan violates finite value");
  expect_refused("simulate --config " + file("g.toml", "[simulation\n"), "g.toml:1:");
  expect_refused("simulate --config " + path("none.toml"),
                 "none.toml: cannot open configuration file");
  expect_refused(
      "simulate --config " + file("h.toml", "[vehicle]\nmodel = \"bicycle\"\nmass_kg = 0\n"),
      "vehicle.mass_kg = 0 violates mass_kg > 0");
}

TEST_F(Cli, SimulateRefusesBadOutputPath) {
  const Result r = run("simulate --out " + path("no/such/dir/x.h5"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("does not exist"), std::string::npos) << r.out;
}

TEST_F(Cli, BadCommandLinesGetOneLineAndStatus2) {
  for (const auto& [args, needle] : std::vector<std::pair<std::string, std::string>>{
           {"bench --runs 0", "--runs: 0 violates > 0"},
           {"bench --kernel scalar --precision float --runs 1 --duration 1",
            "--precision = \"float\" violates: the scalar kernel runs double state only"},
           {"sweep --threads -1", "--threads: -1 violates >= 0"},
           {"sweep --threads x", "--threads: x violates: not a number"},
           {"reproduce --rule bogus", "--rule: bogus not in"},
           {"simulate --bogus", "The following argument was not expected: --bogus"},
           {"", "A subcommand is required"}}) {
    const Result r = run(args);
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_NE(r.out.find("drivepop: error: " + needle), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
}
