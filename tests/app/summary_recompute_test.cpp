// Every /summary quantity of a results file written by `drivepop sweep` recomputed here from the
// file's own stored cells (/runs and the linear stability rows), with code independent of
// analysis/src/sweep/summary.cpp: stable fraction, diverged fraction, lane-exceedance
// probability and their 95 % Wilson intervals, the SDLP median and 95th percentile (linear
// interpolation between order statistics, type 7) over the non-diverged runs, and their
// intervals (two order statistics of the same runs, around the estimate).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "drivepop/analysis/io/results.hpp"
#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::run;

namespace {

struct Interval {
  double low, high;
};

Interval wilson95(double k, double n) {
  const double z = 1.959963984540054, p = k / n;  // z: the 97.5 % normal quantile
  const double denom = 1.0 + z * z / n;
  const double centre = (p + z * z / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom;
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

double type7(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double h = (static_cast<double>(v.size()) - 1.0) * p;
  const std::size_t i = static_cast<std::size_t>(h);
  return i + 1 < v.size() ? v[i] + (h - static_cast<double>(i)) * (v[i + 1] - v[i]) : v[i];
}

}  // namespace

TEST(SummaryRecompute, EveryQuantityFollowsFromTheStoredCells) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_summary_recompute_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Gains from comfortable to far past the stability boundary: stable, unstable and diverged
  // cells all occur, so no count is trivially all or nothing.
  std::ofstream(dir / "c.toml") << "seed = 21\n[simulation]\nwarmup_s = 5.0\nduration_s = 40.0\n"
                                   "replicates = 2\n[population]\nn = 60\n[[sweep.axis]]\n"
                                   "parameter = \"vehicle.gain_scale\"\n"
                                   "values = [0.0005, 0.0009, 0.003, 0.008]\n";
  const std::string out = (dir / "r.h5").string();
  const auto r = run("sweep -q " + (dir / "c.toml").string() + " --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const drivepop::analysis::ResultsReader rd(out);
  ASSERT_TRUE(rd.info().complete);
  const auto runs = rd.runs();
  const auto sum = rd.summary();
  ASSERT_EQ(sum.stable_fraction.value.size(), runs.variants);
  std::size_t any_unstable = 0, any_diverged = 0, any_stable = 0;
  for (std::size_t v = 0; v < runs.variants; ++v) {
    SCOPED_TRACE("variant " + std::to_string(v));
    double stable = 0, diverged = 0, exceed = 0;
    std::vector<double> sdlp;
    for (std::size_t n = 0; n < runs.drivers; ++n) {
      stable += runs.linear[runs.index(v, n, 0)].max_real < 0.0;
      for (std::size_t k = 0; k < runs.replicates; ++k) {
        const auto& m = runs.at(v, n, k);
        diverged += m.diverged;
        exceed += m.diverged || m.lane_exceed_frac > 0.0;
        if (!m.diverged && std::isfinite(m.sdlp)) sdlp.push_back(m.sdlp);
      }
    }
    const double nd = static_cast<double>(runs.drivers);
    const double nr = static_cast<double>(runs.drivers * runs.replicates);
    any_unstable += stable<nd, any_stable += stable> 0, any_diverged += diverged > 0;
    auto expect_column = [&](const drivepop::analysis::SummaryColumn& c, double k, double n,
                             const char* what) {
      EXPECT_DOUBLE_EQ(c.value[v], k / n) << what;
      const Interval w = wilson95(k, n);
      EXPECT_NEAR(c.ci_low[v], w.low, 1e-12) << what;
      EXPECT_NEAR(c.ci_high[v], w.high, 1e-12) << what;
    };
    expect_column(sum.stable_fraction, stable, nd, "stable_fraction");
    expect_column(sum.diverged_fraction, diverged, nr, "diverged_fraction");
    expect_column(sum.lane_exceed_prob, exceed, nr, "lane_exceed_prob");
    if (sdlp.empty()) continue;  // censored: a documented bound, not a statistic of cells
    for (const auto& [col, p] : {std::pair{&sum.sdlp_p50, 0.5}, std::pair{&sum.sdlp_p95, 0.95}}) {
      EXPECT_NEAR(col->value[v], type7(sdlp, p), 1e-12 * type7(sdlp, p)) << p;
      // The interval's ends are order statistics of the same runs and hold the estimate.
      EXPECT_NE(std::find(sdlp.begin(), sdlp.end(), col->ci_low[v]), sdlp.end()) << p;
      EXPECT_NE(std::find(sdlp.begin(), sdlp.end(), col->ci_high[v]), sdlp.end()) << p;
      EXPECT_LE(col->ci_low[v], col->value[v]) << p;
      EXPECT_GE(col->ci_high[v], col->value[v]) << p;
    }
  }
  EXPECT_GT(any_unstable, 0u);
  EXPECT_GT(any_stable, 0u);
  EXPECT_GT(any_diverged, 0u);
  fs::remove_all(dir);
}
