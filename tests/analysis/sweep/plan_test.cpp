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

TEST(Plan, EveryBlockHasExactlyOneRankAndEveryRankEveryVariant) {
  const analysis::SweepPlan p = analysis::plan_sweep(4, 40, 1, 5, 1000);  // 8 ranges x 4
  for (int ranks : {1, 2, 3, 4}) {
    std::vector<int> per_rank(static_cast<std::size_t>(ranks), 0);
    std::vector<std::vector<int>> variants(static_cast<std::size_t>(ranks), std::vector<int>(4, 0));
    for (std::size_t b = 0; b < p.blocks(); ++b) {
      const int r = analysis::block_owner(p, b, ranks);
      ASSERT_GE(r, 0);
      ASSERT_LT(r, ranks);
      ++per_rank[static_cast<std::size_t>(r)];
      ++variants[static_cast<std::size_t>(r)][p.block(b).variant];
      if (p.block(b).variant > 0 && ranks > 1) {  // neighbours in a driver range
        EXPECT_NE(r, analysis::block_owner(p, b - 1, ranks)) << "block " << b;
      }
    }
    // 32 blocks: as even as the counts allow, and every rank computes every variant (the
    // diagonal), so a cheap or dear variant does not land on one rank.
    for (int n : per_rank) EXPECT_NEAR(n, 32.0 / ranks, 1.0);
    for (const auto& v : variants)
      for (int n : v) EXPECT_GT(n, 0);
  }
}
