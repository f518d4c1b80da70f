// The batched kernel against the scalar reference kernel on the same streams, run for run, on
// both instruction-set paths; its independence of lane, batch size, order and thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

namespace {

struct Case {
  const char* name;
  Vehicle vehicle;
  Environment env;
  SimulationOptions so;
  std::vector<Driver> drivers;
};

std::vector<Case> cases() {
  std::vector<Case> cs;
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 40.0;
  // Table 4 style drivers with gates, two values of tau in one batch.
  std::vector<Driver> thesis = {{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847},
                                {0.61, 1.06, 0.67, 0.36, 0.5, 0.0693, 0.2990},
                                {0.48, 1.0, 0.0, 0.0, 0.5, 0.0552, 0.0},
                                {0.3, 0.7, 0.2, 0.1, 0.35, 0.02, 0.05},
                                {0.9, 1.4, 1.1, 0.8, 0.35, 0.1, 0.4}};
  cs.push_back({"thesis vehicle, noise gust", thesis_vehicle(), Environment{}, so, thesis});
  Environment sine;
  sine.gust.kind = GustKind::kSine;
  sine.gust.sine_amplitude_deg = 1.0;
  sine.gust.sine_freq_rad_per_s = 1.3;
  cs.push_back({"thesis vehicle, sine gust", thesis_vehicle(), sine, so, thesis});
  Environment step;
  step.gust.kind = GustKind::kStep;
  step.gust.step_deg = 0.3;
  step.gust.step_time_s = 12.0;
  cs.push_back({"double integrator, step gust",
                Vehicle::double_integrator({0.5, 1.17}),
                step,
                so,
                {{0.5, 0.8, 0.1, 0.05, 0.5, 0.03, 0.02}, {0.4, 0.6, 0.0, 0.0, 0.5, 0.0, 0.0}}});
  Environment none;
  none.gust.kind = GustKind::kNone;
  cs.push_back({"bicycle, no gust",
                Vehicle::bicycle(BicycleParams{}),
                none,
                so,
                {{0.3, 0.9, 0.2, 0.1, 0.4, 0.08, 0.1}}});
  // Diverging loops: eq. 27 read literally (gain_scale 1) is violently unstable.
  CarsonParams literal;
  literal.gain_scale = 1.0;
  cs.push_back({"unstable carson",
                Vehicle::carson(literal),
                Environment{},
                so,
                {{0.48, 1.0, 0, 0, 0.5, 0.0552, 0.0}, {0.2, 0.5, 0.3, 0.2, 0.5, 0.05, 0.1}}});
  return cs;
}

// Runs of every driver times `reps` replicates, interleaved so lane groups mix drivers.
struct Runs {
  std::vector<Driver> drivers;
  std::vector<RunKey> keys;
};
Runs make_runs(const std::vector<Driver>& ds, std::uint64_t reps) {
  Runs r;
  for (std::uint64_t k = 0; k < reps; ++k)
    for (std::size_t d = 0; d < ds.size(); ++d) {
      r.drivers.push_back(ds[d]);
      r.keys.push_back({11, 3, d, k});
    }
  return r;
}

std::vector<RunMeasures> run(const Kernel& kernel, const Case& c, const Runs& r) {
  std::vector<RunMeasures> out(r.keys.size());
  kernel.run({c.vehicle, c.env, c.so, r.drivers, r.keys}, out);
  return out;
}

void expect_close(const RunMeasures& a, const RunMeasures& b, double rel) {
  ASSERT_EQ(a.diverged, b.diverged);
  if (a.diverged) {
    EXPECT_EQ(a.diverged_at_s, b.diverged_at_s);
    EXPECT_TRUE(std::isnan(b.ms_lat));
    return;
  }
  EXPECT_EQ(a.samples, b.samples);
  auto near = [&](double x, double y, const char* what) {
    EXPECT_LE(std::abs(x - y), rel * std::max(std::abs(x), 1e-300))
        << what << ": " << x << " vs " << y;
  };
  near(a.ms_steer, b.ms_steer, "ms_steer");
  near(a.ms_steer_lp, b.ms_steer_lp, "ms_steer_lp");
  near(a.ms_steer_hp, b.ms_steer_hp, "ms_steer_hp");
  near(a.ms_delta_l, b.ms_delta_l, "ms_delta_l");
  near(a.ms_delta_h, b.ms_delta_h, "ms_delta_h");
  near(a.ms_lat, b.ms_lat, "ms_lat");
  near(a.ms_yaw, b.ms_yaw, "ms_yaw");
  near(a.sdlp, b.sdlp, "sdlp");
  EXPECT_LE(std::abs(a.mean_lat - b.mean_lat), rel * std::sqrt(a.ms_lat)) << "mean_lat";
  near(a.max_abs_lat, b.max_abs_lat, "max_abs_lat");
  // Counts: a sample within rounding of the lane margin or of a reversal gap would differ by
  // one; over these runs none does.
  EXPECT_EQ(a.lane_exceed_frac, b.lane_exceed_frac);
  EXPECT_EQ(a.srr, b.srr);
}

std::vector<KernelPath> paths() {
  std::vector<KernelPath> p{KernelPath::kGeneric};
  if (BatchedKernel::avx2_available()) p.push_back(KernelPath::kAvx2);
  return p;
}

}  // namespace

// Run for run the batched kernel reproduces the scalar kernel on the same streams: the same
// divergence flag and time, the same counts, and mean squares to rounding. The relative
// tolerance 1e-9 is rounding (1e-16 per operation) amplified by 30000 steps of a loop whose
// slowest mode (the 0.1 rad/s drift, the lag) carries errors for seconds; a wrong noise factor,
// stream or gate would be off by percent.
TEST(BatchedKernel, AgreesWithScalarKernelRunForRunOnBothPaths) {
  for (const auto& c : cases()) {
    const Runs r = make_runs(c.drivers, 4);
    const auto ref = run(ScalarKernel(), c, r);
    for (KernelPath path : paths()) {
      const BatchedKernel k(path);
      SCOPED_TRACE(std::string(c.name) + " " + k.name());
      const auto got = run(k, c, r);
      for (std::size_t i = 0; i < ref.size(); ++i) {
        SCOPED_TRACE("run " + std::to_string(i));
        expect_close(ref[i], got[i], 1e-9);
      }
    }
  }
}

TEST(BatchedKernel, DivergenceIsFlaggedAtTheScalarKernelsTime) {
  const Case c = cases()[4];
  const Runs r = make_runs(c.drivers, 3);
  const auto ref = run(ScalarKernel(), c, r);
  for (KernelPath path : paths()) {
    const auto got = run(BatchedKernel(path), c, r);
    for (std::size_t i = 0; i < ref.size(); ++i) {
      ASSERT_TRUE(ref[i].diverged);
      EXPECT_TRUE(got[i].diverged);
      EXPECT_EQ(got[i].diverged_at_s, ref[i].diverged_at_s);
      EXPECT_GT(got[i].diverged_at_s, 0.0);
    }
  }
  // A stable run sharing a lane group with diverging ones is untouched by them.
  Case mixed = cases()[0];
  Runs m = make_runs(mixed.drivers, 2);
  const auto alone = run(BatchedKernel(), mixed, m);
  m.drivers.insert(m.drivers.begin() + 1, Driver{50.0, 50.0, 0, 0, 0.5, 0.05, 0.1});
  m.keys.insert(m.keys.begin() + 1, RunKey{11, 3, 99, 0});
  const auto with = run(BatchedKernel(), mixed, m);
  EXPECT_TRUE(with[1].diverged);
  EXPECT_TRUE(bitwise_equal(alone[0], with[0]));
  for (std::size_t i = 1; i < alone.size(); ++i)
    EXPECT_TRUE(bitwise_equal(alone[i], with[i + 1])) << i;
}

// Same bits for a run whatever its lane, its lane group, the batch size, order or thread count.
TEST(BatchedKernel, SameBitsWhateverBatchOrderAndThreads) {
  const Case c = cases()[0];
  const Runs r = make_runs(c.drivers, 5);  // 25 runs: three full lane groups and a partial one
  for (KernelPath path : paths()) {
    const BatchedKernel k(path);
    std::vector<RunMeasures> two;
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
      two = run(k, c, r);
    }
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    Runs rev{{r.drivers.rbegin(), r.drivers.rend()}, {r.keys.rbegin(), r.keys.rend()}};
    const auto backwards = run(k, c, rev);
    for (std::size_t i = 0; i < r.keys.size(); ++i) {
      EXPECT_TRUE(bitwise_equal(two[i], backwards[r.keys.size() - 1 - i])) << i;
      const Runs one{{r.drivers[i]}, {r.keys[i]}};
      EXPECT_TRUE(bitwise_equal(two[i], run(k, c, one)[0])) << i;
    }
  }
}

TEST(BatchedKernel, RefusesMismatchedSpansAndBadDrivers) {
  const Case c = cases()[0];
  Runs r = make_runs(c.drivers, 1);
  std::vector<RunMeasures> out(r.keys.size() - 1);
  EXPECT_THROW(BatchedKernel().run({c.vehicle, c.env, c.so, r.drivers, r.keys}, out),
               std::invalid_argument);
  r.drivers[2].tau = -1.0;
  out.resize(r.keys.size());
  EXPECT_THROW(BatchedKernel().run({c.vehicle, c.env, c.so, r.drivers, r.keys}, out),
               std::invalid_argument);
}

TEST(BatchedKernel, DefaultKernelIsBatchedWithTheBestPath) {
  EXPECT_EQ(std::string(default_kernel().name()),
            BatchedKernel::avx2_available() ? "batched-avx2" : "batched-generic");
}
