// The joint calibration on Tables 3 and 5 (analysis/src/thesis/thesis_joint.cpp): its objective
// against the Table-3-only objective, the selection of values, common random numbers, the
// quasi-linear against the Monte Carlo Table 5, and recovery of known parameters from data the
// model itself generated.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "drivepop/analysis/thesis/joint.hpp"
#include "drivepop/engine/linear.hpp"
#include "drivepop/engine/quasilinear.hpp"
#include "thesis_fixtures.hpp"

using namespace drivepop;
namespace th = drivepop::analysis::thesis;

namespace {

const th::ThesisData& joint_data() {
  return test::thesis_data();
}
using test::engine_defaults;

}  // namespace

TEST(ThesisJoint, MaskSelectsTablesAndDropsTheSuspectCopies) {
  const auto count = [](const th::JointSelection& s) {
    const auto m = th::joint_mask(s);
    return std::count(m.begin(), m.end(), true);
  };
  EXPECT_EQ(count({}), 60);
  EXPECT_EQ(count({true, false, false}), 30);
  EXPECT_EQ(count({false, true, false}), 30);
  EXPECT_EQ(count({true, true, true}), 56);
  const auto m = th::joint_mask({true, true, true});
  // Table 5 model 9 and 10: low-pass and yaw out, lateral position kept.
  for (std::size_t model : {9u, 10u}) {
    const std::size_t b = 30 + 3 * (model - 1);
    EXPECT_FALSE(m[b]);
    EXPECT_TRUE(m[b + 1]);
    EXPECT_FALSE(m[b + 2]);
  }
  EXPECT_TRUE(m[30 + 3 * 2]);  // model 3's copy is kept
}

// Table 3 alone, literal reading: the same sum as the Table-3-only calibration's objective (an
// independent implementation in thesis_calibration.cpp), value by value.
TEST(ThesisJoint, Table3PartEqualsThePhase1Objective) {
  const th::CalibrationParams p = engine_defaults();
  th::JointOptions opt;
  opt.selection = {true, false, false};
  std::vector<double> rj, r1;
  const double fj = th::joint_objective(p, joint_data(), opt, th::Table5Method::quasi_linear, &rj);
  const double f1 = th::phase1_objective(p, th::phase1_drivers(joint_data(), joint_data().table2),
                                         joint_data().table3, &r1);
  EXPECT_NEAR(fj, f1, 1e-12 * f1);
  ASSERT_EQ(rj.size(), th::kJointValues);
  for (std::size_t i = 0; i < 30; ++i) EXPECT_NEAR(rj[i], r1[i], 1e-12) << i;
  for (std::size_t i = 30; i < 60; ++i) EXPECT_TRUE(std::isnan(rj[i])) << i;
}

// Common random numbers: the Monte Carlo objective is a fixed function of the parameters; and
// its Table 5 residuals agree with the quasi-linear closure's within the closure's error (0.09,
// tests/engine/quasilinear_test.cpp) plus 3 Monte Carlo standard errors of an 8-replicate mean
// (per-run coefficient of variation of these mean squares <= 0.14, so s.e. of ln <= 0.05).
TEST(ThesisJoint, MonteCarloObjectiveIsReproducibleAndNearTheClosure) {
  const th::CalibrationParams p = engine_defaults();
  th::JointOptions opt;
  opt.selection = {false, true, false};
  for (th::LowPassReading reading : {th::LowPassReading::delta_l, th::LowPassReading::steer_lp}) {
    opt.reading = reading;
    std::vector<double> a, b, q;
    const double fa = th::joint_objective(p, joint_data(), opt, th::Table5Method::monte_carlo, &a);
    const double fb = th::joint_objective(p, joint_data(), opt, th::Table5Method::monte_carlo, &b);
    th::joint_objective(p, joint_data(), opt, th::Table5Method::quasi_linear, &q);
    EXPECT_EQ(fa, fb);
    for (std::size_t i = 30; i < 60; ++i) {
      ASSERT_TRUE(std::isfinite(a[i]) && std::isfinite(q[i])) << i;
      EXPECT_LE(std::abs(a[i] - q[i]), 0.09 + 3 * 0.05) << th::to_string(reading) << " " << i;
    }
  }
}

namespace {

// Tables 3 and 5 as the model generates them at known parameters (Table 3 by Lyapunov, Table 5
// by the closure, filtered-steering reading).
th::ThesisData synthetic_tables(const th::CalibrationParams& truth) {
  th::ThesisData d = joint_data();
  const engine::Vehicle v = th::thesis_vehicle(truth);
  const engine::Environment env = th::thesis_environment(truth);
  const std::vector<engine::Driver> p1 = th::phase1_drivers(d, d.table2);
  for (std::size_t i = 0; i < th::kSubjects; ++i) {
    const engine::StationaryMoments m3 =
        engine::ClosedLoop(v, p1[i], env, engine::SimulationOptions{}).stationary_continuous();
    d.table3[i].ms_low = m3.ms_steer_lp;
    d.table3[i].ms_lat = m3.ms_lat;
    d.table3[i].ms_yaw = m3.ms_yaw;
    const engine::StationaryMoments m5 =
        engine::stationary_quasilinear(
            engine::ClosedLoop(v, d.table4[i], env, engine::SimulationOptions{}))
            .moments;
    d.table5[i].ms_low = m5.ms_steer_lp;
    d.table5[i].ms_lat = m5.ms_lat;
    d.table5[i].ms_yaw = m5.ms_yaw;
  }
  return d;
}

// The quasi-linear joint fit under the given gust shape from a start 35 % off in each parameter
// (the start's intensity in the shape's own unit).
th::JointFit fit_from_near(const th::ThesisData& d, const th::CalibrationParams& truth,
                           engine::GustSpectrum spectrum, engine::GustEntry entry) {
  th::JointOptions opt;
  opt.reading = th::LowPassReading::steer_lp;
  opt.spectrum = spectrum;
  opt.entry = entry;
  opt.mc_evaluations = 0;
  const double gs = truth.gain_scale * 1.35;
  opt.search.grid_gain_scale = {gs};
  opt.search.grid_gust_intensity = {truth.gust_intensity() / 1.35 /
                                    th::entry_intensity_scale(entry, gs)};
  opt.search.grid_corner = {truth.gust_corner_rad_per_s * 1.35};
  opt.search.n_starts = 1;
  opt.search.max_evaluations = 150;
  opt.search.tolerance = 1e-12;
  opt.profile_corners.clear();
  return th::calibrate_joint(d, opt);
}

}  // namespace

// Data generated at known parameters with an interior corner: the quasi-linear joint fit under
// the generating gust recovers them (rms log error ~ 0, parameters to 1 %), for the default gust
// (corner 3 rad/s) and for a band-pass side slip and a second-order lateral force (corner
// 1.2 rad/s; the intensities in ft^2/s^2 and ft^2/s^4 times s/rad).
TEST(ThesisJoint, RecoversKnownParametersFromSyntheticTables) {
  using engine::GustEntry;
  using engine::GustSpectrum;
  const th::CalibrationParams truths[] = {
      {1.1e-3, 0.12 * 3.0, 3.0},
      {8e-4, 0.02 * 1.2, 1.2, GustSpectrum::kBandPass, GustEntry::kSideSlip},
      {1e-3, 0.01 * 1.2, 1.2, GustSpectrum::kSecondOrder, GustEntry::kLateralForce}};
  for (const th::CalibrationParams& truth : truths) {
    SCOPED_TRACE(std::string(engine::to_string(truth.gust_spectrum)) + " " +
                 engine::to_string(truth.gust_entry));
    const th::JointFit f =
        fit_from_near(synthetic_tables(truth), truth, truth.gust_spectrum, truth.gust_entry);
    EXPECT_EQ(f.method, th::Table5Method::quasi_linear);
    EXPECT_EQ(f.params.gust_spectrum, truth.gust_spectrum);
    EXPECT_EQ(f.params.gust_entry, truth.gust_entry);
    EXPECT_FALSE(f.corner_at_bound);
    EXPECT_LT(f.rms_log_error, 1e-3);
    EXPECT_NEAR(std::log(f.params.gain_scale / truth.gain_scale), 0.0, 0.01);
    EXPECT_NEAR(std::log(f.params.gust_intensity() / truth.gust_intensity()), 0.0, 0.01);
    EXPECT_NEAR(std::log(f.params.gust_corner_rad_per_s / truth.gust_corner_rad_per_s), 0.0, 0.01);
    EXPECT_TRUE(f.identification.free[2]);
  }
}

// The fit tells gusts apart: tables generated with a band-pass gust at the steering are fitted
// to the noise floor by a band-pass gust and leave a first-order one far off (the spectrum is
// identifiable from Tables 3 and 5, which is what docs/science/calibration.md section 5 relies on).
// Measured: 2.7e-8 against 0.070; 0.03 is the order of the real fits' differences between
// spectra (docs/science/calibration.md section 5), half the measured gap.
TEST(ThesisJoint, AMisSpecifiedGustSpectrumFitsSyntheticTablesWorse) {
  const th::CalibrationParams truth{7.5e-4, 0.3 * 1.0, 1.0, engine::GustSpectrum::kBandPass};
  const th::ThesisData d = synthetic_tables(truth);
  const th::JointFit right =
      fit_from_near(d, truth, engine::GustSpectrum::kBandPass, engine::GustEntry::kSteering);
  const th::JointFit wrong =
      fit_from_near(d, truth, engine::GustSpectrum::kFirstOrder, engine::GustEntry::kSteering);
  EXPECT_LT(right.rms_log_error, 1e-3);
  EXPECT_GT(wrong.rms_log_error, 0.03) << "first order fits band-pass data as well";
}

// The noise floor against an independent computation: for the linear Phase-1 models a 250 s
// mean square of a Gaussian output with autocovariance R has variance (2/T^2) int int R(t-s)^2
// ~ (4/T) int_0^inf R^2, and int_0^inf R(tau)^2 = -(c x c) (A (+) A)^-1 (P c' x P c') with
// A (+) A = A x I + I x A (Kronecker sum); so sd ln MS ~ sqrt(var) / R(0). The Monte Carlo floor
// over Table 3's 30 values (32 replicates each) agrees within 10 % (the sampling error of an rms
// of 30 standard deviations from 32 runs is about 5 %).
TEST(ThesisJoint, NoiseFloorAgreesWithTheLinearLoopsSpectralVariance) {
  const th::CalibrationParams p = engine_defaults();
  th::JointOptions opt;
  opt.selection = {true, false, false};
  const double mc = th::joint_noise_floor(p, joint_data(), opt, 32);
  const engine::Vehicle v = th::thesis_vehicle(p);
  const engine::Environment env = th::thesis_environment(p);
  const double T = opt.mc.sim.duration_s;
  double sum = 0;
  for (const engine::Driver& d : th::phase1_drivers(joint_data(), joint_data().table2)) {
    const engine::ClosedLoop loop(v, d, env, opt.mc.sim);
    const Eigen::MatrixXd A = loop.linear_closed_loop_continuous();
    const Eigen::MatrixXd P = engine::lyapunov_continuous(A, loop.Q());
    const Eigen::Index n = A.rows();
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n * n, n * n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index k = 0; k < n; ++k) {
          S(i * n + k, j * n + k) += A(i, j);
          S(k * n + i, k * n + j) += A(i, j);
        }
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(S);
    for (const Eigen::RowVectorXd* c : {&loop.c_delta_l(), &loop.c_lat(), &loop.c_yaw()}) {
      const Eigen::VectorXd w = P * c->transpose();
      Eigen::VectorXd ww(n * n);
      Eigen::RowVectorXd cc(n * n);
      for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index k = 0; k < n; ++k) {
          ww(i * n + k) = w(i) * w(k);
          cc(i * n + k) = (*c)(i) * (*c)(k);
        }
      const double int_r2 = -cc.dot(lu.solve(ww));
      const double r0 = c->dot(w);
      sum += 4.0 / T * int_r2 / (r0 * r0);
    }
  }
  const double analytic = std::sqrt(sum / 30.0);
  EXPECT_NEAR(mc / analytic, 1.0, 0.10) << "Monte Carlo " << mc << ", spectral " << analytic;
  // A single 250 s mean square is not precise: the floor is of the order of the fits' errors.
  EXPECT_GT(analytic, 0.05);
}

TEST(ThesisJoint, RejectsAnEmptySelection) {
  th::JointOptions opt;
  opt.selection = {false, false, false};
  EXPECT_THROW(th::calibrate_joint(joint_data(), opt), std::invalid_argument);
  EXPECT_THROW(th::parse_low_pass_reading("delta"), std::invalid_argument);
}
