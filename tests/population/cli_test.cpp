// End-to-end checks of `drivepop fit` and `drivepop sample` (app/cmd_fit.cpp, cmd_sample.cpp)
// through the built binary; skipped when the drivepop executable has not been built.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "drivepop/population/model_file.hpp"
#include "drivepop/population/sampler.hpp"

#include "../app/run_binary.hpp"

namespace fs = std::filesystem;
namespace dp = drivepop::population;

namespace {
using drivepop::test::run;

fs::path tmp(const std::string& name) {
  return fs::temp_directory_path() / ("drivepop_cli_" + name);
}
}  // namespace

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(DRIVEPOP_BINARY)) GTEST_SKIP() << "drivepop not built: " << DRIVEPOP_BINARY;
  }
};

TEST_F(Cli, FitThenSampleReproducesTheLibrary) {
  const auto model = tmp("model.toml");
  const auto csv = tmp("drivers.csv");
  fs::remove(model);
  fs::remove(csv);
  auto r = run("fit --bootstrap 200 --out " + model.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("<- chosen"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("k_y        ms_delta_h"), std::string::npos) << r.out;
  r = run("sample --model " + model.string() + " --n 300 --seed 9 --method lhs --out " +
          csv.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const auto m = dp::read_model_file(model.string());
  dp::SampleOptions o;
  o.n = 300;
  o.seed = 9;
  o.method = dp::SampleMethod::kLatinHypercube;
  const auto expect = dp::sample_drivers(m, o);
  const auto got = dp::read_driver_csv(csv.string());
  ASSERT_EQ(got.size(), expect.size());
  for (std::size_t i = 0; i < got.size(); ++i)
    for (std::size_t c = 0; c < drivepop::engine::kDriverColumns.size(); ++c)
      ASSERT_EQ(drivepop::engine::driver_field(got[i], c),
                drivepop::engine::driver_field(expect[i], c));
}

TEST_F(Cli, BadInputIsOneClearLineAndTheDocumentedStatus) {
  const auto bad = tmp("bad_subjects.csv");
  std::ofstream(bad) << "k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m\n0.5,1,0.5,0.3,0.1,0.2\n"
                        "0.6,1,0.5,0.3,0.1,0.2\n0.7,1,0.5,-0.3,0.1,0.2\n";
  auto r = run("fit --subjects " + bad.string() + " --out " + tmp("m.toml").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("drivepop: error: " + bad.string() + ":4: column 'psi0' value -0.3"),
            std::string::npos)
      << r.out;
  r = run("sample --model " + tmp("missing.toml").string() + " --out " + tmp("d.csv").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("cannot open model file"), std::string::npos) << r.out;
  r = run("sample --model " + tmp("model.toml").string() + " --out " + tmp("d.txt").string());
  EXPECT_EQ(r.status, 2);  // a bad --out is a bad command line
  EXPECT_NE(r.out.find("must end in .csv or .h5"), std::string::npos) << r.out;
}
