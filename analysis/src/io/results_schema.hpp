#pragma once
// Private to analysis/src/io: the schema of a results file that its writer and its reader
// share (docs/guide/results-format.md): the /runs columns (the engine's catalogue of measures,
// then diverged and samples), the /summary columns and the /drivers descriptions.

#include <array>
#include <string_view>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

namespace drivepop::analysis::results_schema {

// The double-valued columns of /runs, in file order: the engine's catalogue of measures.
inline constexpr const auto& kRunFields = engine::kRunMeasureFields;
inline constexpr const auto& kLinFields = engine::kLinearStabilityFields;

struct SummaryField {
  std::string_view name;
  std::string_view units;
  SummaryColumn Summary::*member;
  std::string_view description;
  bool optional = false;  // may be left empty by a writer (not written then)
};

inline constexpr std::array<SummaryField, 10> kSummaryFields = {{
    {"stable_fraction", "1", &Summary::stable_fraction,
     "fraction of the drivers whose linear loop is stable (lin_max_real < 0)"},
    {"diverged_fraction", "1", &Summary::diverged_fraction, "fraction of the runs that diverged"},
    {"sdlp_p50", "ft", &Summary::sdlp_p50, "median SDLP over the runs that did not diverge"},
    {"sdlp_p95", "ft", &Summary::sdlp_p95,
     "95th percentile of SDLP over the runs that did not diverge"},
    {"lane_exceed_prob", "1", &Summary::lane_exceed_prob,
     "fraction of the runs that left the lane at least once"},
    {"srr_p50", "1/min", &Summary::srr_p50,
     "median steering reversal rate (filtered, SAE J2944) over the runs that did not diverge",
     true},
    {"tlc_p50", "s", &Summary::tlc_p50,
     "median over the runs that did not diverge of their median time to line crossing", true},
    {"tlc_below_1s_frac_p50", "1", &Summary::tlc_below_1s_frac_p50,
     "median over the runs that did not diverge of their fraction of time with TLC < 1 s", true},
    {"lane_departures_p50", "1", &Summary::lane_departures_p50,
     "median count of lane departures over the runs that did not diverge", true},
    {"lane_departure_mean_s_p50", "s", &Summary::lane_departure_mean_s_p50,
     "median over the runs that did not diverge of their mean lane-departure duration", true},
}};

// The description of each /drivers column, in engine::kDriverColumns order.
inline constexpr std::array<std::string_view, 7> kDriverDescriptions = {
    "gain on lateral-position error e = y - y_m",
    "gain on yaw angle",
    "lateral-position threshold: the gate switches at |e| >= y0",
    "yaw threshold",
    "time constant of the driver's first-order lag",
    "mean square of make-work steering delta_H",
    "mean square of the reference drift y_m",
};
static_assert(kDriverDescriptions.size() == engine::kDriverColumns.size());

}  // namespace drivepop::analysis::results_schema
