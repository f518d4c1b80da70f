// Vehicle state-space models against their transfer functions and textbook steady states.
#include "drivepop/engine/vehicle.hpp"

#include <gtest/gtest.h>

#include <string>

#include <cmath>
#include <complex>

using namespace drivepop::engine;
using cd = std::complex<double>;

namespace {
cd response(const Vehicle& v, const Eigen::RowVectorXd& c, cd s) {
  const Eigen::Index n = v.states();
  const Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - v.A().cast<cd>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(v.B().cast<cd>());
  return (c.cast<cd>() * x)(0);
}
}  // namespace

TEST(Vehicle, CarsonMatchesEq27TransferFunction) {
  CarsonParams p;
  p.gain_scale = 2e-3;
  const Vehicle v = Vehicle::carson(p);
  // Eq. 27: Y/D = 1.96 u (2 s + 21) / (s^2 (s^2 + 1.6 s + 7)), scaled; Psi = 1.17 s Y.
  for (cd s : {cd(0, 0.3), cd(0, 1.0), cd(0.2, 2.5), cd(0, 10.0)}) {
    const cd Y = p.gain_scale * 1.96 * p.speed_ft_per_s * (2.0 * s + 21.0) /
                 (s * s * (s * s + 1.6 * s + 7.0));
    EXPECT_LT(std::abs(response(v, v.c_lat(), s) - Y), 1e-12 * std::abs(Y));
    EXPECT_LT(std::abs(response(v, v.c_yaw(), s) - 1.17 * s * Y), 1e-12 * std::abs(s * Y));
    EXPECT_LT(std::abs(response(v, v.c_acc(), s) + v.d_acc() - s * s * Y),
              1e-10 * std::abs(s * s * Y));
  }
}

TEST(Vehicle, DoubleIntegratorMatchesEqs7And8) {
  const Vehicle v = Vehicle::double_integrator({0.8, 1.17});
  for (cd s : {cd(0, 0.5), cd(0.1, 2.0)}) {
    EXPECT_LT(std::abs(response(v, v.c_lat(), s) - 0.8 / (s * s)), 1e-12);
    EXPECT_LT(std::abs(response(v, v.c_yaw(), s) - 0.8 * 1.17 / s), 1e-12);
  }
}

TEST(Vehicle, BicycleSteadyStateYawRateMatchesUndersteerFormula) {
  BicycleParams p;
  const Vehicle v = Vehicle::bicycle(p);
  // Steady turning: r / delta_f = u / (L + K u^2), K = m (b Cr - a Cf) / (L Cf Cr) (s^2/m).
  const double u = p.speed_ft_per_s * 0.3048, L = p.front_axle_m + p.rear_axle_m;
  const double K =
      p.mass_kg *
      (p.rear_axle_m * p.cornering_rear_n_per_rad - p.front_axle_m * p.cornering_front_n_per_rad) /
      (L * p.cornering_front_n_per_rad * p.cornering_rear_n_per_rad);
  const double delta_f = (3.14159265358979323846 / 180.0) / p.steering_ratio;  // 1 deg at the wheel
  const Eigen::Matrix2d A2 = v.A().topLeftCorner(2, 2);
  const Eigen::Vector2d vr = A2.partialPivLu().solve(-v.B().head(2));
  EXPECT_NEAR(vr(1), u / (L + K * u * u) * delta_f, 1e-12);
  // Lateral position is two integrations of the lateral/yaw system: Y/D ~ 1/s^2 at low s.
  const cd s(0, 1e-3);
  const cd Y = response(v, v.c_lat(), s);
  EXPECT_NEAR(std::arg(Y * s * s), 0.0, 2e-2);
  EXPECT_GT((Y * s * s).real(), 0.0);
  // Lateral acceleration of a steady turn = u r (y'' with v' = 0).
  EXPECT_NEAR((v.c_acc().head(2) * vr)(0) + v.d_acc(), u * vr(1) / 0.3048, 1e-9);
}

TEST(Vehicle, RejectsNonPhysicalParameters) {
  BicycleParams p;
  p.mass_kg = -1;
  try {
    Vehicle::bicycle(p);
    FAIL();
  } catch (const VehicleParameterError& e) {  // the field, for a caller's own terms
    EXPECT_EQ(e.field(), VehicleField::kBicycleMassKg);
    EXPECT_EQ(e.value(), -1.0);
    EXPECT_EQ(e.kind(), VehicleParameterError::RuleKind::kCondition);
    EXPECT_EQ(e.rule(), "mass_kg > 0");
    EXPECT_EQ(e.rule("the mass"), "the mass > 0");
    EXPECT_STREQ(e.what(), "BicycleParams::mass_kg = -1 violates mass_kg > 0");
  }
  CarsonParams c;
  c.gain_scale = 0;
  EXPECT_THROW(Vehicle::carson(c), std::invalid_argument);
  DoubleIntegratorParams d;
  d.k1 = std::nan("");
  try {
    Vehicle::double_integrator(d);
    FAIL();
  } catch (const VehicleParameterError& e) {
    EXPECT_EQ(e.field(), VehicleField::kDoubleIntegratorK1);
    EXPECT_STREQ(e.what(), "DoubleIntegratorParams::k1 = nan violates finite value");
  }
}

// Every checked field has its struct and member name, and no refusal of the vehicle
// constructors names a configuration key (the engine speaks of its structs; analysis's
// configuration names the key).
TEST(Vehicle, RefusalsNameTheStructsFieldNotAKey) {
  for (const VehicleField f : kVehicleFields) {
    EXPECT_NE(std::string(struct_name(f)).find("Params"), std::string::npos);
    EXPECT_FALSE(std::string(member_name(f)).empty());
  }
  CarsonParams c;
  c.speed_ft_per_s = 0;
  BicycleParams b;
  b.speed_ft_per_s = 0;
  DoubleIntegratorParams d;
  d.k_ft_per_s2_per_deg = 0;
  const auto what = [](auto make) {
    try {
      make();
    } catch (const VehicleParameterError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string msgs[] = {what([&] { Vehicle::carson(c); }), what([&] { Vehicle::bicycle(b); }),
                              what([&] { Vehicle::double_integrator(d); })};
  EXPECT_EQ(msgs[0], "CarsonParams::speed_ft_per_s = 0 violates speed_ft_per_s > 0");
  EXPECT_EQ(msgs[1], "BicycleParams::speed_ft_per_s = 0 violates speed_ft_per_s > 0");
  EXPECT_EQ(msgs[2],
            "DoubleIntegratorParams::k_ft_per_s2_per_deg = 0 violates "
            "k_ft_per_s2_per_deg > 0");
  for (const std::string& m : msgs) EXPECT_EQ(m.find("vehicle."), std::string::npos) << m;
}

// Finite parameters whose products overflow the model's matrices are refused, naming the one
// farthest from its default; 1 / (K a) overflowing only takes away the side-slip and force
// entries (as a = 0 does), the vehicle still runs with the gust at the steering.
TEST(Vehicle, RejectsParametersThatOverflowTheMatrices) {
  CarsonParams c;
  c.gain_scale = 1e308;
  try {
    Vehicle::carson(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("CarsonParams::gain_scale = 1e+308 violates: the carson "
                                          "model's matrices finite",
                                          0),
              0u)
        << e.what();
  }
  BicycleParams b;
  b.front_axle_m = 1e300;  // a^2 C_f overflows
  try {
    Vehicle::bicycle(b);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("BicycleParams::front_axle_m = 1e+300 violates", 0), 0u)
        << e.what();
  }
  CarsonParams tiny_a;
  tiny_a.a = 1e-300;
  const Vehicle v = Vehicle::carson(tiny_a);
  EXPECT_TRUE(v.A().allFinite() && v.c_lat().allFinite());
  EXPECT_EQ(v.B_slip().size(), 0);
  EXPECT_EQ(v.B_force().size(), 0);
}

// The gust's entry vectors (GustEntry): a side slip moves y' by exactly n and turns nothing (no
// other state's derivative, no heading); a lateral force leaves y and y' continuous and moves
// y'' by exactly n. Checked on each vehicle's own matrices.
TEST(Vehicle, GustEntryVectorsActAsALateralVelocityAndALateralAcceleration) {
  const Vehicle vehicles[] = {thesis_vehicle(), Vehicle::bicycle(BicycleParams{}),
                              Vehicle::double_integrator({0.5, 1.17})};
  for (const Vehicle& v : vehicles) {
    SCOPED_TRACE(v.name());
    ASSERT_EQ(v.B_slip().size(), v.states());
    ASSERT_EQ(v.B_force().size(), v.states());
    EXPECT_NEAR(v.c_lat().dot(v.B_slip()), 1.0, 1e-12);
    EXPECT_NEAR(v.c_yaw().dot(v.B_slip()), 0.0, 1e-12);
    EXPECT_NEAR((v.A() * v.B_slip()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(v.c_lat().dot(v.B_force()), 0.0, 1e-12);
    EXPECT_NEAR(v.c_lat().dot(v.A() * v.B_force()), 1.0, 1e-12);
  }
  // The force on the bicycle: y'' gains n, and the yaw rate only through the tyres (no direct
  // yaw moment at the centre of gravity).
  const Vehicle b = Vehicle::bicycle(BicycleParams{});
  EXPECT_EQ(b.B_force()(1), 0.0);
  // Eq. 27 with a = 0 cannot take either (y = K w' has no state free of the dynamics).
  CarsonParams no_zero;
  no_zero.a = 0.0;
  EXPECT_EQ(Vehicle::carson(no_zero).B_slip().size(), 0);
  EXPECT_EQ(Vehicle::carson(no_zero).B_force().size(), 0);
}

// The path input (B_path, per unit curvature in 1/ft) in the Frenet frame. eq. 27 and the double
// integrator: Y = -u^2 kappa / s^2 at every s (the path acceleration enters y'' and nothing of
// the steering dynamics), Psi = k1 s Y; the single track: only psi's derivative gains -u kappa
// (rad/s), so Y = -u^2 kappa / s^2 too, through y' = v + u psi, with v and r untouched.
TEST(Vehicle, PathInputIsTheFrenetFramesPathAcceleration) {
  CarsonParams c;
  c.gain_scale = 1.1e-3;
  const DoubleIntegratorParams d{0.5, 1.17, 60.0};
  const BicycleParams b;
  const Vehicle vehicles[] = {Vehicle::carson(c), Vehicle::double_integrator(d),
                              Vehicle::bicycle(b)};
  const double speeds[] = {c.speed_ft_per_s, d.speed_ft_per_s, b.speed_ft_per_s};
  for (int i = 0; i < 3; ++i) {
    const Vehicle& v = vehicles[i];
    SCOPED_TRACE(v.name());
    EXPECT_EQ(v.speed_ft_per_s(), speeds[i]);
    ASSERT_EQ(v.B_path().size(), v.states());
    const double u2 = speeds[i] * speeds[i];
    for (cd s : {cd(0, 0.3), cd(0.2, 1.5), cd(0, 8.0)}) {
      const Eigen::Index n = v.states();
      const Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - v.A().cast<cd>();
      const Eigen::VectorXcd x = M.partialPivLu().solve(v.B_path().cast<cd>());
      const cd Y = (v.c_lat().cast<cd>() * x)(0), want = -u2 / (s * s);
      EXPECT_LT(std::abs(Y - want), 1e-10 * std::abs(want));
      if (i < 2) {
        const cd Psi = (v.c_yaw().cast<cd>() * x)(0);
        EXPECT_LT(std::abs(Psi - 1.17 * s * want), 1e-10 * std::abs(s * want));
      }
    }
  }
  const Vehicle& bike = vehicles[2];
  EXPECT_EQ(bike.B_path(), (-b.speed_ft_per_s * Eigen::VectorXd::Unit(4, 2)).eval());
  CarsonParams no_a;
  no_a.a = 0.0;
  EXPECT_EQ(Vehicle::carson(no_a).B_path().size(), 0);
}
