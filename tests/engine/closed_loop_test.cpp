// The closed loop's stationary covariance against an independent SciPy computation
// (tests/engine/reference_linear_loop.csv, see docs/science/model.md).
#include "drivepop/engine/closed_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "drivepop/engine/linear.hpp"
#include "drivepop/engine/stability.hpp"

using namespace drivepop::engine;

namespace {

struct RefRow {
  std::vector<double> v;
  bool has_ms;
};

std::vector<RefRow> read_reference() {
  std::ifstream in(std::string(DRIVEPOP_TEST_DATA_DIR) + "/reference_linear_loop.csv");
  std::vector<RefRow> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::stringstream ss(line);
    std::string f;
    RefRow r{{}, true};
    while (std::getline(ss, f, ',')) {
      if (f.empty()) {
        r.has_ms = false;
        r.v.push_back(NAN);
      } else {
        r.v.push_back(std::stod(f));
      }
    }
    while (r.v.size() < 18) r.v.push_back(NAN);
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST(ClosedLoop, StationaryCovarianceMatchesIndependentScipyReference) {
  const auto rows = read_reference();
  ASSERT_EQ(rows.size(), 7u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& v = rows[i].v;
    // k_y,k_psi,tau,speed,gain_scale,a,b,c,k1,ms_delta_h,gust_ms,gust_corner,ms_y_m,y_m_corner,
    // ms_lat,ms_yaw,ms_delta_l,max_real_eig
    CarsonParams p;
    p.speed_ft_per_s = v[3];
    p.gain_scale = v[4];
    p.a = v[5];
    p.b = v[6];
    p.c = v[7];
    p.k1 = v[8];
    Driver d{v[0], v[1], 0.0, 0.0, v[2], v[9], v[12]};
    Environment env;
    env.gust.spectrum = GustSpectrum::kFirstOrder;  // the reference's w / (s + w) gust
    env.gust.ms = v[10];
    env.gust.corner_rad_per_s = v[11];
    env.drift.corner_rad_per_s = v[13];
    const Vehicle veh = Vehicle::carson(p);
    EXPECT_NEAR(linear_stability(veh, d).max_real, v[17], 1e-5) << "row " << i;
    const ClosedLoop loop(veh, d, env, SimulationOptions{});
    if (!rows[i].has_ms) {
      EXPECT_THROW(loop.stationary_continuous(), std::domain_error) << "row " << i;
      continue;
    }
    const StationaryMoments m = loop.stationary_continuous();
    EXPECT_NEAR(m.ms_lat / v[14], 1.0, 1e-5) << "row " << i;
    EXPECT_NEAR(m.ms_yaw / v[15], 1.0, 1e-5) << "row " << i;
    EXPECT_NEAR(m.ms_delta_l / v[16], 1.0, 1e-5) << "row " << i;
    EXPECT_NEAR(m.ms_delta_h, v[9], 1e-9 + 1e-9 * v[9]) << "row " << i;
  }
}

TEST(ClosedLoop, NoiseFiltersAreScaledToTheirMeanSquares) {
  Driver d{0.5, 1.0, 0.0, 0.0, 0.5, 0.07, 0.2};
  Environment env;
  env.gust.spectrum = GustSpectrum::kFirstOrder;  // one gust state, Pf(3, 3)
  env.gust.ms = 0.3;
  const ClosedLoop loop(thesis_vehicle(), d, env, SimulationOptions{});
  const Eigen::Index i = loop.i_make_work();
  const Eigen::MatrixXd Pf =
      lyapunov_continuous(loop.A().block(i, i, 4, 4), loop.Q().block(i, i, 4, 4));
  const Eigen::RowVectorXd ch = loop.c_delta_h().segment(i, 4);
  EXPECT_NEAR((ch * Pf * ch.transpose())(0, 0), 0.07, 1e-12);
  EXPECT_NEAR(Pf(2, 2), 0.2, 1e-12);  // y_m
  EXPECT_NEAR(Pf(3, 3), 0.3, 1e-12);  // gust
}

TEST(ClosedLoop, SampledLoopSitsSlightlyAboveContinuous) {
  // Holding delta_L0 over a step adds about dt/2 of delay (docs/science/model.md): at dt = 0.01 s
  // the sampled loop's mean squares are within a few percent above the continuous ones.
  Driver d{0.48, 1.0, 0.0, 0.0, 0.5, 0.0552, 0.0};
  const ClosedLoop loop(thesis_vehicle(), d, Environment{}, SimulationOptions{});
  const StationaryMoments c = loop.stationary_continuous(), s = loop.stationary_discrete();
  for (auto [sc, cc] :
       {std::pair{s.ms_lat, c.ms_lat}, {s.ms_yaw, c.ms_yaw}, {s.ms_delta_l, c.ms_delta_l}}) {
    EXPECT_GT(sc / cc, 1.0);
    EXPECT_LT(sc / cc, 1.03);
  }
}

// The engine refuses a parameter naming the field of its struct, the value and the rule, in its
// own words: no configuration key (analysis's configuration maps the field to its key).
TEST(ClosedLoop, ValidationNamesTheFieldNotAKey) {
  SimulationOptions so;
  so.dt_s = -0.01;
  try {
    ClosedLoop(thesis_vehicle(), Driver{0.5, 1, 0, 0, 0.5, 0, 0}, Environment{}, so);
    FAIL();
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.field(), Field::kDtS);
    EXPECT_EQ(std::get<double>(e.value()), -0.01);
    EXPECT_EQ(e.kind(), ParameterError::RuleKind::kCondition);
    EXPECT_EQ(e.rule(), "0 < dt_s <= 1");
    EXPECT_STREQ(e.what(), "SimulationOptions::dt_s = -0.01 violates 0 < dt_s <= 1");
  }
  Environment env;
  env.gust.ms = -1;
  try {
    validate(env);
    FAIL();
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.field(), Field::kGustMs);
    EXPECT_EQ(std::get<double>(e.value()), -1.0);
    EXPECT_EQ(e.rule(), "ms >= 0");
    EXPECT_EQ(e.rule([](Field) { return std::string("x"); }), "x >= 0");
    EXPECT_STREQ(e.what(), "GustSpec::ms = -1 violates ms >= 0");
  }
  so = SimulationOptions{};
  so.vehicle_width_ft = 20.0;  // wider than the lane: the rule names the lane's width too
  try {
    validate(so);
    FAIL();
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.field(), Field::kVehicleWidthFt);
    EXPECT_EQ(e.operands(), (std::vector<Field>{Field::kVehicleWidthFt, Field::kLaneWidthFt}));
    EXPECT_EQ(e.rule(), "0 < vehicle_width_ft < lane_width_ft");
  }
  env = Environment{};
  env.gust.corner_rad_per_s = 1e300;  // finite, but the band-pass filter's w^2 overflows
  try {
    validate(env);
    FAIL();
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.field(), Field::kGustCornerRadPerS);
    EXPECT_EQ(e.kind(), ParameterError::RuleKind::kRequirement);
    EXPECT_EQ(std::string(e.what()).rfind("GustSpec::corner_rad_per_s = 1e+300 violates: the gust "
                                          "filter's coefficients",
                                          0),
              0u)
        << e.what();
  }
}

// Every field's refusal, non-finite values included, is worded without a configuration key (a
// dotted section.name) and names its own struct and member first.
TEST(ClosedLoop, NoRefusalNamesAConfigurationKey) {
  const std::vector<std::string> sections = {"simulation.",      "gust.", "make_work.",
                                             "reference_drift.", "lane.", "measures."};
  const double nan = std::nan("");
  std::vector<std::pair<Field, std::string>> seen;
  const auto check = [&](auto&& run) {
    try {
      run();
      ADD_FAILURE() << "accepted";
    } catch (const ParameterError& e) {
      const std::string what = e.what();
      for (const auto& s : sections) EXPECT_EQ(what.find(s), std::string::npos) << what;
      EXPECT_EQ(what.rfind(
                    std::string(struct_name(e.field())) + "::" + member_name(e.field()) + " = ", 0),
                0u)
          << what;
      seen.emplace_back(e.field(), what);
    }
  };
  const std::vector<double GustSpec::*> gust = {&GustSpec::ms,
                                                &GustSpec::corner_rad_per_s,
                                                &GustSpec::damping,
                                                &GustSpec::step_deg,
                                                &GustSpec::step_time_s,
                                                &GustSpec::sine_amplitude_deg,
                                                &GustSpec::sine_freq_rad_per_s};
  for (const auto m : gust)
    check([&] {
      Environment e;
      e.gust.*m = nan;
      validate(e);
    });
  check([&] {
    Environment e;
    e.make_work.low_rad_per_s = -1;
    validate(e);
  });
  check([&] {
    Environment e;
    e.make_work.high_rad_per_s = 0.5;
    validate(e);
  });
  check([&] {
    Environment e;
    e.drift.corner_rad_per_s = 0;
    validate(e);
  });
  const std::vector<double SimulationOptions::*> sim = {&SimulationOptions::dt_s,
                                                        &SimulationOptions::warmup_s,
                                                        &SimulationOptions::duration_s,
                                                        &SimulationOptions::divergence_bound_ft,
                                                        &SimulationOptions::lane_margin_ft,
                                                        &SimulationOptions::reversal_gap_deg,
                                                        &SimulationOptions::lane_width_ft,
                                                        &SimulationOptions::vehicle_width_ft,
                                                        &SimulationOptions::reversal_lowpass_hz};
  for (const auto m : sim)
    check([&] {
      SimulationOptions o;
      o.*m = -1;
      validate(o);
    });
  ASSERT_EQ(seen.size(), 19u);
  EXPECT_EQ(seen[0].second, "GustSpec::ms = nan violates finite value");
  EXPECT_EQ(seen[8].first, Field::kMakeWorkHighRadPerS);
  EXPECT_EQ(seen[8].second,
            "MakeWorkSpec::high_rad_per_s = 0.5 violates high_rad_per_s > low_rad_per_s");
  EXPECT_EQ(seen[9].first, Field::kDriftCornerRadPerS);
  EXPECT_EQ(seen.back().second,
            "SimulationOptions::reversal_lowpass_hz = -1 violates 0 < reversal_lowpass_hz < 1 / (2 "
            "dt_s) (Nyquist)");
}

// The process noise factorises exactly per source (Van Loan is linear in Q for a fixed A), the
// drift's factor is exactly rank 1, and truncating make-work and gust to two eigenvectors each
// (five normals a step) moves the stationary mean squares of the sampled loop by less than
// 5e-5 relative (measured: at most 2.9e-6, on the bicycle; docs/performance.md). The steppers
// realise the truncated Qd, so stationary_discrete() (the MC tests' exact reference) uses it.
TEST(ClosedLoop, PerSourceNoiseFactorsAndTheirTruncation) {
  struct C {
    Vehicle v;
    Driver d;
    Environment e;
  };
  // First-order gusts (one gust state, unit_qd below): white-ish (the Table-3 fit's 30 rad/s)
  // and slow.
  Environment fast_gust;
  fast_gust.gust.spectrum = GustSpectrum::kFirstOrder;
  fast_gust.gust.ms = 2.59;
  fast_gust.gust.corner_rad_per_s = 30.0;
  Environment slow_gust = fast_gust;
  slow_gust.gust.ms = 0.3;
  slow_gust.gust.corner_rad_per_s = 1.0;
  const std::vector<C> cs = {
      {thesis_vehicle(), Driver{0.54, 1.13, 0.0, 0.0, 0.5, 0.0552, 0.1847}, fast_gust},
      {thesis_vehicle(), Driver{0.9, 1.4, 0.0, 0.0, 0.35, 0.1, 0.4}, slow_gust},
      {Vehicle::bicycle(BicycleParams{}), Driver{0.3, 0.9, 0, 0, 0.4, 0.08, 0.1}, fast_gust},
      {Vehicle::double_integrator({0.5, 1.17}), Driver{0.5, 0.8, 0, 0, 0.5, 0.03, 0.02},
       slow_gust}};
  for (const auto& c : cs) {
    const ClosedLoop loop(c.v, c.d, c.e, SimulationOptions{});
    const auto& u = loop.unit_noise();
    ASSERT_EQ(loop.L().cols(), ClosedLoop::kNoiseNormals);
    // Exact per-source decomposition of the full covariance, from independent unit solves.
    const Eigen::Index n = loop.states();
    auto unit_qd = [&](Eigen::Index i, double density) {
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(n, n);
      Q(i, i) = density;
      return van_loan_covariance(loop.A(), Q, loop.options().dt_s);
    };
    const double beta = c.e.make_work.high_rad_per_s - c.e.make_work.low_rad_per_s;
    const Eigen::MatrixXd Qmw = unit_qd(loop.i_make_work() + 1, 2.0 / beta),
                          Qdr = unit_qd(loop.i_y_m(), 2.0 * c.e.drift.corner_rad_per_s),
                          Qg = unit_qd(loop.i_gust(), 2.0 * c.e.gust.corner_rad_per_s);
    const Eigen::MatrixXd sum = c.d.ms_delta_h * Qmw + c.d.ms_y_m * Qdr + loop.ms_gust() * Qg;
    EXPECT_LT((sum - loop.Qd_full()).norm(), 1e-12 * loop.Qd_full().norm());
    EXPECT_LT((u.drift * u.drift.transpose() - Qdr).norm(), 1e-14 * Qdr.norm());
    // Each two-column factor keeps the best rank-2 part: what it drops is small.
    EXPECT_LT((u.make_work * u.make_work.transpose() - Qmw).norm(), 1e-3 * Qmw.norm());
    EXPECT_LT((u.gust * u.gust.transpose() - Qg).norm(), 1e-2 * Qg.norm());
    EXPECT_LT((loop.L() * loop.L().transpose() - loop.Qd()).norm(), 1e-15 * loop.Qd().norm());
    // Stationary mean squares with the truncated against the full Qd.
    const Eigen::MatrixXd Ac = loop.linear_closed_loop_discrete();
    const StationaryMoments full =
        loop.moments_from_covariance(lyapunov_discrete(Ac, loop.Qd_full()));
    const StationaryMoments trunc = loop.stationary_discrete();
    const double pairs[][2] = {
        {full.ms_lat, trunc.ms_lat},           {full.ms_yaw, trunc.ms_yaw},
        {full.ms_delta_l, trunc.ms_delta_l},   {full.ms_steer, trunc.ms_steer},
        {full.ms_steer_lp, trunc.ms_steer_lp}, {full.ms_steer_hp, trunc.ms_steer_hp},
        {full.ms_delta_h, trunc.ms_delta_h}};
    double worst = 0;
    for (const auto& p : pairs) {
      EXPECT_LT(std::abs(p[1] / p[0] - 1.0), 5e-5) << p[0] << " vs " << p[1];
      worst = std::max(worst, std::abs(p[1] / p[0] - 1.0));
    }
    std::printf("truncation: worst relative change of a stationary mean square %.2e\n", worst);
  }
}

namespace {

// The noise gust's power spectrum from the loop's own matrices: |c_gust (jw - A_g)^-1 b|^2 over
// the gust's filter states (uncoupled from the rest of the loop).
double gust_psd(const ClosedLoop& loop, double w) {
  using cd = std::complex<double>;
  const Eigen::Index n = loop.states();
  const Eigen::MatrixXcd M = cd(0, w) * Eigen::MatrixXcd::Identity(n, n) - loop.A().cast<cd>();
  Eigen::VectorXcd b = Eigen::VectorXcd::Zero(n);
  const Eigen::Index input = loop.gust_states() == 1 ? loop.i_gust() : n - 1;
  b(input) = 1.0;
  const cd h = (loop.c_gust().cast<cd>() * M.partialPivLu().solve(b))(0);
  return std::norm(h);
}

}  // namespace

// Each gust spectrum has the shape its documentation gives (PSD ratios against the analytic
// |H(jw)|^2 at three frequencies) and mean square gust.ms (Lyapunov), and only the gust's
// states depend on the spectrum's order.
TEST(ClosedLoop, GustSpectraHaveTheirShapeAndMeanSquare) {
  const Driver d{0.5, 1.0, 0.0, 0.0, 0.5, 0.07, 0.2};
  const double w = 1.3, z = 0.4;
  auto analytic = [&](GustSpectrum s, double f) {
    const double den = (w * w - f * f) * (w * w - f * f) + 4 * z * z * w * w * f * f;
    switch (s) {
      case GustSpectrum::kFirstOrder:
        return w * w / (w * w + f * f);
      case GustSpectrum::kSecondOrder:
        return w * w * w * w / den;
      case GustSpectrum::kBandPass:
        return 4 * z * z * w * w * f * f / den;
    }
    return 0.0;
  };
  for (GustSpectrum s :
       {GustSpectrum::kFirstOrder, GustSpectrum::kSecondOrder, GustSpectrum::kBandPass}) {
    SCOPED_TRACE(to_string(s));
    Environment env;
    env.gust.spectrum = s;
    env.gust.ms = 0.37;
    env.gust.corner_rad_per_s = w;
    env.gust.damping = z;
    const ClosedLoop loop(thesis_vehicle(), d, env, SimulationOptions{});
    EXPECT_EQ(loop.gust_states(), s == GustSpectrum::kFirstOrder ? 1 : 2);
    EXPECT_EQ(loop.states(), 4 + 5 + loop.gust_states());
    const Eigen::MatrixXd P = lyapunov_continuous(loop.linear_closed_loop_continuous(), loop.Q());
    EXPECT_NEAR((loop.c_gust() * P * loop.c_gust().transpose())(0, 0), 0.37, 1e-9);
    const double f0 = 0.5, f1 = w, f2 = 4.0;
    for (double f : {f0, f2})
      EXPECT_NEAR(gust_psd(loop, f) / gust_psd(loop, f1), analytic(s, f) / analytic(s, f1), 1e-9)
          << "at " << f << " rad/s";
    // The initial draw's factor gives the filter's stationary covariance.
    const Eigen::MatrixXd L0g = loop.unit_noise().initial_gust;
    const Eigen::MatrixXd P0 = 0.37 * L0g * L0g.transpose();
    for (Eigen::Index i : {loop.i_gust(), loop.states() - 1}) {
      if (loop.gust_states() == 1 && i != loop.i_gust()) continue;
      EXPECT_NEAR(P0(i, i), P(i, i), 1e-9 * P(i, i)) << "state " << i;
    }
  }
}

// Eq. 27's psi = k1 dy/dt makes y and psi uncorrelated for a gust at the steering or as a
// lateral force (the heading follows the path); a side slip moves the path without turning the
// car, so the gust part breaks it (docs/science/calibration.md, Disagreement 1): rho = -0.55 here,
// the bound 0.05 only says "clearly not zero".
TEST(ClosedLoop, OnlyASideSlipGustCorrelatesLateralPositionAndYaw) {
  const Driver d{0.5, 1.0, 0.0, 0.0, 0.5, 0.07, 0.0};
  for (GustEntry e : {GustEntry::kSteering, GustEntry::kLateralForce, GustEntry::kSideSlip}) {
    SCOPED_TRACE(to_string(e));
    Environment env;
    env.gust.entry = e;
    env.gust.ms = 0.3;
    env.gust.corner_rad_per_s = 2.0;
    const ClosedLoop loop(thesis_vehicle(), d, env, SimulationOptions{});
    const Eigen::MatrixXd P = lyapunov_continuous(loop.linear_closed_loop_continuous(), loop.Q());
    const double yy = (loop.c_lat() * P * loop.c_lat().transpose())(0, 0);
    const double pp = (loop.c_yaw() * P * loop.c_yaw().transpose())(0, 0);
    const double rho = (loop.c_lat() * P * loop.c_yaw().transpose())(0, 0) / std::sqrt(yy * pp);
    if (e == GustEntry::kSideSlip)
      EXPECT_GT(std::abs(rho), 0.05);
    else
      EXPECT_NEAR(rho, 0.0, 1e-9);
  }
}

TEST(ClosedLoop, GustEntryTheVehicleCannotTakeIsRefused) {
  CarsonParams no_a;
  no_a.a = 0.0;
  Environment env;
  env.gust.entry = GustEntry::kSideSlip;
  try {
    const ClosedLoop loop(Vehicle::carson(no_a), Driver{0.5, 1.0, 0, 0, 0.5, 0.07, 0.0}, env,
                          SimulationOptions{});
    FAIL() << "accepted";
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.field(), Field::kGustEntry);
    EXPECT_EQ(std::get<std::string>(e.value()), "side_slip");
    EXPECT_EQ(std::string(e.what()).rfind("GustSpec::entry = \"side_slip\" violates: ", 0), 0u)
        << e.what();
  }
  env.gust.entry = GustEntry::kSteering;
  env.gust.damping = 0.0;
  EXPECT_THROW(ClosedLoop(thesis_vehicle(), Driver{0.5, 1.0, 0, 0, 0.5, 0.07, 0.0}, env,
                          SimulationOptions{}),
               std::invalid_argument);
}

// The settings' names read back as their values, and an unknown name is refused in the engine's
// own words, naming no configuration key (configuration reads these settings itself, as enums,
// and names its key).
TEST(ClosedLoop, SettingNamesRoundTripAndRefuseWithoutAKey) {
  for (const GustKind k : {GustKind::kNone, GustKind::kNoise, GustKind::kStep, GustKind::kSine})
    EXPECT_EQ(parse_gust_kind(to_string(k)), k);
  for (const GustSpectrum s :
       {GustSpectrum::kFirstOrder, GustSpectrum::kSecondOrder, GustSpectrum::kBandPass})
    EXPECT_EQ(parse_gust_spectrum(to_string(s)), s);
  for (const GustEntry e : {GustEntry::kSteering, GustEntry::kLateralForce, GustEntry::kSideSlip})
    EXPECT_EQ(parse_gust_entry(to_string(e)), e);
  for (const Precision p : {Precision::kDouble, Precision::kFloat})
    EXPECT_EQ(parse_precision(to_string(p)), p);
  const auto what = [](auto parse) {
    try {
      parse("x");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(what(parse_gust_kind), "unknown gust kind \"x\" (known: noise, step, sine, none)");
  EXPECT_EQ(what(parse_gust_spectrum),
            "unknown gust spectrum \"x\" (known: first_order, second_order, band_pass)");
  EXPECT_EQ(what(parse_gust_entry),
            "unknown gust entry \"x\" (known: steering, lateral_force, side_slip)");
  EXPECT_EQ(what(parse_precision), "unknown precision \"x\" (known: double, float)");
}
