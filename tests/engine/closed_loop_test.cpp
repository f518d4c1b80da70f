// The closed loop's stationary covariance against an independent SciPy computation
// (tests/engine/reference_linear_loop.csv, see docs/model.md).
#include "drivepop/engine/closed_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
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
    env.gust.ms_deg2 = v[10];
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
  env.gust.ms_deg2 = 0.3;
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
  // Holding delta_L0 over a step adds about dt/2 of delay (docs/model.md): at dt = 0.01 s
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

TEST(ClosedLoop, ValidationNamesTheKey) {
  SimulationOptions so;
  so.dt_s = -0.01;
  try {
    ClosedLoop(thesis_vehicle(), Driver{0.5, 1, 0, 0, 0.5, 0, 0}, Environment{}, so);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.dt_s = -0.01"), std::string::npos) << e.what();
  }
  Environment env;
  env.gust.ms_deg2 = -1;
  EXPECT_THROW(
      ClosedLoop(thesis_vehicle(), Driver{0.5, 1, 0, 0, 0.5, 0, 0}, env, SimulationOptions{}),
      std::invalid_argument);
}
