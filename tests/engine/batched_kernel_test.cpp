// The batched kernel against the scalar reference kernel on the same streams, run for run, on
// every instruction-set path; the same bits on every path (one arithmetic); its independence of
// lane, batch size, order and thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"
#include "table4_drivers.hpp"

using namespace drivepop::engine;

namespace {

struct Case {
  const char* name;
  Vehicle vehicle;
  Environment env;
  SimulationOptions so;
  std::vector<Driver> drivers;
};

// Second-order spectra at the steering and as a force: the unrolled 11-state step (G = 2).
void add_second_order_cases(std::vector<Case>& cs, const SimulationOptions& so,
                            const std::vector<Driver>& thesis, const Environment& band_slip) {
  Environment band_steer = band_slip;
  band_steer.gust.entry = GustEntry::kSteering;
  band_steer.gust.ms = 0.3;
  cs.push_back(
      {"thesis vehicle, band-pass at the steering", thesis_vehicle(), band_steer, so, thesis});
  Environment second_force;
  second_force.gust.spectrum = GustSpectrum::kSecondOrder;
  second_force.gust.entry = GustEntry::kLateralForce;
  second_force.gust.ms = 0.05;
  second_force.gust.corner_rad_per_s = 2.0;
  cs.push_back({"bicycle, second-order lateral force",
                Vehicle::bicycle(BicycleParams{}),
                second_force,
                so,
                {{0.3, 0.9, 0.2, 0.1, 0.4, 0.08, 0.1}, {0.5, 1.1, 0.0, 0.0, 0.3, 0.05, 0.0}}});
}

// Courses (the path's curvature as a third held input, one array per batch): every step
// structure that takes it (thesis and general four-state, one and two gust states, the double
// integrator's, and the plan's own rows for a deterministic gust on a course), left and right,
// arcs, clothoids and the double lane change.
void add_course_cases(std::vector<Case>& cs, const SimulationOptions& so,
                      const std::vector<Driver>& thesis) {
  const auto clothoid = std::make_shared<const Course>(
      clothoid_curve_course(100.0, 400.0, 2500.0, 1200.0, 400.0, 100.0));
  const auto right =
      std::make_shared<const Course>(constant_radius_course(50.0, -3000.0, 3500.0, 0));
  const auto dlc = std::make_shared<const Course>(iso3888_1_course());
  Environment e;
  e.course = clothoid;
  cs.push_back({"thesis vehicle, band-pass gust, clothoid curve", thesis_vehicle(), e, so, thesis});
  Environment first = e;
  first.gust.spectrum = GustSpectrum::kFirstOrder;
  first.course = right;
  cs.push_back(
      {"thesis vehicle, first-order gust, right arc", thesis_vehicle(), first, so, thesis});
  const std::vector<Driver> two = {{0.3, 0.9, 0.2, 0.1, 0.4, 0.08, 0.1},
                                   {0.5, 1.1, 0.0, 0.0, 0.3, 0.05, 0.0}};
  cs.push_back({"bicycle, band-pass gust, double lane change", Vehicle::bicycle(BicycleParams{}),
                Environment{{}, {}, {}, dlc, {}}, so, two});
  first.course = clothoid;
  cs.push_back({"bicycle, first-order gust, clothoid curve", Vehicle::bicycle(BicycleParams{}),
                first, so, two});
  Environment di;
  di.gust.kind = GustKind::kNone;
  di.course = dlc;
  cs.push_back({"double integrator, double lane change",
                Vehicle::double_integrator({0.5, 1.17}),
                di,
                so,
                {{0.5, 0.8, 0.1, 0.05, 0.5, 0.03, 0.02}, {0.4, 0.6, 0.0, 0.0, 0.5, 0.0, 0.0}}});
  Environment sine;
  sine.gust.kind = GustKind::kSine;
  sine.gust.sine_amplitude_deg = 1.0;
  sine.gust.sine_freq_rad_per_s = 1.3;
  sine.course = right;
  cs.push_back({"thesis vehicle, sine gust, right arc", thesis_vehicle(), sine, so, thesis});
}

std::vector<Case> cases() {
  std::vector<Case> cs;
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 40.0;
  // A 1.6 ft free play (lane 9.2 ft, car 6 ft) so that these drivers depart from the lane and
  // TLC's 5th percentile is not 0.
  so.lane_width_ft = 9.2;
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
  // A four-state vehicle other than the thesis vehicle's structure with a deterministic gust
  // (the general unrolled step with the gust's input; the thesis cases take the tighter one).
  cs.push_back({"bicycle, sine gust",
                Vehicle::bicycle(BicycleParams{}),
                sine,
                so,
                {{0.3, 0.9, 0.2, 0.1, 0.4, 0.08, 0.1}, {0.5, 1.1, 0.0, 0.0, 0.3, 0.05, 0.0}}});
  // Another gust spectrum and entry: two gust states (the general step), and a first-order
  // side slip (the thesis structure's indices, TLC's velocity reading the gust).
  Environment band_slip;
  band_slip.gust.spectrum = GustSpectrum::kBandPass;
  band_slip.gust.entry = GustEntry::kSideSlip;
  band_slip.gust.ms = 0.04;
  band_slip.gust.corner_rad_per_s = 1.0;
  cs.push_back({"thesis vehicle, band-pass side slip", thesis_vehicle(), band_slip, so, thesis});
  Environment first_force;
  first_force.gust.entry = GustEntry::kLateralForce;
  first_force.gust.ms = 0.05;
  first_force.gust.corner_rad_per_s = 5.0;
  cs.push_back({"thesis vehicle, lateral force", thesis_vehicle(), first_force, so, thesis});
  add_second_order_cases(cs, so, thesis, band_slip);
  add_course_cases(cs, so, thesis);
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
  // Counts: a sample within rounding of the lane margin or of a reversal gap (or a TLC within
  // rounding of a histogram edge) would differ by one; over these runs none does.
  EXPECT_EQ(a.lane_exceed_frac, b.lane_exceed_frac);
  EXPECT_EQ(a.srr, b.srr);
  EXPECT_EQ(a.srr_unfiltered, b.srr_unfiltered);
  EXPECT_EQ(a.tlc_p50, b.tlc_p50);
  EXPECT_EQ(a.tlc_p05, b.tlc_p05);
  EXPECT_EQ(a.tlc_below_1s_frac, b.tlc_below_1s_frac);
  EXPECT_EQ(a.lane_departures, b.lane_departures);
  EXPECT_EQ(a.lane_departure_mean_s, b.lane_departure_mean_s);
}

Case with_precision(Case c, Precision p) {
  c.so.precision = p;
  return c;
}

std::vector<KernelPath> paths() {
  std::vector<KernelPath> p{KernelPath::kGeneric};
  if (BatchedKernel::avx2_available()) p.push_back(KernelPath::kAvx2);
  if (BatchedKernel::avx512_available()) p.push_back(KernelPath::kAvx512);
  return p;
}

}  // namespace

// Run for run the batched kernel reproduces the scalar kernel on the same streams: the same
// divergence flag and time, the same counts, and mean squares to rounding. The relative
// tolerance 1e-9 is rounding (1e-16 per operation) amplified by 30000 steps of a loop whose
// slowest mode (the 0.1 rad/s drift, the lag) carries errors for seconds; a wrong noise factor,
// stream or gate would be off by percent.
TEST(BatchedKernel, AgreesWithScalarKernelRunForRunOnEveryPath) {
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
  // A bound beyond float range (finite: validated): double state flags as the scalar kernel
  // does; float state rounds the bound to infinity and must still flag every run once its y or
  // psi is no longer finite, later than at the default 100 ft.
  Case far = c;
  far.so.divergence_bound_ft = 1e50;  // float: 3.4e38 at most
  const auto ref_far = run(ScalarKernel(), far, r);
  for (KernelPath path : paths()) {
    const auto got = run(BatchedKernel(path), far, r);
    const auto got_f = run(BatchedKernel(path), with_precision(far, Precision::kFloat), r);
    for (std::size_t i = 0; i < ref_far.size(); ++i) {
      ASSERT_TRUE(ref_far[i].diverged);
      EXPECT_GT(ref_far[i].diverged_at_s, ref[i].diverged_at_s);
      EXPECT_TRUE(got[i].diverged);
      EXPECT_EQ(got[i].diverged_at_s, ref_far[i].diverged_at_s);
      EXPECT_TRUE(got_f[i].diverged);
      EXPECT_GT(got_f[i].diverged_at_s, ref[i].diverged_at_s);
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
// Float state too: 25 runs are three full lane groups and a partial one in 8 lanes, six and a
// partial one in 4. On the straight road and on a course (the curvature array shared by all).
TEST(BatchedKernel, SameBitsWhateverBatchOrderAndThreads) {
  const std::vector<Case> all = cases();
  const auto curved =
      std::find_if(all.begin(), all.end(), [](const Case& c) { return c.env.course; });
  ASSERT_NE(curved, all.end());
  for (const Case& base : {all[0], *curved})
    for (Precision prec : {Precision::kDouble, Precision::kFloat})
      for (KernelPath path : paths()) {
        const Case c = with_precision(base, prec);
        const Runs r = make_runs(c.drivers, 5);
        const BatchedKernel k(path);
        SCOPED_TRACE(std::string(c.name) + " " + k.name() + " " + to_string(prec));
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
        // A sub-batch of 11 runs (another lane-group split) gives the same bits too.
        const Runs part{{r.drivers.begin() + 7, r.drivers.begin() + 18},
                        {r.keys.begin() + 7, r.keys.begin() + 18}};
        const auto sub = run(k, c, part);
        for (std::size_t i = 0; i < sub.size(); ++i)
          EXPECT_TRUE(bitwise_equal(two[7 + i], sub[i])) << i;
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
  ASSERT_EQ(std::getenv(kSimdPathVariable), nullptr) << "the test needs DRIVEPOP_SIMD_PATH unset";
  const char* best = BatchedKernel::avx512_available() ? "batched-avx512"
                     : BatchedKernel::avx2_available() ? "batched-avx2"
                                                       : "batched-generic";
  EXPECT_EQ(std::string(default_kernel().name()), best);
  EXPECT_EQ(std::string("batched-") + to_string(default_kernel_path()), best);
  EXPECT_EQ(BatchedKernel().path(), BatchedKernel::best_path());
}

// DRIVEPOP_SIMD_PATH names the path (generic, avx2, avx512; unset or empty: auto); anything else,
// or a path this CPU lacks, is refused naming the variable, the value and the rule.
TEST(BatchedKernel, SimdPathVariableIsReadAndValidated) {
  struct Restore {
    ~Restore() { unsetenv(kSimdPathVariable); }
  } restore;
  EXPECT_EQ(kernel_path_from_environment(), KernelPath::kAuto);
  setenv(kSimdPathVariable, "", 1);
  EXPECT_EQ(kernel_path_from_environment(), KernelPath::kAuto);
  for (KernelPath p : paths()) {
    setenv(kSimdPathVariable, to_string(p), 1);
    EXPECT_EQ(kernel_path_from_environment(), p);
  }
  for (const char* bad : {"sse2", "AVX2", "auto", " generic"}) {
    setenv(kSimdPathVariable, bad, 1);
    try {
      kernel_path_from_environment();
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("DRIVEPOP_SIMD_PATH = \"" + std::string(bad) +
                                                "\" violates: one of generic, avx2, avx512",
                                            0),
                0u)
          << e.what();
    }
  }
  if (!BatchedKernel::avx512_available()) {
    setenv(kSimdPathVariable, "avx512", 1);
    EXPECT_THROW(kernel_path_from_environment(), std::invalid_argument);
    EXPECT_THROW((void)BatchedKernel(KernelPath::kAvx512), std::invalid_argument);
  }
}

namespace {

// Drivers whose gates and counters sit at their thresholds: Table 4's drivers with y0 and psi0
// near the typical |e| and |psi| of their runs (the gate switches many times a second), on a
// lane whose margin (0.9 ft) and edges (1.6 ft free play) a run crosses again and again, with
// the default reversal gap; two values of tau. A difference of one ulp anywhere in a step
// decides a gate, a count or a histogram bin differently sooner or later.
Case near_thresholds() {
  Case c = cases()[0];
  c.name = "gated drivers near their thresholds";
  c.so.lane_margin_ft = 0.9;
  c.so.duration_s = 60.0;
  c.drivers = drivepop::test::table4_drivers();
  for (std::size_t i = 0; i < c.drivers.size(); ++i) {
    c.drivers[i].y0 = 0.35 + 0.05 * static_cast<double>(i % 4);
    c.drivers[i].psi0 = 0.2 + 0.05 * static_cast<double>(i % 3);
    if (i % 2) c.drivers[i].tau = 0.35;
  }
  return c;
}

}  // namespace

// One arithmetic on every path: every measure of every run has the same bits on the generic,
// AVX2 and AVX-512 paths, double and float state, on every case above (diverging runs, every
// gust and vehicle structure, the plan's own compressed rows) and on gated drivers near their
// thresholds, on one thread and on two. A contracted multiply-add, another polynomial or another
// order of a sum on one path would change the last bits of a mean square here.
TEST(BatchedKernel, EveryPathGivesTheSameBits) {
  std::vector<Case> cs = cases();
  cs.push_back(near_thresholds());
  const std::vector<KernelPath> ps = paths();
  if (ps.size() < 2) GTEST_SKIP() << "only the generic path on this CPU";
  std::size_t compared = 0, counted = 0;
  for (Precision prec : {Precision::kDouble, Precision::kFloat})
    for (const Case& base : cs) {
      const Case c = with_precision(base, prec);
      const Runs r = make_runs(c.drivers, 3);
      std::vector<RunMeasures> ref;
      {
        tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
        ref = run(BatchedKernel(KernelPath::kGeneric), c, r);
      }
      for (KernelPath path : ps) {
        const BatchedKernel k(path);
        SCOPED_TRACE(std::string(c.name) + " " + k.name() + " " + to_string(prec));
        tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
        const auto got = run(k, c, r);
        for (std::size_t i = 0; i < ref.size(); ++i) {
          EXPECT_TRUE(bitwise_equal(ref[i], got[i])) << "run " << i;
          ++compared;
        }
      }
      // The gated case is where it matters: its reversals and lane counts are not all zero.
      for (const RunMeasures& m : ref) counted += m.srr > 0 && m.lane_exceed_frac > 0;
    }
  EXPECT_GT(counted, 0u);
  std::printf("  %zu runs compared bit for bit across %zu paths\n", compared, ps.size());
}

// ---- Float state (simulation.precision = "float") against double state.

namespace {

struct Measure {
  const char* name;
  double RunMeasures::*field;
};
constexpr Measure kMeasures[] = {
    {"ms_steer", &RunMeasures::ms_steer},
    {"ms_steer_lp", &RunMeasures::ms_steer_lp},
    {"ms_steer_hp", &RunMeasures::ms_steer_hp},
    {"ms_delta_l", &RunMeasures::ms_delta_l},
    {"ms_delta_h", &RunMeasures::ms_delta_h},
    {"ms_lat", &RunMeasures::ms_lat},
    {"ms_yaw", &RunMeasures::ms_yaw},
    {"sdlp", &RunMeasures::sdlp},
    {"mean_lat", &RunMeasures::mean_lat},
    {"max_abs_lat", &RunMeasures::max_abs_lat},
    {"lane_exceed_frac", &RunMeasures::lane_exceed_frac},
    {"srr", &RunMeasures::srr},
    {"srr_unfiltered", &RunMeasures::srr_unfiltered},
    {"tlc_p50", &RunMeasures::tlc_p50},
    {"tlc_p05", &RunMeasures::tlc_p05},
    {"tlc_below_1s_frac", &RunMeasures::tlc_below_1s_frac},
    {"lane_departures", &RunMeasures::lane_departures},
    {"lane_departure_mean_s", &RunMeasures::lane_departure_mean_s},
};

// Table 4's ten Phase-2 drivers (tau = 0.5 s), thesis vehicle, noise gust; 100 replicates each.
// The lane margin is 1 ft (about 1.6 SDLP) so that lane_exceed_frac is not all zeros.
Case table4_population() {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 40.0;
  so.lane_margin_ft = 1.0;
  so.lane_width_ft = 9.2;  // 1.6 ft free play: departures happen, TLC's 5th percentile is not 0
  return {"Table 4 population", thesis_vehicle(), Environment{}, so,
          drivepop::test::table4_drivers()};
}

}  // namespace

// Over 1000 runs every measure's population mean with float state agrees with double state
// within the Monte Carlo error of the difference. The two populations are independent samples
// (float state draws its own normals: a pair from one stream word, double state from two), so
// the difference's standard error is sqrt(SE_d^2 + SE_f^2) and the bound 4 of them: for the 18
// measures, two-sided normal tails of 6e-5 each. What this can see is a shift of a few SE: a
// wrong float normal (a variance off by 1 %, a tail cut), a gate or a noise factor off by a few
// tenths of a percent of ms_lat, sums that lose precision. The effect of float state alone on
// one run (Ad rounded to float: a few 1e-5 of a mean square) is far below it; float rounding of
// the normals is tested in rng_test.cpp. The test prints |difference| / SE per measure
// (docs/performance.md quotes them).
TEST(BatchedKernelFloat, PopulationMeansAgreeWithDoubleWithinTheirStandardError) {
  const Case dc = table4_population();
  const Case fc = with_precision(dc, Precision::kFloat);
  const Runs r = make_runs(dc.drivers, 100);
  const double n = static_cast<double>(r.keys.size());
  const auto mean_and_se = [n](const std::vector<RunMeasures>& v, double RunMeasures::*field) {
    double sum = 0, ss = 0;
    for (const RunMeasures& m : v) sum += m.*field;
    const double mean = sum / n;
    for (const RunMeasures& m : v) ss += (m.*field - mean) * (m.*field - mean);
    return std::pair{mean, std::sqrt(ss / (n - 1) / n)};
  };
  for (KernelPath path : paths()) {
    const BatchedKernel k(path);
    SCOPED_TRACE(k.name());
    const auto d = run(k, dc, r);
    const auto f = run(k, fc, r);
    for (std::size_t i = 0; i < d.size(); ++i) {
      ASSERT_FALSE(d[i].diverged) << i;
      ASSERT_FALSE(f[i].diverged) << i;
      ASSERT_EQ(d[i].samples, f[i].samples);
    }
    for (const Measure& m : kMeasures) {
      const auto [mean_d, se_d] = mean_and_se(d, m.field);
      const auto [mean_f, se_f] = mean_and_se(f, m.field);
      const double se = std::hypot(se_d, se_f);
      ASSERT_GT(se, 0.0) << m.name;  // a measure that never varies would make the bound empty
      const double diff = std::abs(mean_f - mean_d);
      std::printf("  %-16s %-15s mean %.6g  |float - double| = %.3g (%.2g relative) = %.3g SE\n",
                  k.name(), m.name, mean_d, diff, diff / std::abs(mean_d), diff / se);
      EXPECT_LT(diff, 4.0 * se) << m.name << ": double " << mean_d << ", float " << mean_f
                                << ", SE " << se;
    }
  }
}

// Every run of an unstable loop is flagged, at a step's time (k dt, as the scalar kernel
// computes it), its measures NaN; the float runs draw their own normals, so their times are
// another sample of the double runs' (the scalar kernel's): the means agree within 4 standard
// errors of their difference. A stable run sharing a lane group with diverging ones keeps its
// bits.
TEST(BatchedKernelFloat, DivergenceIsFlaggedAtAStepLikeDouble) {
  const Case c = cases()[4];
  const Case fc = with_precision(c, Precision::kFloat);
  const Runs r = make_runs(c.drivers, 12);  // 24 runs: a full 16-lane group and a partial one
  const auto ref = run(ScalarKernel(), c, r);
  const auto mean_var = [](const std::vector<RunMeasures>& v) {
    double s = 0, ss = 0;
    for (const RunMeasures& m : v) s += m.diverged_at_s;
    const double n = static_cast<double>(v.size()), mean = s / n;
    for (const RunMeasures& m : v) ss += (m.diverged_at_s - mean) * (m.diverged_at_s - mean);
    return std::pair{mean, ss / (n - 1) / n};
  };
  const auto [mean_ref, var_ref] = mean_var(ref);
  for (KernelPath path : paths()) {
    const auto got = run(BatchedKernel(path), fc, r);
    for (std::size_t i = 0; i < ref.size(); ++i) {
      ASSERT_TRUE(ref[i].diverged);
      EXPECT_TRUE(got[i].diverged) << i;
      const double k = std::round(got[i].diverged_at_s / c.so.dt_s);
      EXPECT_EQ(got[i].diverged_at_s, k * c.so.dt_s) << i;
      EXPECT_TRUE(std::isnan(got[i].ms_lat));
    }
    const auto [mean_got, var_got] = mean_var(got);
    EXPECT_LT(std::abs(mean_got - mean_ref), 4.0 * std::sqrt(var_ref + var_got))
        << "double " << mean_ref << " s, float " << mean_got << " s";
  }
  const Case mixed = with_precision(cases()[0], Precision::kFloat);
  Runs m = make_runs(mixed.drivers, 2);
  for (KernelPath path : paths()) {
    const BatchedKernel k(path);
    const auto alone = run(k, mixed, m);
    Runs with_bad = m;
    with_bad.drivers.insert(with_bad.drivers.begin() + 1, Driver{50.0, 50.0, 0, 0, 0.5, 0.05, 0.1});
    with_bad.keys.insert(with_bad.keys.begin() + 1, RunKey{11, 3, 99, 0});
    const auto with = run(k, mixed, with_bad);
    EXPECT_TRUE(with[1].diverged);
    EXPECT_TRUE(bitwise_equal(alone[0], with[0]));
    for (std::size_t i = 1; i < alone.size(); ++i)
      EXPECT_TRUE(bitwise_equal(alone[i], with[i + 1])) << i;
  }
}

// Without gates (subject 10: y0 = psi0 = 0) the loop is linear, so a float run follows the
// reference stepper's run of its loop and key in double arithmetic (simulate_run draws a float
// loop's normals from float stream 2, as the float kernel does: what a history records): the
// mean squares of every run agree to 1e-4 relative. Another stream would differ by tens of
// percent; float state itself moves the slowest poles (the drift's exp(-0.1 dt) = 0.999, Ad
// rounded to float) by about 6e-8 / (1 - 0.999) = 6e-5 of their distance from 1, so the mean
// squares by a few 1e-5.
TEST(BatchedKernelFloat, LinearRunsFollowTheReferenceRunOnTheFloatStream) {
  Case fc = with_precision(table4_population(), Precision::kFloat);
  fc.drivers = {fc.drivers[9]};
  const Runs r = make_runs(fc.drivers, 40);
  const ClosedLoop loop(fc.vehicle, fc.drivers[0], fc.env, fc.so);
  std::vector<RunMeasures> ref;
  for (const RunKey& key : r.keys) ref.push_back(simulate_run(loop, key));
  for (KernelPath path : paths()) {
    const BatchedKernel k(path);
    SCOPED_TRACE(k.name());
    const auto f = run(k, fc, r);
    double worst = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      for (auto field : {&RunMeasures::ms_lat, &RunMeasures::ms_yaw, &RunMeasures::ms_steer,
                         &RunMeasures::sdlp}) {
        const double rel = std::abs(f[i].*field - ref[i].*field) / std::abs(ref[i].*field);
        worst = std::max(worst, rel);
        EXPECT_LT(rel, 1e-4) << "run " << i;
      }
    std::printf("  %s: worst run-for-run relative difference %.2g\n", k.name(), worst);
  }
}

TEST(BatchedKernelFloat, ScalarKernelRefusesFloatState) {
  const Case c = with_precision(cases()[0], Precision::kFloat);
  const Runs r = make_runs(c.drivers, 1);
  std::vector<RunMeasures> out(r.keys.size());
  EXPECT_THROW(ScalarKernel().run({c.vehicle, c.env, c.so, r.drivers, r.keys}, out),
               std::invalid_argument);
  EXPECT_EQ(parse_precision("float"), Precision::kFloat);
  EXPECT_EQ(std::string(to_string(Precision::kDouble)), "double");
  EXPECT_THROW(parse_precision("half"), std::invalid_argument);
}
