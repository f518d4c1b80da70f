#include "drivepop/analysis/sweep/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/population/model.hpp"
#include "drivepop/population/sampler.hpp"
#include "drivepop/population/tables.hpp"

namespace drivepop::analysis {
namespace {

constexpr double kTargetBlockSteps = 4e6;  // steps per block when block_drivers = 0
constexpr double kFlushEvery_s = 1.0;      // at most one H5Fflush a second

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string short_name(const std::string& key) {
  return key.rfind("vehicle.", 0) == 0 ? key.substr(8) : key;
}

bool starts_with(const std::string& s, std::string_view p) {
  return s.rfind(p, 0) == 0;
}

// Which gust kind an axis of the gust section acts in ("" for any).
std::string_view gust_kind_of(const std::string& key) {
  if (key == "gust.ms_deg2" || key == "gust.corner_rad_per_s") return "noise";
  if (starts_with(key, "gust.step_")) return "step";
  if (starts_with(key, "gust.sine_")) return "sine";
  return "";
}

struct Block {
  std::size_t variant = 0, driver_begin = 0, driver_end = 0;
  std::vector<engine::RunMeasures> runs;  // drivers x replicates
  std::vector<LinearStabilityRow> linear;
  std::vector<double> gain_factor;
  std::vector<std::uint8_t> adapted;
};

}  // namespace

void validate_sweep(const Config& base) {
  validate(base);  // includes sweep.combine and the zipped axes' lengths
  (void)parse_adaptation(base.population.adaptation);
  const std::vector<std::string> vkeys = vehicle_keys(base.vehicle.model);
  const std::vector<std::string> all = numeric_keys();
  std::set<std::string> seen;
  for (const auto& a : base.sweep_axes) {
    const std::string where = "sweep.axis '" + a.parameter + "' violates: ";
    if (std::find(all.begin(), all.end(), a.parameter) == all.end())
      throw std::invalid_argument(where + "not a numeric configuration key");
    if (!seen.insert(a.parameter).second)
      throw std::invalid_argument(where + "the key is swept by two axes");
    if (a.values.empty()) throw std::invalid_argument(where + "no values");
    for (double v : a.values)
      if (!std::isfinite(v))
        throw std::invalid_argument(where + "value " + num(v) + " is not finite");
    if (starts_with(a.parameter, "vehicle.") &&
        std::find(vkeys.begin(), vkeys.end(), a.parameter) == vkeys.end()) {
      std::string keys;
      for (const auto& k : vkeys) keys += (keys.empty() ? "" : ", ") + k;
      throw std::invalid_argument(where + "not a parameter of vehicle.model = \"" +
                                  std::string(to_string(base.vehicle.model)) +
                                  "\" (its keys: " + keys + ")");
    }
    const std::string_view kind = gust_kind_of(a.parameter);
    if (!kind.empty() && kind != engine::to_string(base.environment.gust.kind))
      throw std::invalid_argument(where + "acts only with gust.kind = \"" + std::string(kind) +
                                  "\" (the configuration has \"" +
                                  engine::to_string(base.environment.gust.kind) + "\")");
  }
}

std::vector<SweepVariant> expand_variants(const Config& base) {
  validate_sweep(base);
  const auto& axes = base.sweep_axes;
  std::size_t count = 1;
  if (axes.empty())
    count = 1;
  else if (base.sweep_combine == "zip")
    count = axes.front().values.size();
  else
    for (const auto& a : axes) count *= a.values.size();
  std::vector<SweepVariant> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    SweepVariant v;
    v.config = base;
    std::size_t rest = i;
    v.values.resize(axes.size());
    for (std::size_t k = axes.size(); k-- > 0;) {  // last axis fastest
      const auto& vals = axes[k].values;
      if (base.sweep_combine == "zip") {
        v.values[k] = vals[i];
      } else {
        v.values[k] = vals[rest % vals.size()];
        rest /= vals.size();
      }
    }
    std::string desc;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      set_numeric(v.config, axes[k].parameter, v.values[k]);
      v.label += (k ? " " : "") + short_name(axes[k].parameter) + "=" + num(v.values[k]);
      desc += (k ? ", " : "") + axes[k].parameter + " = " + num(v.values[k]);
    }
    if (axes.empty()) v.label = "base";
    try {
      validate(v.config);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("sweep variant " + std::to_string(i) + " (" + desc +
                                  "): " + e.what());
    }
    out.push_back(std::move(v));
  }
  return out;
}

Variants variants_table(const Config& base, const std::vector<SweepVariant>& variants) {
  Variants t;
  for (std::size_t k = 0; k < base.sweep_axes.size(); ++k) {
    VariantParameter p{base.sweep_axes[k].parameter,
                       {},
                       std::string(numeric_key_units(base.sweep_axes[k].parameter))};
    for (const auto& v : variants) p.values.push_back(v.values[k]);
    t.parameters.push_back(std::move(p));
  }
  for (const auto& v : variants) t.labels.push_back(v.label);
  return t;
}

std::vector<engine::Driver> study_drivers(const Config& cfg, const std::string& base_dir) {
  if (cfg.population.source == "file") {
    std::filesystem::path p(cfg.population.file);
    if (p.is_relative() && !base_dir.empty()) p = std::filesystem::path(base_dir) / p;
    return population::read_driver_csv(p.string());
  }
  if (cfg.population.source != "fit")
    throw std::invalid_argument("population.source = \"" + cfg.population.source +
                                "\" violates one of \"fit\" \"file\"");
  population::FitOptions fo;
  fo.seed = cfg.seed;
  fo.bootstrap_resamples = 0;
  const population::PopulationModel model =
      population::fit_population(population::carson1975_subjects(), fo);
  population::SampleOptions so;
  so.n = static_cast<std::size_t>(cfg.population.n);
  so.seed = cfg.seed;
  so.method = population::sample_method_from_name(cfg.population.method);
  return population::sample_drivers(model, so);
}

Config default_study_config() {
  Config c;
  c.seed = 1;
  c.population.source = "fit";
  c.population.n = 1000;
  c.population.method = "mc";
  c.population.adaptation = "fixed";
  const double u = c.vehicle.speed_ft_per_s, g = c.vehicle.carson.gain_scale;
  SweepAxis speed{"vehicle.speed_ft_per_s", {}}, gain{"vehicle.gain_scale", {}};
  for (double f : {0.5, 0.75, 1.0, 1.25, 1.5}) speed.values.push_back(f * u);
  for (double f : {0.5, 1.0, 1.5, 2.0, 2.5}) gain.values.push_back(f * g);
  c.sweep_axes = {speed, gain};
  c.sweep_combine = "factorial";
  return c;
}

SweepReport run_sweep(const Config& cfg, const std::vector<engine::Driver>& drivers,
                      const std::string& path, const SweepOptions& opt) {
  SweepReport rep;
  rep.variant_list = expand_variants(cfg);
  const AdaptationRule rule = parse_adaptation(cfg.population.adaptation);
  if (drivers.empty()) throw std::invalid_argument("sweep: no drivers");
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    try {
      engine::validate(drivers[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("sweep: driver " + std::to_string(i) + ": " + e.what());
    }
  }
  const std::size_t V = rep.variant_list.size(), N = drivers.size();
  const std::size_t R = static_cast<std::size_t>(cfg.replicates);
  rep.variants = V, rep.drivers = N, rep.replicates = R, rep.runs_total = V * N * R;

  // Per variant: the vehicle; per driver: the characteristic the rule keeps (reference vehicle).
  const engine::Vehicle reference = make_vehicle(cfg.vehicle);
  std::vector<engine::Vehicle> vehicles;
  std::int64_t max_steps = 1;
  for (const auto& v : rep.variant_list) {
    vehicles.push_back(make_vehicle(v.config.vehicle));
    const std::int64_t s = engine::steps_per_run(v.config.simulation);
    max_steps = std::max(max_steps, s);
  }
  std::vector<double> characteristic(N, std::numeric_limits<double>::quiet_NaN());
  if (rule != AdaptationRule::kFixed)
    tbb::parallel_for(std::size_t{0}, N, [&](std::size_t i) {
      characteristic[i] = adaptation_characteristic(rule, reference, drivers[i]);
    });

  std::size_t B = opt.block_drivers;
  if (B == 0)
    B = static_cast<std::size_t>(
        std::ceil(kTargetBlockSteps / (static_cast<double>(max_steps) * static_cast<double>(R))));
  B = std::clamp<std::size_t>(B, 1, N);
  const std::size_t ranges = (N + B - 1) / B;
  rep.block_drivers = B;
  rep.blocks = ranges * V;

  ResultsWriter w(path, ResultsHeader{cfg.seed, to_toml(cfg), opt.command},
                  ResultsWriter::Mode::in_place);
  h5::Group root = w.file().root();
  root.set_attribute("adaptation", to_string(rule));
  root.set_attribute("sweep_combine", cfg.sweep_combine);
  w.write_drivers(drivers);
  w.write_variants(variants_table(cfg, rep.variant_list));
  {
    h5::Group vg = root.open_group("variants");
    vg.set_attribute("adaptation", to_string(rule));
    vg.set_attribute("combine", cfg.sweep_combine);
    std::string axes;
    for (const auto& a : cfg.sweep_axes) axes += (axes.empty() ? "" : ",") + a.parameter;
    vg.set_attribute("axes", axes);
    vg.set_attribute("description",
                     "one dataset per sweep axis (the configuration key), value per variant; "
                     "variant v is the RunKey variant index of its runs");
  }
  w.create_runs(V, N, R);
  std::optional<h5::Dataset> factor_set, adapted_set;
  if (rule != AdaptationRule::kFixed) {
    h5::Group ag = root.create_group("adaptation");
    ag.set_attribute("rule", to_string(rule));
    ag.set_attribute("description",
                     "k_y and k_psi of driver n on variant v are the sampled gains times "
                     "gain_factor[v, n], chosen to keep reference_characteristic[n] of the "
                     "reference (un-swept) vehicle; adapted = 0: the rule could not be met and "
                     "the sampled gains were used (docs/sweeps.md)");
    ag.write("reference_characteristic", std::span<const double>(characteristic), {}, "rad/s")
        .set_attribute("description", rule == AdaptationRule::kCrossover
                                          ? "gain crossover frequency of the driver's loop"
                                          : "natural frequency of the least damped mode");
    factor_set = ag.create_dataset<double>("gain_factor", {V, N}, "1");
    adapted_set = ag.create_dataset<std::uint8_t>("adapted", {V, N}, {}, std::uint8_t{0});
  }
  w.flush();

  std::vector<engine::RunMeasures> all_runs(V * N * R);
  std::vector<LinearStabilityRow> all_linear(V * N);
  std::vector<std::uint8_t> all_adapted(V * N, 1);
  const engine::Kernel& kernel = opt.kernel ? *opt.kernel : engine::default_kernel();

  std::size_t next = 0, done = 0;
  auto last_flush = std::chrono::steady_clock::now();
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t tokens =
      2 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));

  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::shared_ptr<Block>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& fc) -> std::shared_ptr<Block> {
            if (next >= rep.blocks || (opt.cancelled && opt.cancelled())) {
              fc.stop();
              return nullptr;
            }
            auto b = std::make_shared<Block>();
            const std::size_t range = next / V;
            b->variant = next % V;
            b->driver_begin = range * B;
            b->driver_end = std::min(N, b->driver_begin + B);
            ++next;
            return b;
          }) &
          tbb::make_filter<
              std::shared_ptr<Block>,
              std::shared_ptr<Block>>(tbb::filter_mode::parallel,
                                      [&](std::shared_ptr<Block> b) {
                                        const std::size_t v = b->variant,
                                                          nd = b->driver_end - b->driver_begin;
                                        const Config& vc = rep.variant_list[v].config;
                                        b->runs.resize(nd * R);
                                        b->linear.resize(nd);
                                        b->gain_factor.resize(nd);
                                        b->adapted.resize(nd);
                                        std::vector<engine::Driver> run_drivers(nd * R);
                                        std::vector<engine::RunKey> keys(nd * R);
                                        tbb::parallel_for(std::size_t{0}, nd, [&](std::size_t j) {
                                          const std::size_t n = b->driver_begin + j;
                                          const Adapted a =
                                              adapt_driver(rule, reference, vehicles[v], drivers[n],
                                                           characteristic[n]);
                                          const engine::LinearStability s =
                                              engine::linear_stability(vehicles[v], a.driver);
                                          b->linear[j] = {s.max_real, s.damping, s.freq_rad_per_s};
                                          b->gain_factor[j] = a.gain_factor;
                                          b->adapted[j] = a.adapted ? 1 : 0;
                                          for (std::size_t r = 0; r < R; ++r) {
                                            run_drivers[j * R + r] = a.driver;
                                            keys[j * R + r] = {cfg.seed, v, n, r};
                                          }
                                        });
                                        kernel.run({vehicles[v], vc.environment, vc.simulation,
                                                    run_drivers, keys},
                                                   b->runs);
                                        return b;
                                      }) &
          tbb::make_filter<std::shared_ptr<Block>, void>(
              tbb::filter_mode::serial_in_order, [&](std::shared_ptr<Block> b) {
                const std::size_t v = b->variant, nd = b->driver_end - b->driver_begin;
                w.write_runs(RunBlock{v, b->driver_begin, b->driver_end, 0, R}, b->runs, b->linear);
                if (factor_set) {
                  const std::vector<hsize_t> off = {v, b->driver_begin}, cnt = {1, nd};
                  factor_set->write_slab(std::span<const double>(b->gain_factor), off, cnt);
                  adapted_set->write_slab(std::span<const std::uint8_t>(b->adapted), off, cnt);
                }
                std::copy(
                    b->runs.begin(), b->runs.end(),
                    all_runs.begin() + static_cast<std::ptrdiff_t>((v * N + b->driver_begin) * R));
                std::copy(
                    b->linear.begin(), b->linear.end(),
                    all_linear.begin() + static_cast<std::ptrdiff_t>(v * N + b->driver_begin));
                std::copy(
                    b->adapted.begin(), b->adapted.end(),
                    all_adapted.begin() + static_cast<std::ptrdiff_t>(v * N + b->driver_begin));
                // Steps actually taken: a diverged run stops at its divergence time.
                const engine::SimulationOptions& so = rep.variant_list[v].config.simulation;
                const auto full = static_cast<std::uint64_t>(engine::steps_per_run(so));
                for (const auto& m : b->runs)
                  rep.steps += m.diverged && std::isfinite(m.diverged_at_s)
                                   ? std::min(full, static_cast<std::uint64_t>(
                                                        std::ceil(m.diverged_at_s / so.dt_s)))
                                   : full;
                done += nd * R;
                const auto now = std::chrono::steady_clock::now();
                if (std::chrono::duration<double>(now - last_flush).count() >= kFlushEvery_s) {
                  w.flush();
                  last_flush = now;
                }
                if (opt.progress) opt.progress(done, rep.runs_total);
              }));

  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rep.runs_done = done;
  for (std::uint8_t a : all_adapted) rep.unadapted += a == 0;
  if (done < rep.runs_total) {  // cancelled: leave a valid file with complete = 0
    w.flush();
    return rep;
  }

  std::vector<std::int64_t> runs_n, stable_n, diverged_n, sdlp_n, lane_n, unadapted_n;
  for (std::size_t v = 0; v < V; ++v) {
    VariantCells cells;
    cells.runs = std::span<const engine::RunMeasures>(all_runs).subspan(v * N * R, N * R);
    cells.linear = std::span<const LinearStabilityRow>(all_linear).subspan(v * N, N);
    cells.censored_sdlp_ft = rep.variant_list[v].config.simulation.divergence_bound_ft;
    const VariantSummary s = summarize_variant(cells);
    rep.summaries.push_back(s);
    runs_n.push_back(static_cast<std::int64_t>(s.runs));
    stable_n.push_back(static_cast<std::int64_t>(s.stable));
    diverged_n.push_back(static_cast<std::int64_t>(s.diverged));
    sdlp_n.push_back(static_cast<std::int64_t>(s.sdlp_runs));
    lane_n.push_back(static_cast<std::int64_t>(s.lane_exceed));
    unadapted_n.push_back(static_cast<std::int64_t>(
        std::count(all_adapted.begin() + static_cast<std::ptrdiff_t>(v * N),
                   all_adapted.begin() + static_cast<std::ptrdiff_t>((v + 1) * N), 0)));
  }
  w.write_summary(to_summary(rep.summaries));
  {
    h5::Group sg = root.open_group("summary");
    sg.set_attribute("ci_level", kConfidenceLevel);
    sg.set_attribute("ci_method",
                     "fractions: Wilson score interval; sdlp_p50/p95: distribution-free "
                     "order-statistic interval (binomial ranks); see docs/sweeps.md");
    sg.set_attribute("sdlp_censoring",
                     "a variant with sdlp_runs = 0 (every run diverged) has sdlp_p50, sdlp_p95 "
                     "and their bounds set to simulation.divergence_bound_ft");
    sg.write("runs", std::span<const std::int64_t>(runs_n))
        .set_attribute("description", "runs of the variant (drivers x replicates)");
    sg.write("stable_count", std::span<const std::int64_t>(stable_n))
        .set_attribute("description", "drivers whose linear loop is stable (lin_max_real < 0)");
    sg.write("diverged_count", std::span<const std::int64_t>(diverged_n))
        .set_attribute("description", "runs that diverged");
    sg.write("sdlp_runs", std::span<const std::int64_t>(sdlp_n))
        .set_attribute("description", "non-diverged runs the SDLP percentiles are over");
    sg.write("lane_exceed_count", std::span<const std::int64_t>(lane_n))
        .set_attribute("description", "runs that left the lane (or diverged)");
    sg.write("unadapted_count", std::span<const std::int64_t>(unadapted_n))
        .set_attribute("description",
                       "drivers the adaptation rule could not adapt (kept as "
                       "sampled); 0 with adaptation = fixed");
  }
  w.finish();
  rep.complete = true;
  return rep;
}

std::string format_stability_map(const SweepReport& rep) {
  std::ostringstream os;
  char buf[256];
  int width = 7;  // the label column fits the longest label
  for (const auto& v : rep.variant_list)
    width = std::max(width, static_cast<int>(std::min<std::size_t>(v.label.size(), 160)));
  std::snprintf(buf, sizeof buf, "%-4s %-*s %-22s %-9s %-9s %-9s %s\n", "#", width, "variant",
                "stable % [95% CI]", "diverged", "SDLP p50", "SDLP p95", "lane exceed");
  os << buf;
  for (std::size_t v = 0; v < rep.summaries.size(); ++v) {
    const VariantSummary& s = rep.summaries[v];
    char stable[64];
    std::snprintf(stable, sizeof stable, "%5.1f [%5.1f, %5.1f]", 100 * s.stable_fraction,
                  100 * s.stable_ci.low, 100 * s.stable_ci.high);
    std::snprintf(buf, sizeof buf, "%-4zu %-*s %-22s %7.1f%%  %6.3f ft %6.3f ft %6.1f%%%s\n", v,
                  width, rep.variant_list[v].label.c_str(), stable, 100 * s.diverged_fraction,
                  s.sdlp_p50, s.sdlp_p95, 100 * s.lane_exceed_prob,
                  s.sdlp_runs == 0 ? "  (all diverged: SDLP censored)" : "");
    os << buf;
  }
  const auto& base = rep.variant_list.empty() ? Config{} : rep.variant_list.front().config;
  if (base.sweep_axes.size() == 2 && base.sweep_combine == "factorial" && !rep.summaries.empty()) {
    const auto& a = base.sweep_axes[0];
    const auto& b = base.sweep_axes[1];
    os << "\nStable fraction (%) of the drivers; rows " << a.parameter << ", columns "
       << b.parameter << "\n";
    std::snprintf(buf, sizeof buf, "%12s", "");
    os << buf;
    for (double x : b.values) {
      std::snprintf(buf, sizeof buf, " %9s", num(x).c_str());
      os << buf;
    }
    os << "\n";
    for (std::size_t i = 0; i < a.values.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%12s", num(a.values[i]).c_str());
      os << buf;
      for (std::size_t j = 0; j < b.values.size(); ++j) {
        std::snprintf(buf, sizeof buf, " %9.1f",
                      100 * rep.summaries[i * b.values.size() + j].stable_fraction);
        os << buf;
      }
      os << "\n";
    }
  }
  return os.str();
}

}  // namespace drivepop::analysis
