// The thesis's Monte Carlo in full lanes: the batched monte_carlo and Phase 2's subjects in
// lockstep (every round's candidates of all subjects in one batch) give the bits of one batch
// per candidate, the former form, on one and two threads; a refusal inside a search reaches the
// caller with the former form's message.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/analysis/thesis/thesis.hpp"
#include "thesis_fixtures.hpp"

namespace th = drivepop::analysis::thesis;
namespace engine = drivepop::engine;

namespace {

std::uint64_t lockstep_bits(double x) {
  return std::bit_cast<std::uint64_t>(x);
}

void expect_same(const th::McMeans& a, const th::McMeans& b, const std::string& what) {
  SCOPED_TRACE(what);
  const double th::McMeans::*fields[] = {&th::McMeans::ms_steer,    &th::McMeans::ms_steer_lp,
                                         &th::McMeans::ms_delta_l,  &th::McMeans::ms_lat,
                                         &th::McMeans::ms_yaw,      &th::McMeans::se_steer,
                                         &th::McMeans::se_steer_lp, &th::McMeans::se_delta_l,
                                         &th::McMeans::se_lat,      &th::McMeans::se_yaw};
  for (const auto f : fields) EXPECT_EQ(lockstep_bits(a.*f), lockstep_bits(b.*f));
  EXPECT_EQ(a.runs, b.runs);
  EXPECT_EQ(a.diverged, b.diverged);
}

void expect_same(const th::Phase2Subject& a, const th::Phase2Subject& b, const std::string& what) {
  SCOPED_TRACE(what);
  for (std::size_t k = 0; k < engine::kDriverColumns.size(); ++k)
    EXPECT_EQ(lockstep_bits(engine::driver_field(a.driver, k)),
              lockstep_bits(engine::driver_field(b.driver, k)));
  for (const double th::Phase2Subject::*f :
       {&th::Phase2Subject::r_y, &th::Phase2Subject::r_psi, &th::Phase2Subject::h_y,
        &th::Phase2Subject::h_psi, &th::Phase2Subject::search_ms_delta_l,
        &th::Phase2Subject::min_ms_delta_l, &th::Phase2Subject::ms_lat_without_drift})
    EXPECT_EQ(lockstep_bits(a.*f), lockstep_bits(b.*f));
  ASSERT_EQ(a.scan.size(), b.scan.size());
  for (std::size_t k = 0; k < a.scan.size(); ++k) {
    EXPECT_EQ(lockstep_bits(a.scan[k][0]), lockstep_bits(b.scan[k][0]));
    EXPECT_EQ(lockstep_bits(a.scan[k][1]), lockstep_bits(b.scan[k][1]));
  }
  EXPECT_EQ(a.matched, b.matched);
  EXPECT_EQ(a.drift_iterations, b.drift_iterations);
  EXPECT_EQ(a.drift_converged, b.drift_converged);
  EXPECT_EQ(a.y_m_clipped, b.y_m_clipped);
  expect_same(a.search, b.search, "search");
  expect_same(a.final, b.final, "final");
}

// Short runs (5 s + 20 s) and few replicates: the searches take their usual paths (scan,
// bisection, drift iterations) at a fraction of the cost.
th::Phase2Options short_options(th::ThresholdRule rule, th::DriftMode drift) {
  th::Phase2Options opt;
  opt.rule = rule;
  opt.drift = drift;
  opt.reading = th::LowPassReading::steer_lp;
  for (th::McOptions* m : {&opt.search, &opt.final}) {
    m->sim.warmup_s = 5.0;
    m->sim.duration_s = 20.0;
  }
  opt.search.replicates = 4;
  opt.final.replicates = 8;
  opt.drift_iterations = 3;
  opt.newton_steps = 3;
  return opt;
}

}  // namespace

TEST(ThesisLockstep, BatchedMonteCarloSameSeedSameBitsAsOneCallEach) {
  const th::ThesisData& d = drivepop::test::thesis_data();
  const th::CalibrationParams p = drivepop::test::engine_defaults();
  const engine::Vehicle v = th::thesis_vehicle(p);
  const engine::Environment env = th::thesis_environment(p);
  th::McOptions opt{{}, 5, 1975};  // 5 replicates: lane groups mix drivers
  opt.sim.warmup_s = 5.0;
  opt.sim.duration_s = 20.0;
  const std::vector<engine::Driver> p1 = th::phase1_drivers(d, d.table2);
  std::vector<th::McRequest> requests;
  for (std::size_t i = 0; i < th::kSubjects; ++i) {
    requests.push_back({p1[i], 1, i});
    requests.push_back({d.table4[i], 4, i});
  }
  const std::vector<th::McMeans> batched = th::monte_carlo(v, env, opt, requests);
  ASSERT_EQ(batched.size(), requests.size());
  for (std::size_t k = 0; k < requests.size(); ++k)
    expect_same(
        batched[k],
        th::monte_carlo(v, requests[k].driver, env, opt, requests[k].variant, requests[k].subject),
        "request " + std::to_string(k));
  opt.replicates = 1;
  EXPECT_THROW(th::monte_carlo(v, env, opt, requests), std::invalid_argument);
}

// Every rule and drift mode, lockstep on one and two threads against each subject in turn with
// one batch per candidate.
TEST(ThesisLockstep, Phase2SameSeedSameBitsAsOneBatchPerCandidate) {
  const th::ThesisData& d = drivepop::test::thesis_data();
  const th::CalibrationParams p = drivepop::test::engine_defaults();
  const struct {
    th::ThresholdRule rule;
    th::DriftMode drift;
  } cases[] = {{th::ThresholdRule::equal_ratio, th::DriftMode::fixed_point},
               {th::ThresholdRule::thesis_ratio, th::DriftMode::after_search},
               {th::ThresholdRule::two_targets, th::DriftMode::fixed_point}};
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(th::to_string(c.rule)) + ", " + th::to_string(c.drift));
    th::Phase2Options opt = short_options(c.rule, c.drift);
    opt.lockstep = false;
    const std::vector<th::Phase2Subject> alone = th::fit_phase2(d, d.table2, p, opt);
    opt.lockstep = true;
    for (int threads : {1, 2}) {
      const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
      const std::vector<th::Phase2Subject> lockstep = th::fit_phase2(d, d.table2, p, opt);
      ASSERT_EQ(lockstep.size(), alone.size());
      for (std::size_t i = 0; i < alone.size(); ++i)
        expect_same(lockstep[i], alone[i],
                    "subject " + std::to_string(i + 1) + ", threads " + std::to_string(threads));
    }
  }
}

// A refusal inside the searches (here the Monte Carlo's replicates) ends every subject's thread
// and reaches the caller as the former form throws it.
TEST(ThesisLockstep, Phase2RefusalInASubjectsThreadReachesTheCaller) {
  const th::ThesisData& d = drivepop::test::thesis_data();
  const th::CalibrationParams p = drivepop::test::engine_defaults();
  th::Phase2Options opt = short_options(th::ThresholdRule::equal_ratio, th::DriftMode::fixed_point);
  opt.final.replicates = 1;  // the searches run, the first final run is refused
  std::string alone, lockstep;
  opt.lockstep = false;
  try {
    th::fit_phase2(d, d.table2, p, opt);
  } catch (const std::invalid_argument& e) {
    alone = e.what();
  }
  opt.lockstep = true;
  try {
    th::fit_phase2(d, d.table2, p, opt);
  } catch (const std::invalid_argument& e) {
    lockstep = e.what();
  }
  EXPECT_EQ(alone, "monte_carlo: replicates = 1 violates replicates >= 2");
  EXPECT_EQ(lockstep, alone);
}
