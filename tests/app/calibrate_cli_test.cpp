// `drivepop calibrate --joint`: a reduced run prints the fit's row and residual tables (Table 3
// alone, literal reading, first-order gust: the Table-3-only calibration's rms log error,
// 0.2142, as docs/science/calibration.md gives it), and bad arguments are refused with one line.
#include <gtest/gtest.h>

#include <string>

#include "run_binary.hpp"

using drivepop::test::Result;
using drivepop::test::run;

TEST(CalibrateCli, QuickTable3FitReproducesTheTable3Calibration) {
  const Result r =
      run("calibrate --joint --quick --tables 3 --reading delta_l --spectrum first_order "
          "--mc-evaluations 0 --threads 1");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("| delta_l | first_order, steering (deg^2) | 3 | 30 | quasi_linear |"),
            std::string::npos)
      << r.out;
  // The reduced search lands on the same optimum (the corner at its bound 30 rad/s).
  EXPECT_NE(r.out.find("30 (bound) | 0.2142 | 0.2142 | nan |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("**delta_l, first_order, steering (deg^2), tables 3**"), std::string::npos)
      << r.out;
}

// --at-defaults: no search, the engine's default environment evaluated; on Table 3 (exact,
// Lyapunov) under the default reading steer_lp its rms log error is docs/science/calibration.md's
// 0.1337. --at-table3-fit evaluates the Table-3-only calibration's environment: under the
// literal reading it is that calibration rounded to three digits (rms 0.2142).
TEST(CalibrateCli, AtDefaultsEvaluatesTheEngineDefaultsWithoutAFit) {
  const Result r = run("calibrate --joint --at-defaults --tables 3 --threads 1");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("| steer_lp | band_pass, steering (deg^2) | 3 | 30 | fixed, monte_carlo | "
                       "0.000726 | 0.339 | 1 | 0.1337 | 0.1337 | nan |"),
            std::string::npos)
      << r.out;
  const Result t =
      run("calibrate --joint --at-table3-fit --tables 3 --reading delta_l --threads 1");
  ASSERT_EQ(t.status, 0) << t.out;
  EXPECT_NE(t.out.find("| fixed, monte_carlo | 0.0009 | 0.08633 | 30 | 0.2142 | 0.2142 | nan |"),
            std::string::npos)
      << t.out;
  EXPECT_EQ(run("calibrate --joint --at-defaults --spectrum band_pass").status, 2);
  EXPECT_EQ(run("calibrate --joint --at-defaults --at-table3-fit").status, 2);
}

TEST(CalibrateCli, RefusesBadArguments) {
  EXPECT_EQ(run("calibrate --reading delta_l").status, 2);  // --joint is required
  const Result r = run("calibrate --joint --reading literal");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--reading"), std::string::npos) << r.out;
  EXPECT_EQ(run("calibrate --joint --tables 4").status, 2);
  const Result s = run("calibrate --joint --spectrum pink");
  EXPECT_EQ(s.status, 2) << s.out;
  EXPECT_NE(s.out.find("--spectrum"), std::string::npos) << s.out;
  EXPECT_EQ(run("calibrate --joint --entry roof").status, 2);
}
