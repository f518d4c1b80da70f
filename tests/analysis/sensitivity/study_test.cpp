// The sensitivity study end to end on the fitted population and the carson vehicle, at a small
// size: what must hold whatever the Monte Carlo error (an input the output does not depend on
// has Sobol indices exactly 0 and a Shapley effect within its interval of 0; the effects sum
// to the explained variance; deterministic outputs have no noise; the cross-check bounds), the
// same bits on 1 and 2 threads, and the two ways a study stops.
#include "drivepop/analysis/sensitivity/study.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::analysis;
using namespace drivepop::analysis::sensitivity;

namespace {

// Short runs, three driver inputs, the gust and the speed as vehicle inputs.
Config small_sensitivity_study(const std::string& outputs, double target = 1e-6,
                               int max_runs = 100000) {
  return parse_config(
      "seed = 5\n[simulation]\nwarmup_s = 5.0\nduration_s = 20.0\nprecision = \"double\"\n"
      "[lane]\nmargin_ft = 1.0\n"
      "[sensitivity]\noutputs = [" +
          outputs +
          "]\ndrivers = [\"k_y\", \"k_psi\", \"ms_delta_h\"]\npermutations = 40\n"
          "variance_samples = 300\nsobol_samples = 150\nreplicates = 2\nbootstrap = 100\n"
          "target_width = " +
          std::to_string(target) + "\nmax_runs = " + std::to_string(max_runs) +
          "\n[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 60\nhigh = 100\n"
          "[[sensitivity.input]]\nparameter = \"gust.ms_deg2\"\nlow = 1.5\nhigh = 3.5\n",
      "study.toml");
}

const drivepop::population::PopulationModel& model() {
  static const auto m =
      drivepop::analysis::study::population_model(parse_config("seed = 5\n", "seed.toml"));
  return m;
}

constexpr Eigen::Index kSpeed = 3;      // Shapley input index of vehicle.speed_ft_per_s
constexpr Eigen::Index kGust = 4;       // Shapley input index of gust.ms_deg2
constexpr Eigen::Index kSobolGust = 1;  // Sobol input index of gust.ms_deg2
constexpr Eigen::Index kSobolSpeed = 0;

bool same_sensitivity_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (std::bit_cast<std::uint64_t>(a(i)) != std::bit_cast<std::uint64_t>(b(i))) return false;
  return true;
}

}  // namespace

// The linear loop does not see the gust: its Sobol indices are exactly 0 (the pair of points
// differing in the gust alone gives the same value) and its Shapley effect is 0 within its
// interval; the speed, which enters the loop, is bounded by its first-order and total indices.
TEST(SensitivityStudy, StabilityOutputsIgnoreTheGustAndObeyTheCrossCheck) {
  const StudyResult r = run_study(
      small_sensitivity_study("\"lin_max_real\", \"phase_margin_deg\"", 1e-6, 6000), model());
  ASSERT_EQ(r.outputs.size(), 2u);
  ASSERT_EQ(r.inputs.size(), 5u);
  EXPECT_EQ(r.inputs[kGust].name, "gust.ms_deg2");
  EXPECT_EQ(r.sobol_inputs,
            (std::vector<std::string>{"vehicle.speed_ft_per_s", "gust.ms_deg2", "drivers"}));
  for (const auto& o : r.outputs) {
    SCOPED_TRACE(o.name);
    EXPECT_EQ(o.noise_variance, 0.0);  // deterministic: no replicates' spread
    ASSERT_TRUE(o.sobol);
    EXPECT_EQ(o.sobol->first_order.value(kSobolGust), 0.0);
    EXPECT_EQ(o.sobol->total.value(kSobolGust), 0.0);
    const auto& sh = o.shapley.normalised;
    EXPECT_LE(sh.lower(kGust), 0.0);
    EXPECT_GE(sh.upper(kGust), 0.0);
    EXPECT_LT(sh.standard_error(kGust), 0.1);  // so "contains 0" means something
    // Effects telescope to the explained variance in every order.
    EXPECT_NEAR(o.shapley.effects.value.sum(), o.shapley.explained_variance,
                1e-9 * o.shapley.variance);
    // Speed is independent of the other inputs: S_first <= Shapley / V <= S_total, each side
    // within 4 combined standard errors.
    const double s = sh.value(kSpeed);
    const auto& f = o.sobol->first_order;
    const auto& t = o.sobol->total;
    EXPECT_GE(s, f.value(kSobolSpeed) -
                     4.0 * std::hypot(sh.standard_error(kSpeed), f.standard_error(kSobolSpeed)));
    EXPECT_LE(s, t.value(kSobolSpeed) +
                     4.0 * std::hypot(sh.standard_error(kSpeed), t.standard_error(kSobolSpeed)));
  }
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.stop_reason.rfind("max_runs: ", 0), 0u) << r.stop_reason;
}

// Simulated outputs: the replicates' noise is measured (positive, below the variance) and not
// attributed: the effects sum to variance - noise. The study stops by max_runs after exactly
// as many batches as fit, or at once when the target is wide.
// The configuration accepts a list of output names and the study maps each to a measure: the
// two lists must agree (an accepted name the study cannot compute would throw here).
TEST(SensitivityStudy, EveryAcceptedOutputNameIsAnOutput) {
  for (const auto name : sensitivity_output_names()) {
    SCOPED_TRACE(std::string(name));
    const Config cfg = small_sensitivity_study("\"" + std::string(name) + "\"");
    EXPECT_GT(runs_per_batch(cfg), 0u);
  }
}

TEST(SensitivityStudy, RunOutputsCarryTheirNoiseAndStopAsConfigured) {
  Config cfg = small_sensitivity_study("\"sdlp\", \"lane_exceed_frac\", \"tlc_p05\"", 1e-6, 1);
  const std::size_t per_batch = runs_per_batch(cfg);
  EXPECT_EQ(per_batch, (300u + 40u * 4u * 3u + 150u * 5u) * 2u);
  cfg.sensitivity.max_runs = static_cast<std::int64_t>(2 * per_batch + per_batch / 2);
  const StudyResult r = run_study(cfg, model());
  EXPECT_EQ(r.batches, 2u);
  EXPECT_EQ(r.runs, 2 * per_batch);
  EXPECT_EQ(r.permutations, 80u);
  EXPECT_EQ(r.variance_points, 600u);
  for (const auto& o : r.outputs) {
    SCOPED_TRACE(o.name);
    EXPECT_GT(o.noise_variance, 0.0);
    EXPECT_LT(o.noise_variance, o.shapley.variance);
    EXPECT_NEAR(o.shapley.effects.value.sum() + o.noise_variance, o.shapley.variance,
                1e-9 * o.shapley.variance);
  }
  Config wide = small_sensitivity_study("\"sdlp\"", 100.0);
  const StudyResult w = run_study(wide, model());
  EXPECT_TRUE(w.converged);
  EXPECT_EQ(w.batches, 1u);
  EXPECT_EQ(w.stop_reason.rfind("converged: ", 0), 0u) << w.stop_reason;
}

TEST(SensitivityStudy, SameBitsOnOneAndTwoThreads) {
  Config cfg = small_sensitivity_study("\"sdlp\", \"lin_max_real\"", 1e-6, 1);
  cfg.sensitivity.permutations = 15;
  cfg.sensitivity.variance_samples = 100;
  cfg.sensitivity.sobol_samples = 50;
  cfg.sensitivity.max_runs = static_cast<std::int64_t>(2 * runs_per_batch(cfg));  // 2 batches
  StudyResult one, two;
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    one = run_study(cfg, model());
  }
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
    two = run_study(cfg, model());
  }
  EXPECT_EQ(one.batches, 2u);
  ASSERT_EQ(one.outputs.size(), two.outputs.size());
  for (std::size_t k = 0; k < one.outputs.size(); ++k) {
    EXPECT_TRUE(same_sensitivity_bits(one.outputs[k].shapley.effects.value,
                                      two.outputs[k].shapley.effects.value));
    EXPECT_TRUE(same_sensitivity_bits(one.outputs[k].shapley.effects.lower,
                                      two.outputs[k].shapley.effects.lower));
    EXPECT_TRUE(same_sensitivity_bits(one.outputs[k].sobol->total.value,
                                      two.outputs[k].sobol->total.value));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(one.outputs[k].noise_variance),
              std::bit_cast<std::uint64_t>(two.outputs[k].noise_variance));
  }
}

namespace {

// The batched kernel one plant at a time: each vehicle's runs in a batch of their own, as the
// study batched them before runs on different vehicles shared lanes. Counts the batches.
class OnePlantPerBatch final : public drivepop::engine::Kernel {
 public:
  const char* name() const override { return "one-plant-per-batch"; }
  using drivepop::engine::Kernel::run;
  // The study asks for no course output (segments and gates): refused here with plants.
  void run(const drivepop::engine::RunBatch& b, std::span<drivepop::engine::RunMeasures> out,
           const drivepop::engine::CourseOutput& course) const override {
    if (b.plants.empty()) return kernel_.run(b, out, course);
    if (!course.segments.empty() || !course.gates.empty())
      throw std::invalid_argument("OnePlantPerBatch: no CourseOutput with plants");
    for (std::uint32_t p = 0; p < b.plants.size(); ++p) {
      std::vector<drivepop::engine::Driver> ds;
      std::vector<drivepop::engine::RunKey> ks;
      std::vector<std::size_t> at;
      for (std::size_t i = 0; i < out.size(); ++i)
        if (b.plant_of[i] == p)
          ds.push_back(b.drivers[i]), ks.push_back(b.keys[i]), at.push_back(i);
      std::vector<drivepop::engine::RunMeasures> m(ds.size());
      kernel_.run({*b.plants[p].vehicle, *b.plants[p].environment, b.options, ds, ks}, m);
      for (std::size_t j = 0; j < at.size(); ++j) out[at[j]] = m[j];
      ++batches;
    }
  }
  mutable std::atomic<std::size_t> batches = 0;

 private:
  drivepop::engine::BatchedKernel kernel_;
};

}  // namespace

// A point's runs are keyed by the point: the study gives the same bits whether the kernel runs
// every point of a chunk in shared lanes (the default) or each point's vehicle in a batch of
// its own, float state (16 lanes of which a point's 2 replicates fill 2) and double.
TEST(SensitivityStudy, SameBitsWhateverTheBatchOfAPoint) {
  for (const char* precision : {"double", "float"}) {
    SCOPED_TRACE(precision);
    Config cfg = small_sensitivity_study("\"sdlp\", \"ms_steer\"", 1e-6, 1);
    cfg.simulation.precision = std::string(precision) == "float"
                                   ? drivepop::engine::Precision::kFloat
                                   : drivepop::engine::Precision::kDouble;
    cfg.sensitivity.permutations = 10;
    cfg.sensitivity.variance_samples = 60;
    cfg.sensitivity.sobol_samples = 30;
    cfg.sensitivity.max_runs = static_cast<std::int64_t>(runs_per_batch(cfg));  // 1 batch
    const StudyResult shared = run_study(cfg, model());
    OnePlantPerBatch alone;
    StudyOptions opt;
    opt.kernel = &alone;
    const StudyResult separate = run_study(cfg, model(), opt);
    EXPECT_GT(alone.batches, 100u);  // a batch per point: the vehicle inputs differ at each
    ASSERT_EQ(shared.outputs.size(), separate.outputs.size());
    for (std::size_t k = 0; k < shared.outputs.size(); ++k) {
      EXPECT_TRUE(same_sensitivity_bits(shared.outputs[k].shapley.effects.value,
                                        separate.outputs[k].shapley.effects.value));
      EXPECT_TRUE(same_sensitivity_bits(shared.outputs[k].sobol->first_order.value,
                                        separate.outputs[k].sobol->first_order.value));
      EXPECT_EQ(std::bit_cast<std::uint64_t>(shared.outputs[k].noise_variance),
                std::bit_cast<std::uint64_t>(separate.outputs[k].noise_variance));
    }
  }
}

TEST(SensitivityStudy, RefusesWhatItCannotDoNamingTheKey) {
  const auto message = [](const std::string& text) {
    try {
      validate_study(parse_config(text, "bad.toml"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("[population]\nadaptation = \"stability_margin\"\n[sensitivity]\n"),
            "bad.toml:2: population.adaptation = \"stability_margin\" violates: a sensitivity "
            "study needs \"fixed\"");
  EXPECT_EQ(message("[sensitivity]\ndrivers = [\"k_y\"]\n"),
            "bad.toml:2: sensitivity.drivers violates: the study needs >= 2 inputs (driver "
            "parameters and [[sensitivity.input]] together), has 1");
  EXPECT_EQ(message("[sensitivity]\nmax_runs = 10\n"),
            "bad.toml:2: sensitivity.max_runs = 10 violates >= the runs of one batch (4000)");
}

// Resolving a sensitivity study: the study's checks come after the configuration's and before
// the sweep's, so an adaptation rule that is no rule at all and an axis that does not act are
// refused as a sensitivity study refuses them; the resolved study has the base as its one
// variant and no drivers, and the command's hooks run.
TEST(SensitivityStudy, ResolvesThroughTheStudyLayerWithItsChecksFirst) {
  const auto message = [](const std::string& text) {
    try {
      (void)sensitivity::resolve_study(parse_config(text, "bad.toml"), "");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("[population]\nadaptation = \"retune\"\n[sensitivity]\n"),
            "bad.toml:2: population.adaptation = \"retune\" violates: a sensitivity study needs "
            "\"fixed\"");
  EXPECT_EQ(message("[sensitivity]\n[[sweep.axis]]\nparameter = \"vehicle.mass_kg\"\n"
                    "values = [4.0]\n"),
            "bad.toml:2: sweep.axis 'vehicle.mass_kg' violates: a sensitivity study has no sweep "
            "axes (give the key a range in [[sensitivity.input]])");
  // The configuration's own refusal comes first.
  Config c = parse_config("[sensitivity]\n[population]\nadaptation = \"retune\"\n", "bad.toml");
  c.vehicle.carson.gain_scale = -1;
  EXPECT_THROW(
      {
        try {
          (void)sensitivity::resolve_study(c, "");
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(), "bad.toml: vehicle.gain_scale = -1 violates gain_scale > 0");
          throw;
        }
      },
      std::invalid_argument);
  std::vector<std::string> calls;
  study::ResolveOptions ro;
  ro.before_variants = [&](const study::Study& s) {
    EXPECT_TRUE(s.variants.empty());
    calls.push_back("before_variants");
  };
  ro.with_drivers = [&](const study::Study&) { calls.push_back("with_drivers"); };
  const study::Study s =
      sensitivity::resolve_study(parse_config("[sensitivity]\n", "ok.toml"), "", ro);
  EXPECT_EQ(calls, (std::vector<std::string>{"before_variants"}));
  ASSERT_EQ(s.variants.size(), 1u);
  EXPECT_EQ(s.variants[0].label, "base");
  EXPECT_TRUE(s.drivers.empty());
}

// The file: complete, its format, every dataset described, the Shapley table labelled by the
// output and input scales.
TEST(SensitivityStudy, WritesADescribedLabelledFile) {
  const Config cfg = small_sensitivity_study("\"lin_max_real\"", 100.0);
  const StudyResult r = run_study(cfg, model());
  const std::string path = ::testing::TempDir() + "sensitivity_study_test.h5";
  write_study(path, cfg, r, "test");
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  EXPECT_EQ(root.string_attribute("format"), "drivepop.sensitivity");
  EXPECT_EQ(root.attribute<std::int64_t>("complete"), 1);
  EXPECT_EQ(root.string_attribute("stop_reason"), r.stop_reason);
  for (const auto& name : root.children())
    EXPECT_TRUE(root.open_dataset(name).has_attribute("description")) << name;
  const h5::Dataset sh = root.open_dataset("shapley_normalised");
  EXPECT_EQ(sh.dims(), (std::vector<hsize_t>{1, 5}));
  EXPECT_EQ(sh.dimension_names(), (std::vector<std::string>{"output", "input"}));
  EXPECT_EQ(root.read_strings("input_name")[kGust], "gust.ms_deg2");
  const auto values = sh.read<double>();
  EXPECT_EQ(values.data[kGust], r.outputs[0].shapley.normalised.value(kGust));
}
