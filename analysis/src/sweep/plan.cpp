#include "drivepop/analysis/sweep/plan.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace drivepop::analysis {

BlockSpan SweepPlan::block(std::size_t index) const {
  if (index >= blocks())
    throw std::out_of_range("SweepPlan::block: index " + std::to_string(index) +
                            " violates index < " + std::to_string(blocks()));
  BlockSpan b;
  b.index = index;
  b.variant = index % variants;
  b.driver_begin = (index / variants) * block_drivers;
  b.driver_end = std::min(drivers, b.driver_begin + block_drivers);
  return b;
}

SweepPlan plan_sweep(std::size_t variants, std::size_t drivers, std::size_t replicates,
                     std::size_t block_drivers, std::int64_t max_steps) {
  if (variants == 0 || drivers == 0 || replicates == 0)
    throw std::invalid_argument("plan_sweep: variants = " + std::to_string(variants) +
                                ", drivers = " + std::to_string(drivers) + ", replicates = " +
                                std::to_string(replicates) + " must all be >= 1");
  std::size_t b = block_drivers;
  if (b == 0)
    b = static_cast<std::size_t>(
        std::ceil(kTargetBlockSteps / (static_cast<double>(std::max<std::int64_t>(max_steps, 1)) *
                                       static_cast<double>(replicates))));
  SweepPlan p;
  p.variants = variants;
  p.drivers = drivers;
  p.replicates = replicates;
  p.block_drivers = std::clamp<std::size_t>(b, 1, drivers);
  return p;
}

}  // namespace drivepop::analysis
