#pragma once
// Running the blocks of a sweep (plan.hpp): what every block needs (SweepContext, built once)
// and the computation of one block: adaptation of its drivers to the variant's vehicle,
// linear stability, the runs through the kernel seam (one engine::RunBatch per block), the
// block's summary partials. Pure in the block: the same bits on any thread, rank or resume.

#include <cstdint>
#include <optional>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/study/adaptation.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/analysis/sweep/plan.hpp"
#include "drivepop/analysis/sweep/reduce.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::analysis {

struct SweepContext {
  std::uint64_t seed = 0;
  study::AdaptationRule rule = study::AdaptationRule::kFixed;
  const std::vector<study::Variant>* variants = nullptr;
  const std::vector<engine::Driver>* drivers = nullptr;
  std::optional<engine::Vehicle> reference;  // the un-swept vehicle the rule refers to
  std::vector<engine::Vehicle> vehicles;     // per variant
  std::vector<double> characteristic;        // per driver (NaN with the fixed rule)
  const engine::Kernel* kernel = nullptr;    // never null once built
};

// Builds the context (vehicles, the rule's per-driver characteristic, in parallel).
SweepContext make_context(const Config& cfg, const std::vector<study::Variant>& variants,
                          const std::vector<engine::Driver>& drivers, const engine::Kernel* kernel);

struct BlockResult {
  BlockSpan span;
  std::vector<engine::RunMeasures> runs;  // drivers x replicates, replicate fastest
  // The course's measures per segment (run-major, runs x its segments) and gates (per run), each
  // empty unless the variant's course has segments / cone lanes.
  std::vector<engine::SegmentMeasures> segments;
  std::vector<engine::GateMeasures> gates;
  std::vector<LinearStabilityRow> linear;  // per driver
  std::vector<double> gain_factor;         // per driver
  std::vector<std::uint8_t> adapted;       // per driver
  VariantCounts counts;
  std::uint64_t steps = 0;  // steps taken (a diverged run stops at its divergence)
};

BlockResult run_block(const SweepContext& ctx, const BlockSpan& span, std::size_t replicates);

}  // namespace drivepop::analysis
