// Tests of the catalogue of measures (engine/measure_catalogue.hpp): names unique, every field
// of RunMeasures seen by the reproducibility check, the sensitivity outputs each in its place.

#include "drivepop/engine/measure_catalogue.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

namespace engine = drivepop::engine;

TEST(MeasureCatalogue, NamesAreUniqueAcrossTheTables) {
  std::set<std::string> names;
  std::size_t count = 0;
  auto add = [&](const auto& table) {
    for (const auto& f : table) {
      EXPECT_FALSE(f.name.empty());
      EXPECT_FALSE(f.units.empty()) << f.name;
      EXPECT_FALSE(f.description.empty()) << f.name;
      names.insert(std::string(f.name));
      ++count;
    }
  };
  add(engine::kRunMeasureFields);
  add(engine::kLinearStabilityFields);
  add(engine::kMarginFields);
  EXPECT_EQ(names.size(), count);
}

TEST(MeasureCatalogue, BitwiseEqualSeesEveryField) {
  const engine::RunMeasures a;
  EXPECT_TRUE(engine::bitwise_equal(a, a));
  for (const auto& f : engine::kRunMeasureFields) {
    engine::RunMeasures b;
    b.*f.member = 1.0;
    EXPECT_FALSE(engine::bitwise_equal(a, b)) << f.name;
    engine::RunMeasures c;  // another NaN payload is another value
    c.*f.member = -std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(engine::bitwise_equal(a, c)) << f.name;
  }
  engine::RunMeasures d;
  d.diverged = true;
  EXPECT_FALSE(engine::bitwise_equal(a, d));
  engine::RunMeasures s;
  s.samples = 1;
  EXPECT_FALSE(engine::bitwise_equal(a, s));
}

// The outputs a sensitivity study offers, in the order the configuration reference lists them
// (docs/guide/configuration.md, [sensitivity] outputs): written out here, not derived.
TEST(MeasureCatalogue, SensitivityOutputsAreTheDocumentedOnesInOrder) {
  const std::vector<std::string> expected = {"sdlp",
                                             "lane_exceed_frac",
                                             "ms_steer",
                                             "ms_lat",
                                             "ms_yaw",
                                             "ms_delta_l",
                                             "max_abs_lat",
                                             "srr",
                                             "srr_unfiltered",
                                             "tlc_p50",
                                             "tlc_p05",
                                             "tlc_below_1s_frac",
                                             "lane_departures",
                                             "lane_departure_mean_s",
                                             "lin_max_real",
                                             "phase_margin_deg",
                                             "gain_margin_db",
                                             "delay_margin_s"};
  ASSERT_EQ(engine::kSensitivityOutputs.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const engine::SensitivityOutput& o = engine::kSensitivityOutputs[i];
    EXPECT_EQ(o.name, expected[i]);
    EXPECT_EQ((o.run != nullptr) + (o.linear != nullptr) + (o.margin != nullptr), 1) << o.name;
  }
}

// Each output's units and member are its catalogue line's.
TEST(MeasureCatalogue, SensitivityOutputsAreTheirCatalogueFields) {
  for (const engine::SensitivityOutput& o : engine::kSensitivityOutputs) {
    int found = 0;
    for (const auto& f : engine::kRunMeasureFields)
      if (f.name == o.name) found += f.units == o.units && f.member == o.run && f.sensitivity > 0;
    for (const auto& f : engine::kLinearStabilityFields)
      if (f.name == o.name)
        found += f.units == o.units && f.member == o.linear && f.sensitivity > 0;
    for (const auto& f : engine::kMarginFields)
      if (f.name == o.name)
        found += f.units == o.units && f.member == o.margin && f.sensitivity > 0;
    EXPECT_EQ(found, 1) << o.name;
  }
}
