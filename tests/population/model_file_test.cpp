// Tests of population/src/model_file.cpp: exact round trip, refusal of bad model files.
#include "drivepop/population/model_file.hpp"

#include <charconv>

#include <gtest/gtest.h>

#include "drivepop/population/sampler.hpp"

namespace dp = drivepop::population;

namespace {
const dp::PopulationModel& fitted_for_file() {
  static const dp::PopulationModel m = [] {
    dp::FitOptions o;
    o.bootstrap_resamples = 200;
    auto r = dp::fit_population(dp::carson1975_subjects(), o);
    r.software_version = "test";
    return r;
  }();
  return m;
}

std::string model_file_error_of(const std::string& text) {
  try {
    dp::parse_model_toml(text, "model.toml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

// s with the first line that begins with `start` replaced by `line`.
std::string replace_line(std::string s, const std::string& start, const std::string& line) {
  const auto pos = s.find("\n" + start);
  EXPECT_NE(pos, std::string::npos) << start;
  if (pos != std::string::npos) s.replace(pos + 1, s.find('\n', pos + 1) - pos - 1, line);
  return s;
}

bool same_bits(const std::vector<drivepop::engine::Driver>& a,
               const std::vector<drivepop::engine::Driver>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t c = 0; c < drivepop::engine::kDriverColumns.size(); ++c)
      if (std::bit_cast<std::uint64_t>(drivepop::engine::driver_field(a[i], c)) !=
          std::bit_cast<std::uint64_t>(drivepop::engine::driver_field(b[i], c)))
        return false;
  return true;
}
}  // namespace

TEST(ModelFile, RoundTripIsExactAndSamplesTheSameBits) {
  const auto& m = fitted_for_file();
  const std::string text = dp::model_to_toml(m);
  const auto back = dp::parse_model_toml(text, "model.toml");
  EXPECT_EQ(dp::model_to_toml(back), text);
  for (auto method : {dp::SampleMethod::kMonteCarlo, dp::SampleMethod::kLatinHypercube,
                      dp::SampleMethod::kSobol}) {
    dp::SampleOptions o;
    o.n = 500;
    o.seed = 3;
    o.method = method;
    EXPECT_TRUE(same_bits(dp::sample_drivers(m, o), dp::sample_drivers(back, o)))
        << dp::sample_method_name(method);
  }
  dp::SampleOptions o;
  o.n = 50;
  o.populations = 2;
  EXPECT_TRUE(same_bits(dp::sample_drivers(m, o), dp::sample_drivers(back, o)));
}

TEST(ModelFile, UnknownKeysAreRejectedByName) {
  const std::string text = dp::model_to_toml(fitted_for_file());
  auto e = model_file_error_of(replace(text, "[copula]\n", "[copula]\nbogus = 1\n"));
  EXPECT_NE(e.find("copula.bogus: unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("model.toml:"), std::string::npos) << e;
  e = model_file_error_of(replace(text, "[parameters.k_y]\n", "[parameters.k_y]\nshape = 2.0\n"));
  EXPECT_NE(e.find("parameters.k_y.shape: unknown key for family "), std::string::npos) << e;
  EXPECT_NE(e.find(" (allowed here: units, family, "), std::string::npos) << e;
  e = model_file_error_of(
      replace(text, "format_version = 1\n", "format_version = 1\nextra = \"x\"\n"));
  EXPECT_NE(e.find("extra: unknown key"), std::string::npos) << e;
  e = model_file_error_of(text + "\n[parameters.tau]\nfamily = \"gamma\"\n");
  EXPECT_NE(e.find("parameters.tau: unknown key (allowed here: k_y, k_psi, y0, psi0, ms_delta_h, "
                   "ms_y_m)"),
            std::string::npos)
      << e;
}

TEST(ModelFile, BadValuesNameTheKeyAndTheRule) {
  const auto& m = fitted_for_file();
  const std::string text = dp::model_to_toml(m);
  EXPECT_NE(
      model_file_error_of(replace(text, "format = \"drivepop.population\"", "format = \"other\""))
          .find("not a population model"),
      std::string::npos);
  EXPECT_NE(model_file_error_of(replace(text, "format_version = 1", "format_version = 2"))
                .find("format_version: 2 is not supported"),
            std::string::npos);
  // A negative scale parameter of the chosen family.
  const auto& ky = m.marginals[0];
  const auto names = dp::family_parameter_names(ky.continuous.family);
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, ky.continuous.params[1]);
  const std::string line = std::string(names[1]) + " = " + std::string(buf, res.ptr) + "\n";
  auto e = model_file_error_of(
      replace(text,
              "[parameters.k_y]\nunits = \"deg/ft\"\nfamily = \"" +
                  std::string(dp::family_name(ky.continuous.family)) + "\"\n",
              "[parameters.k_y]\nunits = \"deg/ft\"\nfamily = \"" +
                  std::string(dp::family_name(ky.continuous.family)) + "\"\n# x\n"));
  EXPECT_EQ(e, "");
  e = model_file_error_of(replace(text, line, std::string(names[1]) + " = -1.0\n"));
  EXPECT_NE(e.find("parameters.k_y.family"), std::string::npos) << e;
  EXPECT_NE(e.find("violates"), std::string::npos) << e;
  e = model_file_error_of(
      replace(text, "family = \"" + std::string(dp::family_name(ky.continuous.family)),
              "family = \"cauchy"));
  EXPECT_NE(e.find("unknown distribution family 'cauchy'"), std::string::npos) << e;
  // A value of the wrong type, in the configuration's wording at the value's line.
  e = model_file_error_of(replace_line(text, "tau_s = ", "tau_s = \"x\""));
  EXPECT_NE(e.find("model.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find(": provenance.tau_s = \"x\" violates type number"), std::string::npos) << e;
  e = model_file_error_of(replace_line(text, "n_subjects = ", "n_subjects = -3"));
  EXPECT_NE(e.find(": provenance.n_subjects = -3 violates provenance.n_subjects >= 0"),
            std::string::npos)
      << e;
  e = model_file_error_of("format = \"drivepop.population\"\nformat_version = [\n");
  EXPECT_NE(e.find("model.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("TOML syntax error"), std::string::npos) << e;
  // A non-positive-definite correlation.
  dp::PopulationModel bad = m;
  bad.copula.correlation.setConstant(0.999999);
  bad.copula.correlation(0, 1) = bad.copula.correlation(1, 0) = -0.999999;
  bad.copula.correlation.diagonal().setOnes();
  e = model_file_error_of(dp::model_to_toml(bad));
  EXPECT_NE(e.find("copula.correlation: is not positive definite"), std::string::npos) << e;
}
