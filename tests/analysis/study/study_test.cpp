// The study layer: a factorial axis is refused when a value repeats (the variants would not
// form a grid), naming the axis and its origin; resolve_study runs its checks in order and
// gives the variants their vehicles.
#include "drivepop/analysis/study/study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/engine/vehicle.hpp"
#include "drivepop/population/tables.hpp"

using namespace drivepop;
namespace study = drivepop::analysis::study;

namespace {

std::string study_refusal(const analysis::Config& c) {
  try {
    (void)study::resolve_study(c, "");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

analysis::Config with_axis(const std::string& values) {
  return analysis::parse_config(
      "[population]\nn = 3\n\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n" + values +
          "\n",
      "g.toml");
}

}  // namespace

TEST(StudyGrid, ARepeatedFactorialValueIsRefusedNamingTheAxisAndItsLine) {
  const std::string listed = study_refusal(with_axis("values = [60.0, 70.0, 60.0]"));
  EXPECT_EQ(listed.rfind("g.toml:4: sweep.axis 'vehicle.speed_ft_per_s' violates: value 60 is "
                         "repeated",
                         0),
            0u)
      << listed;
  const std::string range = study_refusal(with_axis("start = 60.0\nstop = 60.0\ncount = 3"));
  EXPECT_NE(range.find("sweep.axis 'vehicle.speed_ft_per_s' violates: value 60 is repeated"),
            std::string::npos)
      << range;
  EXPECT_EQ(range.rfind("g.toml:4: ", 0), 0u) << range;
  EXPECT_EQ(study_refusal(with_axis("start = 60.0\nstop = 60.0\ncount = 1")), "accepted");
  EXPECT_EQ(study_refusal(with_axis("values = [60.0, 70.0]")), "accepted");
}

TEST(StudyGrid, ZippedAxesMayRepeatAValue) {
  analysis::Config c;
  c.population.n = 3;
  c.sweep_combine = analysis::SweepCombine::kZip;
  c.sweep_axes = {{analysis::resolve_param("vehicle.speed_ft_per_s"), {60.0, 60.0}},
                  {analysis::resolve_param("vehicle.gain_scale"), {1e-3, 2e-3}}};
  EXPECT_EQ(study_refusal(c), "accepted");
}

TEST(ResolveStudy, ChecksBeforeTheDriversThenDrawsThemThenChecksTheTimeStep) {
  analysis::Config c = study::default_config();
  c.population.n = 4;
  std::vector<std::string> calls;
  study::ResolveOptions ro;
  ro.before_drivers = [&](const study::Study& s) {
    EXPECT_EQ(s.variants.size(), 25u);
    EXPECT_TRUE(s.drivers.empty());
    calls.push_back("before");
  };
  ro.with_drivers = [&](const study::Study& s) {
    EXPECT_EQ(s.drivers.size(), 4u);
    calls.push_back("with");
  };
  const study::Study s = study::resolve_study(c, "", ro);
  EXPECT_EQ(calls, (std::vector<std::string>{"before", "with"}));
  ASSERT_EQ(s.variants.size(), 25u);
  // Every variant's vehicle is the one its configuration builds.
  for (const auto& v : s.variants) {
    const engine::Vehicle expect = analysis::make_vehicle(study::apply(s.config, v).vehicle);
    EXPECT_EQ(v.vehicle.A(), expect.A()) << v.label;
    EXPECT_EQ(v.vehicle.B(), expect.B()) << v.label;
  }
  EXPECT_EQ(study::apply(s.config, s.variants[7]).vehicle.speed_ft_per_s,
            c.sweep_axes[0].values[1]);

  // A step coarser than a tenth of the fastest time constant is refused after the drivers.
  c.simulation.dt_s = 0.5;
  calls.clear();
  try {
    (void)study::resolve_study(c, "", ro);
    ADD_FAILURE() << "dt_s = 0.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.dt_s = 0.5 violates dt_s <= T/10"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(calls, (std::vector<std::string>{"before", "with"}));
  ro.time_step = false;  // a study that simulates nothing skips it
  EXPECT_NO_THROW((void)study::resolve_study(c, "", ro));
}

TEST(ResolveStudy, ABadAxisIsRefusedBeforeAnyHook) {
  analysis::Config c = study::default_config();
  c.sweep_axes[0].values = {-1.0};
  bool called = false;
  study::ResolveOptions ro;
  ro.before_drivers = [&](const study::Study&) { called = true; };
  EXPECT_THROW((void)study::resolve_study(c, "", ro), std::invalid_argument);
  EXPECT_FALSE(called);
}

// Every (variant, driver) pair's loop is checked, not a sample: 100 variants x 2000 drivers of
// Table 4's first driver (whose loop allows dt = 0.01 s), but the second driver's lag is 0.02 s,
// so its loop has a pole near -1/tau = -50 1/s and T/10 is about 0.002 s < dt. A stride over
// the drivers (2 here, as the check once used above 1e5 pairs) skips exactly that driver. The
// study_refusal names it (driver 2, 1-based) on one thread and on two alike.
TEST(TimeStep, EveryPairIsCheckedOnOneAndTwoThreads) {
  study::Study s;
  s.config = analysis::Config{};
  const study::Variant base = study::expand_variants(s.config).front();
  s.variants.assign(100, base);
  s.drivers.assign(2000, population::carson1975_phase2_drivers().front());
  EXPECT_NO_THROW(study::check_time_steps(s));  // the slow drivers alone pass
  s.drivers[1].tau = 0.02;
  for (const int threads : {1, 2}) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads));
    try {
      study::check_time_steps(s);
      ADD_FAILURE() << "a loop too fast for dt = 0.01 s accepted on " << threads << " threads";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("simulation.dt_s = 0.01 violates dt_s <= T/10"), std::string::npos)
          << what;
      EXPECT_NE(what.find("(driver 2 on"), std::string::npos) << what;
    }
  }
  // The fastest loop is the lagged driver's: T within 20 % of its tau (the lag pole dominates).
  const study::TimeConstant t = study::fastest_time_constant(s.config, s.drivers);
  EXPECT_EQ(t.driver, 1u);
  EXPECT_NEAR(t.seconds, 0.02, 0.004);
}

// resolve_study names a study_refusal's origin from the key the study_refusal carries, once: an
// origin that reads like a key (a caller's words) is not read back as one.
TEST(ResolveStudy, LocatesRefusalsByTheirKeyOnce) {
  analysis::Config c;
  c.population.n = 3;
  c.vehicle.carson.c = std::nan("");
  c.origin["vehicle.c"] = "vehicle.b (a caller)";
  c.origin["vehicle.b"] = "b.toml:1";
  try {
    (void)study::resolve_study(c, "");
    ADD_FAILURE() << "vehicle.c = nan accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "vehicle.b (a caller): vehicle.c = nan violates finite value");
  }
  c.vehicle.carson.c = 7.0;
  c.sweep_axes = {{analysis::resolve_param("vehicle.c"), {4.0, 4.0}}};
  try {
    (void)study::resolve_study(c, "");
    ADD_FAILURE() << "a repeated value accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "vehicle.b (a caller): sweep.axis 'vehicle.c' violates: value 4 is repeated (a "
                 "factorial axis lists each value once; start = stop needs count = 1)");
  }
  c.sweep_axes = {{analysis::resolve_param("vehicle.c"), {4.0}}};
  c.population.adaptation = "retune";
  c.origin["population.adaptation"] = "--adaptation";
  try {
    (void)study::resolve_study(c, "");
    ADD_FAILURE() << "adaptation retune accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "--adaptation: population.adaptation = \"retune\" violates one of \"fixed\" "
                 "\"crossover\" \"natural_frequency\"");
  }
}
