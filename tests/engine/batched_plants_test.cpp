// Batches of runs on different vehicles and environments (RunBatch::plants): run for run the
// same bits as one batch per vehicle, on every path and in both precisions, and the scalar
// kernel's measures to rounding; a batch of two vehicle models is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/segment_measures.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

namespace {

// Vehicles of one model that differ in their numbers, each under its own environment.
struct PlantSet {
  const char* name;
  std::vector<Vehicle> vehicles;
  std::vector<Environment> envs;
  std::vector<Driver> drivers;
};

SimulationOptions plant_options(Precision p) {
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 30.0;
  so.lane_width_ft = 9.2;  // departures and a TLC 5th percentile above 0
  so.precision = p;
  return so;
}

Vehicle carson_with(double gain_scale, double b, double c, double speed = 80.67) {
  CarsonParams p;
  p.gain_scale = gain_scale;
  p.b = b;
  p.c = c;
  p.speed_ft_per_s = speed;
  return Vehicle::carson(p);
}

Environment gust_with(double ms, double corner) {
  Environment e;
  e.gust.ms = ms;
  e.gust.corner_rad_per_s = corner;
  return e;
}

const std::vector<Driver> kGated = {{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847},
                                    {0.61, 1.06, 0.67, 0.36, 0.5, 0.0693, 0.2990},
                                    {0.3, 0.7, 0.2, 0.1, 0.35, 0.02, 0.05}};

void add_course_sets(std::vector<PlantSet>& sets) {
  const auto clothoid = std::make_shared<const Course>(
      clothoid_curve_course(100.0, 400.0, 2500.0, 1200.0, 400.0, 100.0));
  Environment curve = gust_with(0.5, 0.5), ahead = curve;
  curve.course = clothoid;
  ahead.course = clothoid;
  ahead.anticipation.gain = 0.8;  // a feed-forward of each vehicle's own steady steering
  sets.push_back({"carson, clothoid, one speed",
                  {carson_with(7.26e-4, 1.6, 7.0), carson_with(6.6e-4, 1.9, 6.0)},
                  {curve, curve},
                  kGated});
  sets.push_back({"carson, clothoid, anticipation",
                  {carson_with(7.26e-4, 1.6, 7.0), carson_with(6.6e-4, 1.9, 6.0)},
                  {ahead, ahead},
                  kGated});
  sets.push_back({"carson, clothoid, two speeds",
                  {carson_with(7.26e-4, 1.6, 7.0, 80.67), carson_with(7.26e-4, 1.6, 7.0, 70.0)},
                  {curve, curve},
                  kGated});
}

std::vector<PlantSet> plant_sets() {
  std::vector<PlantSet> sets;
  sets.push_back({"carson, noise gust",
                  {carson_with(7.26e-4, 1.6, 7.0), carson_with(6.5e-4, 1.3, 7.5),
                   carson_with(8.1e-4, 2.0, 6.2)},
                  {gust_with(0.5, 0.5), gust_with(0.8, 0.5), gust_with(0.3, 1.5)},
                  kGated});
  BicycleParams heavy;
  heavy.mass_kg = 1900.0;
  heavy.cornering_rear_n_per_rad = 120000.0;
  Environment slip = gust_with(0.04, 1.0), slip2 = gust_with(0.06, 0.7);
  slip.gust.spectrum = slip2.gust.spectrum = GustSpectrum::kBandPass;
  slip.gust.entry = slip2.gust.entry = GustEntry::kSideSlip;
  sets.push_back({"bicycle, band-pass side slip",
                  {Vehicle::bicycle(BicycleParams{}), Vehicle::bicycle(heavy)},
                  {slip, slip2},
                  {{0.3, 0.9, 0.2, 0.1, 0.4, 0.08, 0.1}, {0.5, 1.1, 0.0, 0.0, 0.3, 0.05, 0.0}}});
  Environment step;
  step.gust.kind = GustKind::kStep;
  step.gust.step_deg = 0.3;
  step.gust.step_time_s = 12.0;
  sets.push_back(
      {"double integrator, step gust",
       {Vehicle::double_integrator({0.5, 1.17}), Vehicle::double_integrator({0.42, 1.3})},
       {step, step},
       {{0.5, 0.8, 0.1, 0.05, 0.5, 0.03, 0.02}, {0.4, 0.6, 0.0, 0.0, 0.5, 0.0, 0.0}}});
  add_course_sets(sets);
  return sets;
}

// Runs of every plant, driver and replicate, interleaved so that lane groups mix plants.
struct PlantRuns {
  std::vector<Plant> plants;
  std::vector<Driver> drivers;
  std::vector<RunKey> keys;
  std::vector<std::uint32_t> plant_of;
};

PlantRuns plant_runs(const PlantSet& s, std::uint64_t reps) {
  PlantRuns r;
  for (std::size_t p = 0; p < s.vehicles.size(); ++p)
    r.plants.push_back({&s.vehicles[p], &s.envs[p]});
  for (std::uint64_t k = 0; k < reps; ++k)
    for (std::size_t d = 0; d < s.drivers.size(); ++d)
      for (std::size_t p = 0; p < s.vehicles.size(); ++p) {
        r.drivers.push_back(s.drivers[d]);
        r.keys.push_back({7, 2, 100 * p + d, k});
        r.plant_of.push_back(static_cast<std::uint32_t>(p));
      }
  return r;
}

std::vector<RunMeasures> run_mixed(const Kernel& k, const PlantSet& s, const SimulationOptions& so,
                                   const PlantRuns& r) {
  std::vector<RunMeasures> out(r.keys.size());
  k.run({s.vehicles[0], s.envs[0], so, r.drivers, r.keys, r.plants, r.plant_of}, out);
  return out;
}

// Each plant's runs in a batch of their own (no plants: the batch's own vehicle), in the mixed
// batch's order.
std::vector<RunMeasures> run_separately(const Kernel& k, const PlantSet& s,
                                        const SimulationOptions& so, const PlantRuns& r) {
  std::vector<RunMeasures> out(r.keys.size());
  for (std::uint32_t p = 0; p < s.vehicles.size(); ++p) {
    std::vector<Driver> ds;
    std::vector<RunKey> ks;
    std::vector<std::size_t> at;
    for (std::size_t i = 0; i < r.keys.size(); ++i)
      if (r.plant_of[i] == p) ds.push_back(r.drivers[i]), ks.push_back(r.keys[i]), at.push_back(i);
    std::vector<RunMeasures> m(ks.size());
    k.run({s.vehicles[p], s.envs[p], so, ds, ks}, m);
    for (std::size_t j = 0; j < at.size(); ++j) out[at[j]] = m[j];
  }
  return out;
}

std::vector<KernelPath> plant_paths() {
  std::vector<KernelPath> p{KernelPath::kGeneric};
  if (BatchedKernel::avx2_available()) p.push_back(KernelPath::kAvx2);
  if (BatchedKernel::avx512_available()) p.push_back(KernelPath::kAvx512);
  return p;
}

}  // namespace

// A run's measures do not depend on the vehicles it shares lanes with: every run of a batch on
// two or three vehicles of one model (their numbers, gust levels and spectra different; on a
// course at one speed, with each vehicle's own feed-forward, and at two speeds) has the bits of
// the same run in a batch of its own vehicle, on every path, double and float state. The
// vehicles' runs differ from each other (else a kernel reading one lane's numbers for all would
// pass).
TEST(BatchedPlants, MixedVehiclesGiveTheBitsOfOneBatchPerVehicle) {
  std::size_t compared = 0;
  for (const PlantSet& s : plant_sets())
    for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
      const SimulationOptions so = plant_options(prec);
      const PlantRuns r = plant_runs(s, 3);
      for (KernelPath path : plant_paths()) {
        const BatchedKernel k(path);
        SCOPED_TRACE(std::string(s.name) + " " + k.name() + " " + to_string(prec));
        const auto mixed = run_mixed(k, s, so, r);
        const auto alone = run_separately(k, s, so, r);
        for (std::size_t i = 0; i < r.keys.size(); ++i, ++compared)
          EXPECT_TRUE(bitwise_equal(mixed[i], alone[i])) << "run " << i;
        // Runs 0 and 1: the same driver on plants 0 and 1.
        EXPECT_NE(mixed[0].ms_lat, mixed[1].ms_lat);
        EXPECT_FALSE(mixed[0].diverged);
      }
    }
  EXPECT_GT(compared, 0u);
}

// Run for run the scalar kernel's measures on the same mixed batches (double state), to the
// tolerance of BatchedKernel.AgreesWithScalarKernelRunForRunOnEveryPath (rounding amplified by
// the loop; a lane on another lane's numbers would be off by percent).
TEST(BatchedPlants, MixedVehiclesAgreeWithTheScalarKernel) {
  const SimulationOptions so = plant_options(Precision::kDouble);
  for (const PlantSet& s : plant_sets()) {
    const PlantRuns r = plant_runs(s, 2);
    const auto ref = run_mixed(ScalarKernel(), s, so, r);
    const auto got = run_mixed(BatchedKernel(), s, so, r);
    for (std::size_t i = 0; i < ref.size(); ++i) {
      SCOPED_TRACE(std::string(s.name) + " run " + std::to_string(i));
      ASSERT_EQ(ref[i].diverged, got[i].diverged);
      for (double RunMeasures::*m :
           {&RunMeasures::ms_steer, &RunMeasures::ms_lat, &RunMeasures::ms_yaw,
            &RunMeasures::ms_delta_h, &RunMeasures::ms_steer_lp, &RunMeasures::max_abs_lat})
        EXPECT_LE(std::abs(ref[i].*m - got[i].*m), 1e-9 * std::abs(ref[i].*m));
      EXPECT_EQ(ref[i].srr, got[i].srr);
      EXPECT_EQ(ref[i].lane_exceed_frac, got[i].lane_exceed_frac);
      EXPECT_EQ(ref[i].tlc_p05, got[i].tlc_p05);
      EXPECT_EQ(ref[i].lane_departures, got[i].lane_departures);
    }
  }
}

// One model per batch (a carson and a bicycle), plant_of one per run and an index into plants:
// both kernels refuse otherwise.
TEST(BatchedPlants, RefusesTwoModelsAndBadPlantIndices) {
  const Vehicle carson = thesis_vehicle(), bicycle = Vehicle::bicycle(BicycleParams{});
  const Environment env;
  const SimulationOptions so = plant_options(Precision::kDouble);
  const std::vector<Plant> plants = {{&carson, &env}, {&bicycle, &env}};
  const std::vector<Driver> ds(2, kGated[0]);
  const std::vector<RunKey> ks = {{1, 0, 0, 0}, {1, 0, 0, 1}};
  std::vector<RunMeasures> out(2);
  const std::vector<std::uint32_t> both = {0, 1}, past = {0, 2}, short_of = {0};
  const ScalarKernel scalar;
  const BatchedKernel batched;
  for (const Kernel* k :
       {static_cast<const Kernel*>(&scalar), static_cast<const Kernel*>(&batched)}) {
    SCOPED_TRACE(k->name());
    EXPECT_THROW(k->run({carson, env, so, ds, ks, plants, both}, out), std::invalid_argument);
    const std::span<const Plant> one(plants.data(), 1);
    EXPECT_THROW(k->run({carson, env, so, ds, ks, one, past}, out), std::invalid_argument);
    EXPECT_THROW(k->run({carson, env, so, ds, ks, one, short_of}, out), std::invalid_argument);
    EXPECT_NO_THROW(k->run({carson, env, so, ds, ks, one, std::vector<std::uint32_t>{0, 0}}, out));
  }
  try {
    batched.run({carson, env, so, ds, ks, plants, both}, out);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("one model (carson, 4 states) per batch"),
              std::string::npos)
        << e.what();
  }
}

namespace {

struct PlantCourseRuns {
  std::vector<RunMeasures> runs;
  std::vector<SegmentMeasures> segments;
  std::vector<GateMeasures> gates;
};

PlantCourseRuns plant_course_mixed(const Kernel& k, const PlantSet& s, const SimulationOptions& so,
                                   const PlantRuns& r, std::size_t n_seg) {
  PlantCourseRuns o{std::vector<RunMeasures>(r.keys.size()),
                    std::vector<SegmentMeasures>(r.keys.size() * n_seg),
                    std::vector<GateMeasures>(r.keys.size())};
  k.run({s.vehicles[0], s.envs[0], so, r.drivers, r.keys, r.plants, r.plant_of}, o.runs,
        {o.segments, o.gates});
  return o;
}

// Each plant's runs alone (no plants), written to the mixed batch's places.
PlantCourseRuns plant_course_alone(const Kernel& k, const PlantSet& s, const SimulationOptions& so,
                                   const PlantRuns& r, std::size_t n_seg) {
  PlantCourseRuns o{std::vector<RunMeasures>(r.keys.size()),
                    std::vector<SegmentMeasures>(r.keys.size() * n_seg),
                    std::vector<GateMeasures>(r.keys.size())};
  for (std::uint32_t p = 0; p < s.vehicles.size(); ++p) {
    std::vector<Driver> ds;
    std::vector<RunKey> ks;
    std::vector<std::size_t> at;
    for (std::size_t i = 0; i < r.keys.size(); ++i)
      if (r.plant_of[i] == p) ds.push_back(r.drivers[i]), ks.push_back(r.keys[i]), at.push_back(i);
    PlantCourseRuns m{std::vector<RunMeasures>(ks.size()),
                      std::vector<SegmentMeasures>(ks.size() * n_seg),
                      std::vector<GateMeasures>(ks.size())};
    k.run({s.vehicles[p], s.envs[p], so, ds, ks}, m.runs, {m.segments, m.gates});
    for (std::size_t j = 0; j < at.size(); ++j) {
      o.runs[at[j]] = m.runs[j];
      o.gates[at[j]] = m.gates[j];
      std::copy_n(m.segments.begin() + static_cast<std::ptrdiff_t>(j * n_seg), n_seg,
                  o.segments.begin() + static_cast<std::ptrdiff_t>(at[j] * n_seg));
    }
  }
  return o;
}

template <class T>
bool plant_same_bytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

}  // namespace

// With plants, a run's segments and gates are those of its own plant's course at its own speed
// (at 70 ft/s the boundaries and gates fall in other steps than at 80.67 ft/s, so those plants
// cannot share lanes; the two vehicles at one speed can): every run of the mixed batch has the
// bits of the same run in a batch of its own plant, measures, segments and gates, in both
// kernels and on every path. The plants' segments differ (else a kernel writing one plant's
// course for all would pass), and the segments and gates were written (not left NaN).
TEST(BatchedPlants, CourseOutputOfMixedVehiclesIsEachPlantsOwn) {
  Environment iso = gust_with(0.5, 0.5);
  iso.course = std::make_shared<const Course>(iso3888_1_course());
  const PlantSet s{"carson, ISO 3888-1, two speeds",
                   {carson_with(7.26e-4, 1.6, 7.0, 80.67), carson_with(6.6e-4, 1.9, 6.0, 80.67),
                    carson_with(7.26e-4, 1.6, 7.0, 70.0)},
                   {iso, iso, iso},
                   kGated};
  const std::size_t n_seg = iso.course->segments().size();
  const SimulationOptions so = plant_options(Precision::kDouble);
  const PlantRuns r = plant_runs(s, 2);
  std::vector<const Kernel*> kernels;
  const ScalarKernel scalar;
  kernels.push_back(&scalar);
  std::vector<BatchedKernel> batched;
  for (KernelPath path : plant_paths()) batched.emplace_back(path);
  for (const BatchedKernel& b : batched) kernels.push_back(&b);
  for (const Kernel* k : kernels) {
    SCOPED_TRACE(k->name());
    const PlantCourseRuns mixed = plant_course_mixed(*k, s, so, r, n_seg);
    const PlantCourseRuns alone = plant_course_alone(*k, s, so, r, n_seg);
    for (std::size_t i = 0; i < r.keys.size(); ++i) {
      EXPECT_TRUE(bitwise_equal(mixed.runs[i], alone.runs[i])) << "run " << i;
      EXPECT_TRUE(plant_same_bytes(mixed.gates[i], alone.gates[i])) << "run " << i;
      EXPECT_FALSE(std::isnan(mixed.gates[i].cones_hit)) << "run " << i;
    }
    for (std::size_t j = 0; j < mixed.segments.size(); ++j) {
      EXPECT_TRUE(plant_same_bytes(mixed.segments[j], alone.segments[j])) << "entry " << j;
      EXPECT_GT(mixed.segments[j].samples, 0) << "entry " << j;
    }
    // Runs 0, 1, 2: one driver on plants 0, 1 and 2; segment 1 of each.
    EXPECT_NE(mixed.segments[n_seg + 1].sdlp, mixed.segments[1].sdlp);
    EXPECT_NE(mixed.segments[2 * n_seg + 1].samples, mixed.segments[1].samples);
  }
}

// A CourseOutput has one segment count per batch: plants whose courses differ in it (ISO 3888-1
// and a clothoid curve) are refused by both kernels when segments are asked for, and run with
// gates alone or without a CourseOutput (each run then on its own course).
TEST(BatchedPlants, RefusesSegmentsOfCoursesWithOtherSegmentCounts) {
  Environment iso = gust_with(0.5, 0.5), curve = iso;
  iso.course = std::make_shared<const Course>(iso3888_1_course());
  curve.course = std::make_shared<const Course>(
      clothoid_curve_course(100.0, 400.0, 2500.0, 1200.0, 400.0, 100.0));
  ASSERT_NE(iso.course->segments().size(), curve.course->segments().size());
  const Vehicle carson = thesis_vehicle();
  const SimulationOptions so = plant_options(Precision::kDouble);
  const std::vector<Plant> plants = {{&carson, &iso}, {&carson, &curve}};
  const std::vector<Driver> ds(2, kGated[0]);
  const std::vector<RunKey> ks = {{1, 0, 0, 0}, {1, 0, 0, 1}};
  const std::vector<std::uint32_t> both = {0, 1};
  std::vector<RunMeasures> out(2);
  std::vector<SegmentMeasures> segs(2 * iso.course->segments().size());
  std::vector<GateMeasures> gates(2);
  const ScalarKernel scalar;
  const BatchedKernel batched;
  for (const Kernel* k :
       {static_cast<const Kernel*>(&scalar), static_cast<const Kernel*>(&batched)}) {
    SCOPED_TRACE(k->name());
    const RunBatch b{carson, iso, so, ds, ks, plants, both};
    try {
      k->run(b, out, {segs, gates});
      ADD_FAILURE() << "not refused";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("one segment count per batch"), std::string::npos)
          << e.what();
    }
    gates.assign(2, GateMeasures{});
    EXPECT_NO_THROW(k->run(b, out, {{}, gates}));
    EXPECT_FALSE(std::isnan(gates[0].cones_hit));  // ISO 3888-1's cones
    EXPECT_EQ(gates[1].cones_hit, 0.0);            // the curve has no cone lanes: none hit
    EXPECT_NO_THROW(k->run(b, out));
  }
}
