// End-to-end checks of `drivepop fit` and `drivepop sample` (app/cmd_fit.cpp, cmd_sample.cpp)
// through the built binary; skipped when the drivepop executable has not been built.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/vehicle.hpp"
#include "drivepop/population/model_file.hpp"
#include "drivepop/population/predictive.hpp"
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

namespace {
// Subjects half like the thesis's, half with high k_y and low k_psi: about 16 % of the drivers
// sampled from their model have an unstable linear loop on the thesis vehicle.
fs::path mixed_subjects() {
  const auto p = tmp("mixed_subjects.csv");
  std::ofstream(p) << "k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m\n0.54,1.13,0.59,0.28,0.0552,0.1847\n"
                      "0.84,1.31,0.59,0.07,0.1163,0.1378\n1.5,0.50,0.5,0.2,0.05,0.2\n"
                      "0.61,1.06,0.67,0.36,0.0693,0.2990\n2.0,0.60,0.5,0.2,0.07,0.2\n"
                      "0.56,1.30,0.10,0.10,0.0834,0.2990\n1.2,0.7,0.5,0.3,0.09,0.15\n";
  return p;
}

std::size_t unstable_count(const std::vector<drivepop::engine::Driver>& drivers) {
  const auto v = drivepop::engine::thesis_vehicle();
  std::size_t n = 0;
  for (const auto& d : drivers) n += drivepop::engine::linear_stability(v, d).max_real >= 0.0;
  return n;
}
}  // namespace

// --reject-unstable: every driver written has a stable linear loop on the reference vehicle
// (checked here with engine::linear_stability, independently of the sampler's filter), while
// the same model and seed without the flag do give unstable drivers (so the filter acts).
TEST_F(Cli, RejectUnstableWritesOnlyStableDrivers) {
  const auto model = tmp("ru_model.toml"), plain = tmp("ru_plain.csv"), kept = tmp("ru_kept.csv");
  for (const auto& p : {model, plain, kept}) fs::remove(p);
  ASSERT_EQ(
      run("fit --bootstrap 0 --subjects " + mixed_subjects().string() + " --out " + model.string())
          .status,
      0);
  auto r = run("sample --model " + model.string() + " --n 2000 --seed 4 --out " + plain.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const auto all = dp::read_driver_csv(plain.string());
  ASSERT_EQ(all.size(), 2000u);
  ASSERT_GT(unstable_count(all), 0u) << "no unstable draws: the filter would have nothing to do";
  r = run("sample --model " + model.string() + " --n 2000 --seed 4 --reject-unstable --out " +
          kept.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const auto stable = dp::read_driver_csv(kept.string());
  EXPECT_EQ(stable.size(), 2000u);
  EXPECT_EQ(unstable_count(stable), 0u);
  for (const auto& p : {model, plain, kept}) fs::remove(p);
}

// Unresolved draws (one attempt per driver, ~16 % of first draws unstable): status 1, the message
// says how many and that nothing was written, and no file (nor .part) exists.
TEST_F(Cli, SampleWritesNothingWhenDrawsAreUnresolved) {
  const auto model = tmp("un_model.toml");
  fs::remove(model);
  ASSERT_EQ(
      run("fit --bootstrap 0 --subjects " + mixed_subjects().string() + " --out " + model.string())
          .status,
      0);
  for (const char* ext : {".csv", ".h5"}) {
    const auto out = tmp(std::string("unresolved") + ext);
    fs::remove(out);
    const auto r =
        run("sample --model " + model.string() +
            " --n 2000 --seed 4 --reject-unstable --max-attempts 1 --out " + out.string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("had no acceptable draw in 1 attempts"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("nothing written"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out)) << ext;
    EXPECT_FALSE(fs::exists(out.string() + ".part")) << ext;
  }
  fs::remove(model);
}

// --loso prints the library's leave-one-subject-out report (the text of
// format_predictive_report on the same subjects) and writes nothing without --out; with --out
// the model is fitted and written as usual.
TEST_F(Cli, LeaveOneOutPrintsTheLibrarysReport) {
  const auto model = tmp("loso_model.toml");
  fs::remove(model);
  auto r = run("fit --loso --families lognormal gamma");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto subjects = dp::carson1975_subjects();
  const std::vector<dp::Family> families = {dp::Family::kLognormal, dp::Family::kGamma};
  const auto check =
      dp::leave_one_subject_out(subjects, dp::standard_predictive_models(subjects, families));
  EXPECT_NE(r.out.find(dp::format_predictive_report(check)), std::string::npos) << r.out;
  EXPECT_EQ(check.models.size(), 12U);
  EXPECT_NE(r.out.find("lognormal + loo_cv"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
  r = run("fit --loso --families lognormal gamma --bootstrap 0 --out " + model.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("Decision"), std::string::npos) << r.out;
  EXPECT_NO_THROW(dp::read_model_file(model.string()));
  r = run("fit --bootstrap 0");  // neither --out nor --loso: a bad command line
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--out = \"\" violates: a file name is required"), std::string::npos)
      << r.out;
}
