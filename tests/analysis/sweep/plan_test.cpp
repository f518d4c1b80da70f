// Planning: the blocks tile the (variant, driver) grid exactly once, in driver range outer,
// variant inner order; the rank split gives every block to exactly one rank.
#include "drivepop/analysis/sweep/plan.hpp"

#include <gtest/gtest.h>

#include <vector>

using namespace drivepop;

TEST(Plan, BlocksTileEveryCellOnceInDocumentedOrder) {
  for (std::size_t B : {std::size_t{1}, std::size_t{3}, std::size_t{7}, std::size_t{50}}) {
    const analysis::SweepPlan p = analysis::plan_sweep(4, 10, 2, B, 1000);
    std::vector<int> seen(4 * 10, 0);
    for (std::size_t i = 0; i < p.blocks(); ++i) {
      const analysis::BlockSpan b = p.block(i);
      EXPECT_EQ(b.index, i);
      EXPECT_EQ(b.variant, i % 4);  // variant inner
      if (i >= 4) {
        EXPECT_GE(b.driver_begin, p.block(i - 4).driver_end);
      }
      for (std::size_t n = b.driver_begin; n < b.driver_end; ++n) ++seen[b.variant * 10 + n];
    }
    for (int s : seen) EXPECT_EQ(s, 1) << "block_drivers " << B;
  }
  EXPECT_THROW((void)analysis::plan_sweep(4, 10, 2, 3, 1000).block(16), std::out_of_range);
}

TEST(Plan, AutomaticBlockSizeAimsAtTheTargetSteps) {
  const analysis::SweepPlan p = analysis::plan_sweep(3, 100000, 2, 0, 20000);
  EXPECT_EQ(p.block_drivers, 100u);                                   // 4e6 / (20000 x 2)
  EXPECT_EQ(analysis::plan_sweep(3, 5, 1, 0, 10).block_drivers, 5u);  // clamped to N
}

TEST(Plan, EveryBlockHasExactlyOneRank) {
  for (int ranks : {1, 2, 3, 8}) {
    const std::size_t blocks = 29;
    std::vector<int> owners(blocks, 0);
    std::size_t total = 0;
    for (int r = 0; r < ranks; ++r) {
      std::size_t mine = 0;
      for (std::size_t b = 0; b < blocks; ++b)
        if (analysis::block_owner(b, ranks) == r) ++owners[b], ++mine;
      EXPECT_EQ(mine, analysis::blocks_of_rank(blocks, r, ranks));
      total += mine;
    }
    EXPECT_EQ(total, blocks);
    for (int o : owners) EXPECT_EQ(o, 1);
  }
}
