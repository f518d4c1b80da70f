// Tests of population/src/model.cpp: subject files, the full fit on Table 4, bootstrap.
#include "drivepop/population/model.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

namespace dp = drivepop::population;

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = (std::filesystem::temp_directory_path() / ("drivepop_pop_" + name)).string();
  std::ofstream(path) << text;
  return path;
}

std::string table_error_of(const std::string& path) {
  try {
    dp::read_subjects_csv(path);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

const char* kHeader = "subject,k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m\n";
std::string rows(int n) {
  std::string s;
  for (int i = 0; i < n; ++i)
    s += std::to_string(i + 1) + ",0." + std::to_string(5 + i) + ",1.2,0.5,0.3,0.08,0.2\n";
  return s;
}
}  // namespace

TEST(Subjects, EmbeddedTableFour) {
  const auto s = dp::carson1975_subjects();
  EXPECT_EQ(s.values.rows(), 10);
  EXPECT_EQ(s.source, "embedded:carson1975_table4_phase2_parameters");
  EXPECT_DOUBLE_EQ(s.tau, 0.5);
  EXPECT_DOUBLE_EQ(s.values(4, 0), 1.10);  // subject 5's k_y
  EXPECT_EQ(s.ids[9], "10");
}

TEST(Subjects, BadFilesAreRefusedWithFileLineColumnValueAndRule) {
  {
    const auto p = write_temp("neg.csv", std::string("# comment\n") + kHeader + rows(5) +
                                             "6,0.7,-1.5,0.5,0.3,0.08,0.2\n");
    const auto e = table_error_of(p);
    EXPECT_NE(e.find(p + ":8:"), std::string::npos) << e;
    EXPECT_NE(e.find("'k_psi'"), std::string::npos) << e;
    EXPECT_NE(e.find("-1.5"), std::string::npos) << e;
    EXPECT_NE(e.find(">= 0"), std::string::npos) << e;
  }
  {
    const auto p = write_temp("missing.csv", "k_y,k_psi,y0,psi0,ms_delta_h\n1,1,1,1,1\n");
    EXPECT_NE(table_error_of(p).find("missing column 'ms_y_m'"), std::string::npos)
        << table_error_of(p);
  }
  {
    const auto p =
        write_temp("unknown.csv", std::string("k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m,age\n"));
    EXPECT_NE(table_error_of(p).find("unknown column 'age'"), std::string::npos)
        << table_error_of(p);
  }
  {
    const auto p = write_temp("few.csv", kHeader + rows(3));
    EXPECT_NE(table_error_of(p).find("3 subject rows violate n >= 5"), std::string::npos)
        << table_error_of(p);
  }
  {
    const auto p = write_temp("text.csv", kHeader + rows(5) + "6,fast,1.2,0.5,0.3,0.08,0.2\n");
    const auto e = table_error_of(p);
    EXPECT_NE(e.find(p + ":7:"), std::string::npos) << e;
    EXPECT_NE(e.find("'fast'"), std::string::npos) << e;
  }
  {
    const auto p = write_temp("tau.csv",
                              "k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m,tau\n"
                              "0.5,1,0.5,0.3,0.1,0.2,0.5\n0.6,1,0.5,0.3,0.1,0.2,0.5\n"
                              "0.7,1,0.5,0.3,0.1,0.2,0.4\n0.8,1,0.5,0.3,0.1,0.2,0.5\n"
                              "0.9,1,0.5,0.3,0.1,0.2,0.5\n");
    const auto e = table_error_of(p);
    EXPECT_NE(e.find(p + ":4:"), std::string::npos) << e;
    EXPECT_NE(e.find("tau equal for every subject"), std::string::npos) << e;
  }
  {
    const auto p = write_temp("ok.csv", std::string("k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m,tau\n") +
                                            "0.5,1,0.5,0.3,0.1,0.2,0.4\n0.6,1,0.5,0.3,0.1,0.2,0.4\n"
                                            "0.7,1,0.5,0.3,0.1,0.2,0.4\n0.8,1,0.5,0.3,0.1,0.2,0.4\n"
                                            "0.9,1,0.5,0.3,0.1,0.2,0.4\n");
    const auto s = dp::read_subjects_csv(p);
    EXPECT_DOUBLE_EQ(s.tau, 0.4);
    EXPECT_EQ(s.values.rows(), 5);
  }
}

TEST(Fit, TableFourGivesAValidModelWithBootstrapIntervals) {
  dp::FitOptions o;
  o.bootstrap_resamples = 1000;
  const auto m = dp::fit_population(dp::carson1975_subjects(), o);
  if (::testing::Test::HasFailure()) return;
  std::cout << dp::format_fit_report(m);
  EXPECT_EQ(m.bootstrap.resamples, 1000u);
  EXPECT_LT(m.bootstrap.failed, 50u) << m.bootstrap.first_failure;
  EXPECT_DOUBLE_EQ(m.marginals[2].p_zero, 0.1);  // y0
  EXPECT_DOUBLE_EQ(m.marginals[3].p_zero, 0.2);  // psi0
  EXPECT_DOUBLE_EQ(m.marginals[0].p_zero, 0.0);
  for (std::size_t j = 0; j < dp::kNumFree; ++j) {
    const auto& mg = m.marginals[j];
    // The chosen family has the least AICc among the candidates that fitted.
    double best = 1e300;
    for (const auto& c : mg.candidates)
      if (c.ok) best = std::min(best, c.aicc);
    for (const auto& c : mg.candidates)
      if (c.ok && c.family == mg.continuous.family) {
        EXPECT_EQ(c.aicc, best);
      }
    // Percentile intervals contain the full-sample estimates.
    for (std::size_t q = 0; q < mg.continuous.params.size(); ++q) {
      EXPECT_LE(m.bootstrap.params[j][q].lower, mg.continuous.params[q]) << mg.name << " " << q;
      EXPECT_GE(m.bootstrap.params[j][q].upper, mg.continuous.params[q]) << mg.name << " " << q;
    }
    EXPECT_LE(m.bootstrap.p_zero[j].lower, mg.p_zero);
    EXPECT_GE(m.bootstrap.p_zero[j].upper, mg.p_zero);
  }
  EXPECT_DOUBLE_EQ(m.bootstrap.p_zero[0].upper, 0.0);
  EXPECT_GT(m.bootstrap.p_zero[3].upper, 0.2);
  // k_y with ms_delta_h: the interval of the copula correlation excludes 0.
  EXPECT_GT(m.bootstrap.correlation_lower(0, 4), 0.0);
  EXPECT_LE(m.bootstrap.correlation_lower(0, 4), m.copula.correlation(0, 4));
  EXPECT_GE(m.bootstrap.correlation_upper(0, 4), m.copula.correlation(0, 4));
}

TEST(Fit, BootstrapDoesNotDependOnThreads) {
  dp::FitOptions o;
  o.bootstrap_resamples = 200;
  o.seed = 7;
  const auto s = dp::carson1975_subjects();
  dp::PopulationModel a, b;
  tbb::task_arena(1).execute([&] { a = dp::fit_population(s, o); });
  tbb::task_arena(2).execute([&] { b = dp::fit_population(s, o); });
  for (std::size_t j = 0; j < dp::kNumFree; ++j)
    for (std::size_t q = 0; q < a.bootstrap.params[j].size(); ++q) {
      EXPECT_EQ(a.bootstrap.params[j][q].lower, b.bootstrap.params[j][q].lower);
      EXPECT_EQ(a.bootstrap.params[j][q].upper, b.bootstrap.params[j][q].upper);
    }
  EXPECT_EQ(a.bootstrap.correlation_lower, b.bootstrap.correlation_lower);
}

TEST(Fit, ForcedFamilyAndInvalidOptions) {
  dp::FitOptions o;
  o.bootstrap_resamples = 0;
  o.force[0] = true;
  o.forced[0] = dp::Family::kWeibull;
  const auto m = dp::fit_population(dp::carson1975_subjects(), o);
  EXPECT_EQ(m.marginals[0].continuous.family, dp::Family::kWeibull);
  o.ci_level = 1.5;
  try {
    dp::fit_population(dp::carson1975_subjects(), o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ci_level = 1.5 violates"), std::string::npos) << e.what();
  }
}
