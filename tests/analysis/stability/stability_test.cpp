// The stability map and boundaries: thread-count independence, the boundary against a dense
// eigenvalue scan and against the gain margin (speed enters the carson vehicle only through
// its gain), population fractions as order statistics, the intervals over refitted populations
// (--populations), and the /stability layout.
#include "drivepop/analysis/stability/stability.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include "drivepop/analysis/study/study.hpp"
#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/sampler.hpp"

using namespace drivepop;
using namespace drivepop::analysis;
using namespace drivepop::analysis::stability;

namespace {

std::vector<engine::Driver> some_drivers(std::size_t n) {
  std::vector<engine::Driver> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(n);
    out[i].k_y = 0.4 + 0.8 * t;
    out[i].k_psi = 0.8 + 1.2 * std::fmod(7.3 * t, 1.0);
    out[i].y0 = 0.6 * std::fmod(3.1 * t, 1.0);
    out[i].psi0 = 0.5 * std::fmod(5.7 * t, 1.0);
    out[i].tau = 0.5;
  }
  return out;
}

std::vector<Config> speed_variants(const std::vector<double>& speeds) {
  std::vector<Config> out;
  for (double u : speeds) {
    Config c;
    c.vehicle.speed_ft_per_s = u;
    out.push_back(c);
  }
  return out;
}

bool same_stability_bits(const PairStability& a, const PairStability& b) {
  const double x[] = {a.linear.max_real,
                      a.margins.gain_margin_db,
                      a.margins.phase_margin_deg,
                      a.margins.delay_margin_s,
                      a.margins.gain_crossover_rad_per_s,
                      a.margins.phase_crossover_rad_per_s,
                      a.limit_cycle_amplitude_ft,
                      a.limit_cycle_freq_rad_per_s,
                      a.unstable_cycle_amplitude_ft,
                      a.refined_amplitude_ft,
                      a.refined_freq_rad_per_s};
  const double y[] = {b.linear.max_real,
                      b.margins.gain_margin_db,
                      b.margins.phase_margin_deg,
                      b.margins.delay_margin_s,
                      b.margins.gain_crossover_rad_per_s,
                      b.margins.phase_crossover_rad_per_s,
                      b.limit_cycle_amplitude_ft,
                      b.limit_cycle_freq_rad_per_s,
                      b.unstable_cycle_amplitude_ft,
                      b.refined_amplitude_ft,
                      b.refined_freq_rad_per_s};
  return std::memcmp(x, y, sizeof x) == 0 && a.stable_cycles == b.stable_cycles &&
         a.unstable_cycles == b.unstable_cycles && a.refined_status == b.refined_status;
}

// A noise-free run of driver d on vehicle v (no make-work, no drift, no gust) from y(0) =
// y_init, the rest of the state 0: 300 s settling, then over 300 s the dominant frequency of y
// (the largest first-harmonic amplitude over a scan of w, 0.01 rad/s steps, then 0.0005 around
// the peak) and y's first-harmonic amplitude there.
struct SimulatedCycle {
  bool diverged = false;
  double amplitude_ft = 0.0, freq_rad_per_s = 0.0;
};
SimulatedCycle simulate_cycle(const engine::Vehicle& v, const engine::Driver& d_in, double y_init) {
  engine::Driver d = d_in;
  d.ms_delta_h = 0;
  d.ms_y_m = 0;
  engine::Environment env;
  env.gust.kind = engine::GustKind::kNone;
  engine::SimulationOptions opt;
  opt.precision = engine::Precision::kDouble;
  opt.warmup_s = 300;
  opt.duration_s = 300;
  const engine::ClosedLoop loop(v, d, env, opt);
  engine::RunOptions ro;
  ro.noise = false;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(loop.states());
  x0(0) = y_init / loop.c_lat()(0);  // carson: state 0 enters y alone
  ro.initial_state = x0;
  engine::HistoryBuffer h;
  ro.history = &h;
  const engine::RunMeasures m = engine::simulate_run(loop, engine::RunKey{1, 0, 0, 0}, ro);
  SimulatedCycle out;
  out.diverged = m.diverged;
  const std::size_t n = h.y.size(), i0 = n / 2;
  // |first harmonic| of y at w over the observed half, the phasor advanced by rotation.
  const auto amplitude = [&](double w, std::size_t stride) {
    const double dt = h.t[i0 + stride] - h.t[i0];
    const std::complex<double> step = std::polar(1.0, -w * dt);
    std::complex<double> e = std::polar(1.0, -w * h.t[i0]), sum = 0.0;
    std::size_t count = 0;
    for (std::size_t i = i0; i < n; i += stride, e *= step, ++count) sum += h.y[i] * e;
    return 2.0 * std::abs(sum) / static_cast<double>(count);
  };
  double best = 0.0;
  for (double w = 0.03; w < 4.0; w += 0.01)
    if (const double a = amplitude(w, 4); a > best) best = a, out.freq_rad_per_s = w;
  const double w0 = out.freq_rad_per_s;
  best = 0.0;
  for (double w = w0 - 0.01; w <= w0 + 0.01; w += 0.0005)
    if (const double a = amplitude(w, 1); a > best) best = a, out.freq_rad_per_s = w;
  out.amplitude_ft = best;
  return out;
}

}  // namespace

TEST(StabilityMap, SameBitsWhateverTheThreadCount) {
  const std::vector<Config> configs = speed_variants({60.0, 80.67, 110.0});
  const std::vector<engine::Driver> drivers = some_drivers(120);
  const StudyPairs pairs = study_pairs(Config{}, configs, drivers);
  BoundaryOptions bo;
  bo.parameter = resolve_param("vehicle.gain_scale");
  bo.low = 1e-4;
  bo.high = 1e-2;
  bo.bootstrap = 50;
  StabilityMap one, two;
  Boundary b_one, b_two;
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    one = analyse(pairs.vehicles, pairs.drivers);
    b_one = stability_boundary(configs, pairs.drivers, bo);
  }
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
    two = analyse(pairs.vehicles, pairs.drivers);
    b_two = stability_boundary(configs, pairs.drivers, bo);
  }
  ASSERT_EQ(one.pairs.size(), 360u);
  std::size_t cycling = 0;
  for (std::size_t i = 0; i < one.pairs.size(); ++i) {
    EXPECT_TRUE(same_stability_bits(one.pairs[i], two.pairs[i])) << i;
    cycling += one.pairs[i].stable_cycles > 0;
  }
  EXPECT_GT(cycling, 10u);  // the map holds limit cycles, not only NaN
  EXPECT_EQ(std::memcmp(b_one.critical.data(), b_two.critical.data(),
                        b_one.critical.size() * sizeof(double)),
            0);
  EXPECT_EQ(std::memcmp(b_one.ci_low.data(), b_two.ci_low.data(), b_one.ci_low.size() * 8), 0);
  EXPECT_EQ(std::memcmp(b_one.ci_high.data(), b_two.ci_high.data(), b_one.ci_high.size() * 8), 0);
}

// The critical speed against a dense scan of the eigenvalues (step 0.05 ft/s), and against
// the gain margin: on the carson vehicle L is proportional to the speed, so the loop turns
// unstable at speed x 10^(GM/20).
TEST(StabilityBoundary, CriticalSpeedMatchesDenseScanAndGainMargin) {
  const std::vector<Config> configs = speed_variants({80.67});
  std::vector<engine::Driver> drivers = some_drivers(12);
  BoundaryOptions bo;
  bo.parameter = resolve_param("vehicle.speed_ft_per_s");
  bo.low = 10;
  bo.high = 1000;
  bo.bootstrap = 20;
  const Boundary b = stability_boundary(configs, {drivers}, bo);
  const engine::Vehicle base = make_vehicle(configs[0].vehicle);
  const engine::LoopResponse r(base);
  int finite = 0;
  for (std::size_t n = 0; n < drivers.size(); ++n) {
    const double crit = b.critical[n];
    const engine::LinearStability ls = engine::linear_stability(base, drivers[n]);
    const engine::Margins m =
        engine::loop_margins(r, drivers[n].k_y, drivers[n].k_psi, drivers[n].tau, ls.max_real < 0);
    if (!std::isfinite(crit)) continue;
    ++finite;
    EXPECT_NEAR(crit, 80.67 * std::pow(10.0, m.gain_margin_db / 20), 1e-4 * crit) << n;
    // Dense scan around it: stable just below, unstable just above.
    Config c = configs[0];
    double first_unstable = NAN;
    for (double u = crit - 5.0; u < crit + 5.0; u += 0.05) {
      c.vehicle.speed_ft_per_s = u;
      if (engine::linear_stability(make_vehicle(c.vehicle), drivers[n]).max_real >= 0) {
        first_unstable = u;
        break;
      }
    }
    EXPECT_NEAR(first_unstable, crit, 0.05 + 1e-6 * crit) << n;
  }
  EXPECT_GT(finite, 8);
  // Population values are order statistics of the critical values, consistent with the
  // fraction unstable on the grid.
  std::vector<double> sorted(b.critical.begin(), b.critical.end());
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(b.value[2], sorted[5]);  // 50 % of 12: the 6th smallest
  EXPECT_EQ(b.value[0], sorted[0]);  // 1 %: the smallest
  EXPECT_LE(b.ci_low[2], b.value[2]);
  EXPECT_GE(b.ci_high[2], b.value[2]);
  for (std::size_t k = 0; k < b.grid.size(); ++k) {
    const double f = static_cast<double>(std::count_if(sorted.begin(), sorted.end(),
                                                       [&](double x) { return x <= b.grid[k]; })) /
                     12.0;
    EXPECT_EQ(b.unstable_fraction[k], f);
  }
}

// Over ranges of many decades the critical gain is found to a tolerance relative to the value.
// Independent truth: eq. 27's loop is linear in gain_scale, so the critical gain_scale is the
// configured one times the gain margin; and the loop's eigenvalues 0.1 % either side.
TEST(StabilityBoundary, CriticalGainOverManyDecadesMatchesGainMarginAndEigenvalues) {
  const std::vector<Config> configs = speed_variants({80.67});
  const std::vector<engine::Driver> drivers = some_drivers(8);
  const engine::Vehicle base = make_vehicle(configs[0].vehicle);
  const engine::LoopResponse r(base);
  const double g0 = configs[0].vehicle.carson.gain_scale;
  for (const double high : {1e3, 1e300}) {
    BoundaryOptions bo;
    bo.parameter = resolve_param("vehicle.gain_scale");
    bo.low = 1e-6;
    bo.high = high;
    bo.bootstrap = 5;
    const Boundary b = stability_boundary(configs, {drivers}, bo);
    for (std::size_t n = 0; n < drivers.size(); ++n) {
      const double crit = b.critical[n];
      const engine::LinearStability ls = engine::linear_stability(base, drivers[n]);
      ASSERT_LT(ls.max_real, 0.0) << n;
      const engine::Margins m =
          engine::loop_margins(r, drivers[n].k_y, drivers[n].k_psi, drivers[n].tau, true);
      EXPECT_NEAR(crit, g0 * std::pow(10.0, m.gain_margin_db / 20), 1e-5 * crit)
          << n << " over 1e-6.." << high;
      Config c = configs[0];
      c.vehicle.carson.gain_scale = crit * 0.999;
      EXPECT_LT(engine::linear_stability(make_vehicle(c.vehicle), drivers[n]).max_real, 0.0) << n;
      c.vehicle.carson.gain_scale = crit * 1.001;
      EXPECT_GT(engine::linear_stability(make_vehicle(c.vehicle), drivers[n]).max_real, 0.0) << n;
    }
  }
}

TEST(StabilityBoundary, RefusesAKeyThatIsNotAVehicleKeyOrABadRange) {
  const std::vector<Config> configs = speed_variants({80.67});
  BoundaryOptions bo;
  bo.parameter = resolve_param("simulation.dt_s");
  bo.low = 1;
  bo.high = 2;
  EXPECT_THROW(stability_boundary(configs, {some_drivers(3)}, bo), std::invalid_argument);
  bo.parameter = resolve_param("vehicle.mass_kg");  // a bicycle key on the carson vehicle
  EXPECT_THROW(stability_boundary(configs, {some_drivers(3)}, bo), std::invalid_argument);
  bo.parameter = resolve_param("vehicle.speed_ft_per_s");
  bo.low = 3;
  EXPECT_THROW(stability_boundary(configs, {some_drivers(3)}, bo), std::invalid_argument);
  bo.low = -10;  // a speed <= 0 is refused by the vehicle, named
  try {
    stability_boundary(configs, {some_drivers(3)}, bo);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle.speed_ft_per_s"), std::string::npos);
  }
}

TEST(StabilityBoundary, PopulationIntervalsCoverModelUncertaintyAndAreThreadIndependent) {
  // One variant (the thesis vehicle), 300 fitted drivers, the critical speed, 16 populations.
  Config cfg;
  cfg.seed = 3;
  cfg.population.n = 300;
  const std::vector<Config> configs = {cfg};
  const std::vector<engine::Driver> drivers = study::make_drivers(cfg);
  BoundaryOptions bo;
  bo.parameter = resolve_param("vehicle.speed_ft_per_s");
  bo.low = 20;
  bo.high = 400;
  bo.bootstrap = 100;
  bo.seed = cfg.seed;
  const StudyPairs pairs = study_pairs(cfg, configs, drivers);
  constexpr std::size_t P = 16;
  auto with_populations = [&](int threads) {
    const tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
    Boundary b = stability_boundary(configs, pairs.drivers, bo);
    add_population_uncertainty(b, cfg, configs, P);
    return b;
  };
  const Boundary b1 = with_populations(1), b = with_populations(2);
  ASSERT_EQ(b.populations, P);
  ASSERT_EQ(b.population_value.size(), P * 3);
  EXPECT_EQ(std::memcmp(b1.population_value.data(), b.population_value.data(),
                        b.population_value.size() * sizeof(double)),
            0);
  EXPECT_EQ(b1.population_ci_low, b.population_ci_low);
  EXPECT_EQ(b1.population_ci_high, b.population_ci_high);
  // Population p's values are its own drivers' order statistics: recomputed here from
  // `drivepop sample --populations`'s drivers (population::sample_population) by the
  // drivers-only boundary.
  population::FitOptions fo;
  fo.seed = cfg.seed;
  fo.bootstrap_resamples = 0;
  population::SampleOptions so;
  so.n = 300;
  so.seed = cfg.seed;
  so.populations = P;
  const auto all = population::sample_population(
      population::fit_population(population::carson1975_subjects(), fo), so);
  for (std::size_t p : {std::size_t{0}, P - 1}) {
    const std::vector<engine::Driver> mine(all.drivers.begin() + static_cast<long>(p * 300),
                                           all.drivers.begin() + static_cast<long>((p + 1) * 300));
    const Boundary alone = stability_boundary(configs, {mine}, bo);
    for (std::size_t f = 0; f < 3; ++f)
      EXPECT_EQ(b.population_value[p * 3 + f], alone.value[f]) << "population " << p;
  }
  for (std::size_t f = 0; f < 3; ++f) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t p = 0; p < P; ++p) {
      lo = std::min(lo, b.population_value[p * 3 + f]);
      hi = std::max(hi, b.population_value[p * 3 + f]);
    }
    SCOPED_TRACE("fraction " + std::to_string(kBoundaryFractions[f]));
    ASSERT_TRUE(std::isfinite(b.value[f]));
    EXPECT_LT(lo, hi);  // the refits differ
    EXPECT_GE(b.population_ci_low[f], lo);
    EXPECT_LE(b.population_ci_high[f], hi);
    // Ten subjects leave the model far less certain than 300 drivers leave the quantile: the
    // interval over both sources is wider than the drivers-only one and holds the point value.
    EXPECT_GT(b.population_ci_high[f] - b.population_ci_low[f], b.ci_high[f] - b.ci_low[f]);
    EXPECT_LE(b.population_ci_low[f], b.value[f]);
    EXPECT_GE(b.population_ci_high[f], b.value[f]);
  }
  // A file population (no model to refit) and a single population are refused by name.
  Config file_cfg = cfg;
  file_cfg.population.source = PopulationSource::kFile;
  Boundary c = stability_boundary(configs, pairs.drivers, bo);
  EXPECT_THROW(add_population_uncertainty(c, file_cfg, configs, 4), std::invalid_argument);
  EXPECT_THROW(add_population_uncertainty(c, cfg, configs, 1), std::invalid_argument);
}

TEST(StabilityWrite, LabelledStabilityGroup) {
  const std::vector<Config> configs = speed_variants({60.0, 80.67});
  const StudyPairs pairs = study_pairs(Config{}, configs, some_drivers(7));
  const StabilityMap map = analyse(pairs.vehicles, pairs.drivers);
  BoundaryOptions bo;
  bo.parameter = resolve_param("vehicle.speed_ft_per_s");
  bo.low = 10;
  bo.high = 500;
  bo.bootstrap = 10;
  const Boundary b = stability_boundary(configs, pairs.drivers, bo);
  const std::string path =
      (std::filesystem::temp_directory_path() / "drivepop_stability_write.h5").string();
  {
    h5::File f = h5::File::create(path);
    h5::Group root = f.root();
    write(root, map, &b);
  }
  const h5::File f = h5::File::open(path);
  const h5::Group st = f.root().open_group("stability");
  for (const char* name : {"lin_max_real", "gain_margin_db", "phase_margin_deg", "delay_margin_s",
                           "limit_cycle_amplitude_ft", "limit_cycle_freq_rad_per_s",
                           "limit_cycle_refined_amplitude_ft", "limit_cycle_refined_freq_rad_per_s",
                           "limit_cycle_refined_status"}) {
    const h5::Dataset ds = st.open_dataset(name);
    EXPECT_EQ(ds.dims(), (std::vector<hsize_t>{2, 7})) << name;
    EXPECT_TRUE(ds.has_attribute("description")) << name;
    EXPECT_EQ(ds.dimension_names(), (std::vector<std::string>{"variant", "driver"})) << name;
  }
  EXPECT_EQ(st.open_dataset("delay_margin_s").units(), "s");
  const h5::Array<double> pm = st.read<double>("phase_margin_deg");
  EXPECT_EQ(pm.data[7 + 3], map.at(1, 3).margins.phase_margin_deg);
  // The refinement status per pair, and its amplitude only where refined.
  const h5::Array<std::uint8_t> status = st.read<std::uint8_t>("limit_cycle_refined_status");
  const h5::Array<double> refined = st.read<double>("limit_cycle_refined_amplitude_ft");
  for (std::size_t i = 0; i < map.pairs.size(); ++i) {
    EXPECT_EQ(status.data[i], static_cast<std::uint8_t>(map.pairs[i].refined_status)) << i;
    EXPECT_EQ(std::isnan(refined.data[i]), status.data[i] != 1) << i;
    EXPECT_EQ(status.data[i] == 0, map.pairs[i].stable_cycles == 0) << i;
  }
  const h5::Group bg = st.open_group("boundary");
  EXPECT_EQ(bg.string_attribute("parameter"), "vehicle.speed_ft_per_s");
  EXPECT_EQ(bg.open_dataset("value").dims(), (std::vector<hsize_t>{2, 3}));
  EXPECT_EQ(bg.open_dataset("value").units(), "ft/s");
  EXPECT_EQ(bg.open_dataset("unstable_fraction").dimension_names(),
            (std::vector<std::string>{"variant", "grid"}));
  std::filesystem::remove(path);
}

// The limit cycles of a population, not only Table 4's: 30 random (variant, driver) pairs of
// the default study (200 drivers, 25 variants) with a predicted stable cycle, each simulated
// noise-free on its variant's vehicle from y(0) = 1.5 A (or midway to the unstable cycle
// above, when there is one nearer). Where the multi-harmonic balance refined the cycle, the
// simulated dominant frequency and amplitude are within 20 % of the refined prediction; the
// first-harmonic errors of the same pairs are printed beside (docs/science/stability.md §3,
// "On a population").
TEST(StabilityMap, RefinedLimitCyclesOfAPopulationMatchNoiseFreeSimulation) {
  Config cfg = study::default_config();
  cfg.population.n = 200;
  std::vector<Config> configs;
  for (const auto& v : study::expand_variants(cfg)) configs.push_back(study::apply(cfg, v));
  const StudyPairs pairs = study_pairs(cfg, configs, study::make_drivers(cfg, ""));
  std::vector<engine::LoopResponse> responses;
  for (const auto& v : pairs.vehicles) responses.emplace_back(v);
  std::mt19937_64 rng(20261215);
  std::uniform_int_distribution<std::size_t> pick_v(0, configs.size() - 1),
      pick_n(0, cfg.population.n - 1);
  int sampled = 0, refined = 0, within = 0;
  std::vector<double> err_first_a, err_first_w, err_ref_a, err_ref_w;
  for (int tries = 0; sampled < 30 && tries < 2000; ++tries) {
    const std::size_t v = pick_v(rng), n = pick_n(rng);
    const engine::Driver& d = pairs.drivers[v][n];
    const PairStability p = analyse_pair(responses[v], d);
    if (p.stable_cycles == 0) continue;
    ++sampled;
    double y_init = 1.5 * p.limit_cycle_amplitude_ft;
    if (p.unstable_cycle_amplitude_ft > p.limit_cycle_amplitude_ft)
      y_init = std::min(y_init, 0.5 * (p.limit_cycle_amplitude_ft + p.unstable_cycle_amplitude_ft));
    const SimulatedCycle sim = simulate_cycle(pairs.vehicles[v], d, y_init);
    const bool is_refined = p.refined_status == engine::RefineStatus::kRefined;
    std::printf(
        "variant %2zu driver %3zu (%.3f %.3f %.3f %.3f): first harmonic A %.3f w %.3f; "
        "refined (status %d) A %.3f w %.3f; simulated A %.3f w %.3f%s\n",
        v, n, d.k_y, d.k_psi, d.y0, d.psi0, p.limit_cycle_amplitude_ft,
        p.limit_cycle_freq_rad_per_s, static_cast<int>(p.refined_status), p.refined_amplitude_ft,
        p.refined_freq_rad_per_s, sim.amplitude_ft, sim.freq_rad_per_s,
        sim.diverged ? " DIVERGED" : "");
    if (!is_refined) continue;  // (some of those, creep cycles at y0, diverge: reported)
    EXPECT_FALSE(sim.diverged) << "a refined stable cycle diverged: variant " << v << " driver "
                               << n;
    if (sim.diverged) continue;
    ++refined;
    err_first_a.push_back(sim.amplitude_ft / p.limit_cycle_amplitude_ft - 1);
    err_first_w.push_back(sim.freq_rad_per_s / p.limit_cycle_freq_rad_per_s - 1);
    err_ref_a.push_back(sim.amplitude_ft / p.refined_amplitude_ft - 1);
    err_ref_w.push_back(sim.freq_rad_per_s / p.refined_freq_rad_per_s - 1);
    within += std::abs(err_ref_a.back()) <= 0.2 && std::abs(err_ref_w.back()) <= 0.2;
  }
  ASSERT_EQ(sampled, 30);
  const auto worst = [](std::vector<double> x) {
    double m = 0;
    for (double e : x) m = std::max(m, std::abs(e));
    return m;
  };
  const auto median_abs = [](std::vector<double> x) {
    for (double& e : x) e = std::abs(e);
    std::nth_element(x.begin(), x.begin() + static_cast<long>(x.size() / 2), x.end());
    return x.empty() ? 0.0 : x[x.size() / 2];
  };
  std::printf(
      "refined %d of %d sampled stable cycles, %d within 20 %%; |error| median / max: "
      "first harmonic A %.3f / %.3f, w %.3f / %.3f; refined A %.3f / %.3f, w %.3f / "
      "%.3f\n",
      refined, sampled, within, median_abs(err_first_a), worst(err_first_a),
      median_abs(err_first_w), worst(err_first_w), median_abs(err_ref_a), worst(err_ref_a),
      median_abs(err_ref_w), worst(err_ref_w));
  // Measured (docs/science/stability.md, default gain_scale 7.26e-4): 20 of 30 refined, 17 of them
  // within 20 % in both; the three misses are on variants 16, 24 and 13. (At the former default
  // 9e-4: 18 refined, 16 within, two misses 23 and 30 % low in frequency at 0.5 u, 2.5 g.)
  EXPECT_GE(refined, 15);  // the refinement is used, not only attempted
  EXPECT_GE(within, refined * 8 / 10);
  EXPECT_LT(median_abs(err_ref_w), 0.5 * median_abs(err_first_w));  // it does improve on w
  EXPECT_LT(median_abs(err_ref_a), 0.10);
}
