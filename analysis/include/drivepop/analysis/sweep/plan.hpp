#pragma once
// Planning a sweep's work: blocks of (variant, driver range) with all replicates, numbered
// driver range outer, variant inner (an interrupted file holds every variant for its first
// drivers). Everything here is a pure function of the block index and the sweep's shape, so a
// thread, an MPI rank or a resumed process agree on what block i is and who computes it.

#include <cstddef>
#include <cstdint>

namespace drivepop::analysis {

struct BlockSpan {
  std::size_t index = 0;
  std::size_t variant = 0;
  std::size_t driver_begin = 0, driver_end = 0;
  std::size_t drivers() const noexcept { return driver_end - driver_begin; }
};

struct SweepPlan {
  std::size_t variants = 0, drivers = 0, replicates = 1;
  std::size_t block_drivers = 1;  // drivers per block (the last range may be shorter)

  std::size_t driver_ranges() const noexcept {
    return (drivers + block_drivers - 1) / block_drivers;
  }
  std::size_t blocks() const noexcept { return driver_ranges() * variants; }
  std::size_t runs() const noexcept { return variants * drivers * replicates; }
  BlockSpan block(std::size_t index) const;  // index < blocks()
};

inline constexpr double kTargetBlockSteps = 4e6;  // steps per block when block_drivers = 0

// The plan of V variants x N drivers x R replicates; block_drivers = 0 picks about
// kTargetBlockSteps steps per block for runs of max_steps steps. Throws on a zero extent.
SweepPlan plan_sweep(std::size_t variants, std::size_t drivers, std::size_t replicates,
                     std::size_t block_drivers, std::int64_t max_steps);

// The rank that computes and writes a block on `ranks` ranks: (driver range + variant) mod
// ranks, a diagonal round robin. Every rank gets every variant in turn (variants differ in
// cost: a speed that diverges early is cheap), and neighbouring blocks go to different ranks.
inline int block_owner(const BlockSpan& b, std::size_t block_drivers, int ranks) noexcept {
  const std::size_t range = b.driver_begin / block_drivers;
  return static_cast<int>((range + b.variant) % static_cast<std::size_t>(ranks));
}
inline int block_owner(const SweepPlan& plan, std::size_t index, int ranks) {
  return block_owner(plan.block(index), plan.block_drivers, ranks);
}

}  // namespace drivepop::analysis
