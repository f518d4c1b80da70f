// `drivepop reproduce`: the HDF5 file has the layout of docs/guide/results-format.md (shapes,
// units, no NaN anywhere), the report prints every thesis table, and a bad output path is refused
// with one line before any work is done.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/engine/vehicle.hpp"

#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;
namespace h5 = drivepop::analysis::h5;
namespace engine = drivepop::engine;

namespace {

// Per process: other checkouts' test runs on the same machine use the same names.
fs::path temp_dir(const char* name) {
  const fs::path d =
      fs::temp_directory_path() / (std::string(name) + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void expect_shape_units_finite(const h5::Group& root, const std::string& name,
                               std::vector<hsize_t> dims, const std::string& units) {
  ASSERT_TRUE(root.exists(name)) << name;
  const h5::Dataset ds = root.open_dataset(name);
  const auto a = ds.read<double>();
  EXPECT_EQ(a.dims, dims) << name;
  EXPECT_EQ(ds.units(), units) << name;
  for (double v : a.data) EXPECT_TRUE(std::isfinite(v)) << name;
}

}  // namespace

TEST(Reproduce, WritesTheDesignLayoutAndTheReport) {
  const fs::path dir = temp_dir("drivepop_reproduce_cli");
  const std::string out = (dir / "rep.h5").string(), report = (dir / "rep.md").string();
  const Result r =
      run("reproduce --no-profile --quiet --out " + out + " --report " + report + " --threads 2");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_FALSE(fs::exists(out + ".part"));

  const h5::File f = h5::File::open(out);
  const h5::Group root = f.root();
  EXPECT_EQ(root.string_attribute("format"), "drivepop.reproduce");
  EXPECT_EQ(root.attribute<std::int64_t>("format_version"), 2);
  EXPECT_EQ(root.attribute<std::int64_t>("complete"), 1);
  EXPECT_EQ(root.attribute<std::int64_t>("seed"), 1975);
  const std::vector<hsize_t> ten = {10}, three = {3}, scalar = {};
  expect_shape_units_finite(root, "table2/k_y", ten, "deg/ft");
  expect_shape_units_finite(root, "table2/k_psi", ten, "deg/deg");
  expect_shape_units_finite(root, "calibration/gain_scale", scalar, "1");
  expect_shape_units_finite(root, "calibration/gust_ms", scalar, "deg^2");
  expect_shape_units_finite(root, "calibration/gust_corner_rad_per_s", scalar, "rad/s");
  expect_shape_units_finite(root, "calibration/rms_log_error", scalar, "1");
  expect_shape_units_finite(root, "calibration/se_log", {2}, "1");
  expect_shape_units_finite(root, "calibration/corr_log", {2, 2}, "1");
  for (const char* g : {"phase1", "phase1_mc", "table4_models"})
    for (const auto& [m, u] : {std::pair{"ms_steer", "deg^2"}, std::pair{"ms_delta_l", "deg^2"},
                               std::pair{"ms_lat", "ft^2"}, std::pair{"ms_yaw", "deg^2"}})
      expect_shape_units_finite(root, std::string(g) + "/" + m, ten, u);
  for (const auto& [m, u] :
       {std::pair{"k_y", "deg/ft"}, std::pair{"k_psi", "deg/deg"}, std::pair{"y0", "ft"},
        std::pair{"psi0", "deg"}, std::pair{"ms_delta_h", "deg^2"}, std::pair{"ms_y_m", "ft^2"},
        std::pair{"ms_steer", "deg^2"}, std::pair{"ms_delta_l", "deg^2"},
        std::pair{"ms_lat", "ft^2"}, std::pair{"ms_yaw", "deg^2"}})
    expect_shape_units_finite(root, std::string("phase2/") + m, ten, u);
  for (const char* g : {"thesis", "drivepop"})
    for (const char* m : {"b", "r", "t", "p"})
      expect_shape_units_finite(root, std::string("table6/") + g + "/" + m, three, "1");
  // The calibration in the file is section 2's fit on Table 3 (gain_scale 9.0e-4 to 3 digits);
  // the environment of Phase 1's Monte Carlo and Phase 2 is the engine's default, written as
  // such, and Phase 2 says which reading of the low-pass column it matched.
  EXPECT_NEAR(root.open_dataset("calibration/gain_scale").read<double>().data.at(0), 9.0e-4,
              0.005 * 9.0e-4);
  const h5::Group env = root.open_group("environment");
  EXPECT_EQ(env.string_attribute("name"), "default");
  EXPECT_EQ(env.string_attribute("gust_spectrum"), "band_pass");
  EXPECT_EQ(env.string_attribute("gust_entry"), "steering");
  EXPECT_EQ(env.string_attribute("low_pass_reading"), "steer_lp");
  EXPECT_EQ(root.open_group("phase2").string_attribute("low_pass_reading"), "steer_lp");
  for (const auto& [m, u] :
       {std::pair{"gain_scale", "1"}, std::pair{"gust_ms", "deg^2"},
        std::pair{"gust_corner_rad_per_s", "rad/s"}, std::pair{"gust_damping", "1"}})
    expect_shape_units_finite(root, std::string("environment/") + m, scalar, u);
  EXPECT_DOUBLE_EQ(root.open_dataset("environment/gain_scale").read<double>().data.at(0),
                   engine::CarsonParams{}.gain_scale);

  std::ifstream in(report);
  std::stringstream text;
  text << in.rdbuf();
  const std::string md = text.str();
  for (const char* h :
       {"## Table 2", "## Calibration", "## Environment", "## Table 3", "## Table 4", "## Table 5",
        "## Table 6", "not identified", "`--environment default`", "MS steer_lp"})
    EXPECT_NE(md.find(h), std::string::npos) << h;
  // No NaN or infinity printed anywhere (words, not substrings of other words).
  EXPECT_FALSE(std::regex_search(md, std::regex(R"(\b(nan|inf|infinity)\b)", std::regex::icase)));
  fs::remove_all(dir);
}

TEST(Reproduce, RefusesABadOutputPathWithOneLine) {
  const fs::path dir = temp_dir("drivepop_reproduce_bad");
  for (const std::string opt : {"--out", "--report"}) {
    const Result r = run("reproduce " + opt + " " + (dir / "no/such/x").string());
    EXPECT_EQ(r.status, 2) << opt;
    EXPECT_NE(r.out.find("does not exist"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(opt), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
  const Result r = run("reproduce --gust-corner-max 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  const Result e = run("reproduce --environment table5");
  EXPECT_EQ(e.status, 2);
  EXPECT_NE(e.out.find("--environment"), std::string::npos) << e.out;
  EXPECT_EQ(std::count(e.out.begin(), e.out.end(), '\n'), 1) << e.out;
  fs::remove_all(dir);
}
