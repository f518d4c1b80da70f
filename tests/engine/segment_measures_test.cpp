// Measures per segment of a course and its cone gates (segment_measures.hpp): a segment that
// covers the whole window gives the whole-window measures (an independent computation: the
// window's own accumulators); segments that tile the window recompose its mean, SDLP, counts and
// maximum (algebraic identities); the batched kernel agrees with the scalar one and gives the
// same bits on every path and thread count; the cones a line-holding vehicle hits on ISO 3888-1
// follow from the geometry by hand.
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/segment_measures.hpp"
#include "drivepop/engine/stepper.hpp"
#include "table4_drivers.hpp"

using namespace drivepop::engine;

namespace {

constexpr double kSegFt = 0.3048;  // m per ft

struct SegRuns {
  std::vector<Driver> drivers;
  std::vector<RunKey> keys;
};

SegRuns seg_runs(const std::vector<Driver>& ds, int replicates) {
  SegRuns r;
  for (std::size_t d = 0; d < ds.size(); ++d)
    for (int k = 0; k < replicates; ++k) {
      r.drivers.push_back(ds[d]);
      r.keys.push_back({7, 0, d, static_cast<std::uint64_t>(k)});
    }
  return r;
}

struct SegOut {
  std::vector<RunMeasures> runs;
  std::vector<SegmentMeasures> segments;
  std::vector<GateMeasures> gates;
};

SegOut seg_run(const Kernel& k, const Environment& env, const SimulationOptions& so,
               const SegRuns& r, const Vehicle& v = thesis_vehicle()) {
  SegOut o;
  o.runs.resize(r.drivers.size());
  o.segments.resize(r.drivers.size() * env.course->segments().size());
  o.gates.resize(r.drivers.size());
  k.run({v, env, so, r.drivers, r.keys}, o.runs, {o.segments, o.gates});
  return o;
}

SimulationOptions seg_options(double duration_s) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = duration_s;
  return so;
}

Environment seg_env(Course c, bool gusts = true) {
  Environment e;
  e.course = std::make_shared<const Course>(std::move(c));
  if (!gusts) e.gust.kind = GustKind::kNone;
  return e;
}

// Lane edges near the drivers' excursions, so that departures and low TLCs occur.
SimulationOptions narrow(SimulationOptions so) {
  so.lane_width_ft = 8.0;
  so.lane_margin_ft = 0.6;
  return so;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

}  // namespace

// One segment over the whole window (a gentle arc longer than the window): its measures are the
// window's, bit for bit (the difference of the last snapshot and the zero one), in both kernels.
TEST(SegmentMeasures, OneSegmentOverTheWindowIsTheWholeRun) {
  const SimulationOptions so = narrow(seg_options(20.0));
  const double length = 80.67 * 30.0, kappa = 1.0 / 3000.0;
  const Environment env = seg_env(Course({{"only", length, kappa, kappa}}));
  const SegRuns r = seg_runs(drivepop::test::table4_drivers(), 2);
  for (const Kernel* k :
       std::initializer_list<const Kernel*>{new ScalarKernel, new BatchedKernel}) {
    SCOPED_TRACE(k->name());
    const SegOut o = seg_run(*k, env, so, r);
    std::size_t departed = 0;
    for (std::size_t i = 0; i < o.runs.size(); ++i) {
      const RunMeasures& m = o.runs[i];
      const SegmentMeasures& s = o.segments[i];
      ASSERT_FALSE(m.diverged);
      EXPECT_EQ(s.samples, m.samples);
      EXPECT_TRUE(same_bits(s.sdlp, m.sdlp));
      EXPECT_TRUE(same_bits(s.mean_lat, m.mean_lat));
      EXPECT_TRUE(same_bits(s.max_abs_lat, m.max_abs_lat));
      EXPECT_EQ(s.lane_departures, m.lane_departures);
      EXPECT_NEAR(s.lane_departure_s, m.lane_departure_mean_s * m.lane_departures, 1e-9);
      EXPECT_TRUE(same_bits(s.tlc_p50, m.tlc_p50));
      EXPECT_TRUE(same_bits(s.tlc_p05, m.tlc_p05));
      EXPECT_TRUE(same_bits(s.tlc_below_1s_frac, m.tlc_below_1s_frac));
      EXPECT_TRUE(same_bits(s.srr, m.srr));
      departed += m.lane_departures > 0;
      // No cone lane: nothing to hit.
      EXPECT_EQ(o.gates[i].cones_hit, 0.0);
      EXPECT_EQ(o.gates[i].all_gates_passed, 1.0);
    }
    EXPECT_GT(departed, 0u);  // the counts compared are not all zero
    delete k;
  }
}

// Segments that tile the window (a clothoid curve longer than it): the pooled mean and variance
// recompose the window's mean and SDLP, the counts and times add up, the maximum is the largest.
TEST(SegmentMeasures, SegmentsTilingTheWindowRecomposeIt) {
  const SimulationOptions so = narrow(seg_options(20.0));
  const double u = 80.67;
  // lead_in 3 s, entry 4 s, arc 6 s, exit 4 s, run_out 10 s: 27 s of path over a 20 s window.
  const Environment env =
      seg_env(clothoid_curve_course(3 * u, 4 * u, 1500.0, 6 * u, 4 * u, 10 * u));
  const std::size_t n = env.course->segments().size();
  const SegRuns r = seg_runs(drivepop::test::table4_drivers(), 1);
  const SegOut o = seg_run(ScalarKernel(), env, so, r);
  for (std::size_t i = 0; i < o.runs.size(); ++i) {
    const RunMeasures& m = o.runs[i];
    ASSERT_FALSE(m.diverged);
    double count = 0, sum = 0, sum2 = 0, departures = 0, over_s = 0, reversals = 0, max = 0;
    for (std::size_t j = 0; j < n; ++j) {
      const SegmentMeasures& s = o.segments[i * n + j];
      ASSERT_GT(s.samples, 0);
      const double c = static_cast<double>(s.samples);
      count += c;
      sum += c * s.mean_lat;
      sum2 += c * (s.sdlp * s.sdlp + s.mean_lat * s.mean_lat);
      departures += s.lane_departures;
      over_s += s.lane_departure_s;
      reversals += s.srr * c * so.dt_s / 60.0;
      max = std::max(max, s.max_abs_lat);
    }
    const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
    EXPECT_EQ(count, static_cast<double>(m.samples));
    EXPECT_NEAR(mean, m.mean_lat, 1e-9 * m.sdlp);
    EXPECT_NEAR(sd, m.sdlp, 1e-9 * m.sdlp);
    EXPECT_EQ(departures, m.lane_departures);
    EXPECT_NEAR(over_s, m.lane_departure_mean_s * m.lane_departures, 1e-9);
    EXPECT_NEAR(reversals, m.srr * static_cast<double>(m.samples) * so.dt_s / 60.0, 1e-9);
    EXPECT_EQ(max, m.max_abs_lat);
  }
}

// A step belongs to the segment holding its path position; the warm-up's and those past the
// course's end to none; a segment beyond the window has no sample (NaN measures).
TEST(SegmentMeasures, StepsBelongToTheSegmentHoldingTheirPosition) {
  // 1 ft per step (speed 100 ft/s, dt 0.01 s): segment starts at 0, 2.5 and 4 ft, end 10 ft.
  const Course c({{"a", 2.5, 0, 0}, {"b", 1.5, 0, 0}, {"c", 6.0, 0, 0}},
                 {{"g", 2.0, 3.0, -1.0, 1.0}});
  const CourseSteps cs = course_steps(c, 100.0, 0.01, 0.5, 50, 1000);
  EXPECT_EQ(cs.boundary, (std::vector<std::int64_t>{50, 53, 54, 60}));
  ASSERT_EQ(cs.gates.size(), 1u);
  EXPECT_EQ(cs.gates[0].begin, 52);  // s = 2 and 3 ft are inside [2, 3]
  EXPECT_EQ(cs.gates[0].end, 54);
  EXPECT_EQ(cs.gates[0].right_ft, -0.75);
  EXPECT_EQ(cs.gates[0].left_ft, 0.75);
  // The window ends at step 55: segment c is cut, and a window ending before b has none of it.
  EXPECT_EQ(course_steps(c, 100.0, 0.01, 0.5, 50, 55).boundary,
            (std::vector<std::int64_t>{50, 53, 54, 55}));
  EXPECT_EQ(course_steps(c, 100.0, 0.01, 0.5, 50, 52).boundary,
            (std::vector<std::int64_t>{50, 52, 52, 52}));
  EXPECT_TRUE(std::isnan(segment_between({}, {}, 0.0, 0.01).sdlp));
}

// Run for run the batched kernel gives the scalar kernel's segments and gates (double state, to
// the rounding the whole-run measures agree to), on ISO 3888-1 with noise; every path and thread
// count the same bits, double and float.
TEST(SegmentMeasures, BatchedAgreesWithScalarAndEveryPathGivesTheSameBits) {
  const SimulationOptions so = narrow(seg_options(12.0));
  // A lane change of 1 ft instead of 3.5 m: some runs pass every gate, some do not.
  const Environment env = seg_env(iso3888_1_course(6.0, 1.0, 150.0, 200.0));
  const std::size_t n = env.course->segments().size();
  const SegRuns r = seg_runs(drivepop::test::table4_drivers(), 3);
  const SegOut ref = seg_run(ScalarKernel(), env, so, r);
  const auto close = [](double a, double b) {
    return (std::isnan(a) && std::isnan(b)) || a == b ||
           std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
  };
  std::size_t hit = 0, passed = 0;
  for (const GateMeasures& g : ref.gates) {
    hit += g.cones_hit > 0;
    passed += g.all_gates_passed == 1.0;
  }
  EXPECT_GT(hit, 0u);
  EXPECT_GT(passed, 0u);
  std::vector<KernelPath> ps{KernelPath::kGeneric};
  if (BatchedKernel::avx2_available()) ps.push_back(KernelPath::kAvx2);
  if (BatchedKernel::avx512_available()) ps.push_back(KernelPath::kAvx512);
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    SimulationOptions sp = so;
    sp.precision = prec;
    SegOut first;
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
      first = seg_run(BatchedKernel(KernelPath::kGeneric), env, sp, r);
    }
    for (KernelPath path : ps) {
      SCOPED_TRACE(std::string(to_string(path)) + " " + to_string(prec));
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
      const SegOut got = seg_run(BatchedKernel(path), env, sp, r);
      for (std::size_t i = 0; i < got.segments.size(); ++i) {
        SCOPED_TRACE("run " + std::to_string(i / n) + " segment " + std::to_string(i % n));
        const SegmentMeasures &a = got.segments[i], &b = first.segments[i], &s = ref.segments[i];
        EXPECT_EQ(a.samples, s.samples);
        for (const auto& f : kSegmentMeasureFields) {
          EXPECT_TRUE(same_bits(a.*f.member, b.*f.member)) << f.name;
          if (prec == Precision::kDouble) {
            EXPECT_TRUE(close(a.*f.member, s.*f.member))
                << f.name << " " << a.*f.member << " vs " << s.*f.member;
          }
        }
      }
      for (std::size_t i = 0; i < got.gates.size(); ++i) {
        for (const auto& f : kGateMeasureFields) {
          EXPECT_TRUE(same_bits(got.gates[i].*f.member, first.gates[i].*f.member)) << f.name;
          if (prec == Precision::kDouble) {
            EXPECT_EQ(got.gates[i].*f.member, ref.gates[i].*f.member) << f.name << " run " << i;
          }
        }
      }
    }
  }
}

// A vehicle that holds its line (no gust, no driver noise, driver gains zero) through ISO 3888-1
// stays on y_road = 0 while the path swings 3.5 m to the left and back: relative to the path it is
// at y = 0 in the entry lane, about -3.5 m in the offset lane (1.2 W + 0.25 m wide: its body, 1.83
// m wide, lies wholly right of the lane: the right side is hit, the left not) and back near 0 in
// the exit lanes (1.3 W + 0.25 m wide, 0.40 m of free play each side), which it passes. Shifting
// every cone lane 1 ft to the right (the run offset 1 ft to the left of it) also hits the entry
// lane's left side (free play 0.71 ft).
TEST(SegmentMeasures, ALineHoldingVehicleHitsTheConesTheGeometrySays) {
  SimulationOptions so = seg_options(10.0);
  so.vehicle_width_ft = 6.0;
  const Course iso = iso3888_1_course(6.0, kIso3888OffsetFt, 100.0, 100.0);
  const Driver still{0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0};
  // The double integrator: without steering y'' = -u^2 kappa, the vehicle's own line exactly.
  const Vehicle plant = Vehicle::double_integrator({});
  const SegRuns r{{still}, {{1, 0, 0, 0}}};
  for (double shift : {0.0, 1.0}) {
    std::vector<ConeLane> lanes(iso.cone_lanes().begin(), iso.cone_lanes().end());
    for (ConeLane& l : lanes) l.right_edge_ft -= shift, l.left_edge_ft -= shift;
    const Environment env = seg_env(
        Course(std::vector<CourseSegment>(iso.segments().begin(), iso.segments().end()), lanes),
        false);
    for (const Kernel* k :
         std::initializer_list<const Kernel*>{new ScalarKernel, new BatchedKernel}) {
      SCOPED_TRACE(std::string(k->name()) + " shift " + std::to_string(shift));
      const SegOut o = seg_run(*k, env, so, r, plant);
      EXPECT_EQ(o.gates[0].cones_hit, shift == 0.0 ? 1.0 : 2.0);
      EXPECT_EQ(o.gates[0].all_gates_passed, 0.0);
      // The offset segment: y near -3.5 m throughout.
      const auto segs = iso.segments();
      for (std::size_t j = 0; j < segs.size(); ++j) {
        if (segs[j].name != "offset") continue;
        EXPECT_NEAR(o.segments[j].mean_lat, -3.5 / kSegFt, 0.05 / kSegFt);
        EXPECT_LT(o.segments[j].sdlp, 0.05 / kSegFt);
      }
      delete k;
    }
  }
  // Without shifting, a course of the entry and exit lanes only is passed.
  std::vector<ConeLane> kept;
  for (const ConeLane& l : iso.cone_lanes())
    if (l.name != "offset") kept.push_back(l);
  const Environment env = seg_env(
      Course(std::vector<CourseSegment>(iso.segments().begin(), iso.segments().end()), kept),
      false);
  const SegOut o = seg_run(ScalarKernel(), env, so, r, plant);
  EXPECT_EQ(o.gates[0].cones_hit, 0.0);
  EXPECT_EQ(o.gates[0].all_gates_passed, 1.0);
}
