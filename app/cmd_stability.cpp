// drivepop stability: margins, describing-function limit cycles and (with --boundary) the
// population's stability boundary of every (variant, driver) pair, without Monte Carlo
// (docs/science/stability.md); /drivers, /variants and /stability to HDF5, written atomically.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/config/key_violation.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/stability/stability.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/support/format.hpp"
#include "stop_signal.hpp"

namespace drivepop::app {

namespace {

struct StabilityCliOptions {
  std::string config_toml;
  std::string out = "drivepop_stability.h5";
  bool force = false;
  int threads = 0;
  std::optional<std::uint64_t> seed;
  std::optional<std::int64_t> n;
  std::string boundary;
  std::vector<double> boundary_range;
  int bootstrap = 200;
  std::size_t populations = 0;
};

// Size pre-flight, before the variants are expanded and the drivers drawn. Per pair: its
// PairStability and its (possibly adapted) driver in memory, about 24 doubles on disk; per
// variant its configuration and vehicle response; the drivers of a population file count as
// one until read.
void check_study_size(const analysis::Config& cfg, const std::string& out) {
  std::size_t n_variants = 0;
  try {
    n_variants = analysis::study::variant_count(cfg);  // refuses beyond 2^64
  } catch (const analysis::KeyViolation& e) {
    throw std::invalid_argument(analysis::located(cfg, e));
  }
  const auto variants = static_cast<double>(n_variants);
  const double drivers = cfg.population.source == analysis::PopulationSource::kFit
                             ? static_cast<double>(cfg.population.n)
                             : 1.0;
  const double pairs = variants * drivers;
  const double per_pair =
      static_cast<double>(sizeof(analysis::stability::PairStability) + sizeof(engine::Driver));
  const double per_variant = static_cast<double>(
      sizeof(analysis::Config) + sizeof(analysis::study::Variant) +
      engine::LoopResponse::kPoints * (sizeof(engine::VehicleResponse) + sizeof(double)));
  check_size("stability: " + std::to_string(n_variants) + " variants x " +
                 std::to_string(static_cast<long long>(drivers)) + " drivers",
             pairs * per_pair + variants * per_variant +
                 drivers * static_cast<double>(sizeof(engine::Driver)),
             pairs * 24.0 * 8.0, out);
}

analysis::stability::BoundaryOptions boundary_options(const StabilityCliOptions& o,
                                                      const analysis::Config& cfg) {
  analysis::stability::BoundaryOptions b;
  b.seed = cfg.seed;
  b.bootstrap = o.bootstrap;
  if (!o.boundary_range.empty()) {
    if (o.boundary_range.size() != 2)
      throw std::invalid_argument("--boundary-range: give two values LOW,HIGH");
    b.parameter = analysis::stability::boundary_parameter(cfg, o.boundary);
    b.low = o.boundary_range[0];
    b.high = o.boundary_range[1];
  } else {
    // Default: a decade either side of the configured value (must be > 0 then).
    try {
      b.parameter = analysis::resolve_param(o.boundary);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--boundary = \"" + o.boundary + "\" violates: " + e.what());
    }
    const double x = b.parameter.get(cfg);
    if (!(x > 0))
      throw std::invalid_argument("--boundary-range: needed, " + o.boundary + " = " +
                                  support::shortest(x) + " is not > 0");
    b.low = x / 10;
    b.high = x * 10;
  }
  return b;
}

void print_summary(const analysis::stability::StabilityMap& map,
                   const std::vector<analysis::study::Variant>& variants,
                   const analysis::stability::Boundary* b) {
  // The label column as wide as the longest label; the shares in percent, as `sweep` prints them.
  int width = static_cast<int>(std::string("variant").size());
  for (const auto& v : variants) width = std::max(width, static_cast<int>(v.label.size()));
  std::printf("%-*s | %8s | %9s | %s\n", width, "variant", "stable %", "cycling %",
              "median GM dB / PM deg");
  for (std::size_t v = 0; v < map.variants; ++v) {
    std::vector<double> gm, pm;
    double stable = 0, cycling = 0;
    for (std::size_t n = 0; n < map.drivers; ++n) {
      const auto& p = map.at(v, n);
      stable += p.linear.max_real < 0;
      cycling += p.stable_cycles > 0;
      gm.push_back(p.margins.gain_margin_db);
      pm.push_back(p.margins.phase_margin_deg);
    }
    const auto median = [](std::vector<double>& x) {
      std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
      return x[x.size() / 2];
    };
    const double N = static_cast<double>(map.drivers);
    std::printf("%-*s | %8.1f | %9.1f | %.2f / %.1f\n", width, variants[v].label.c_str(),
                100.0 * stable / N, 100.0 * cycling / N, median(gm), median(pm));
  }
  if (!b) return;
  std::printf("Stability boundary along %s (%s), 95 %% bootstrap intervals over drivers%s:\n",
              std::string(b->options.parameter.key()).c_str(),
              std::string(b->options.parameter.units()).c_str(),
              b->populations > 0 ? ", then over the refitted populations and their drivers" : "");
  for (std::size_t v = 0; v < b->variants; ++v) {
    std::printf("%-*s", width, variants[v].label.c_str());
    for (std::size_t f = 0; f < analysis::stability::kBoundaryFractions.size(); ++f) {
      const std::size_t i = v * analysis::stability::kBoundaryFractions.size() + f;
      std::printf(" | %g%%: %.4g [%.4g, %.4g]", 100 * analysis::stability::kBoundaryFractions[f],
                  b->value[i], b->ci_low[i], b->ci_high[i]);
      if (b->populations > 0)
        std::printf(" [%.4g, %.4g]", b->population_ci_low[i], b->population_ci_high[i]);
    }
    std::printf("\n");
  }
}

// The option checks of --populations and --boundary against the study, before any work; the
// boundary's options when --boundary is given.
std::optional<analysis::stability::BoundaryOptions> check_options(const StabilityCliOptions& o,
                                                                  const analysis::study::Study& s) {
  if (o.populations > 0 && o.boundary.empty())
    throw std::invalid_argument("--populations needs --boundary KEY");
  if (o.populations == 1)
    throw std::invalid_argument("--populations = 1 violates: >= 2 (an interval needs several)");
  if (o.populations > 0 && s.config.population.source != analysis::PopulationSource::kFit)
    throw std::invalid_argument(
        "--populations needs population.source = \"fit\" (the model is refitted to "
        "resamples of the subjects); the study has \"" +
        std::string(analysis::to_string(s.config.population.source)) + "\"");
  if (o.boundary.empty()) return std::nullopt;
  analysis::stability::BoundaryOptions b = boundary_options(o, s.config);
  for (const auto& c : analysis::study::variant_configs(s))
    analysis::stability::validate_boundary(c, b);
  return b;
}

using Clock = std::chrono::steady_clock;

// What `drivepop stability` computes, with the times of its stages: t[0] before the drivers are
// drawn, t[1] after their adaptation, t[2] after the map, t[3] after the boundary.
struct StabilityRun {
  analysis::stability::StabilityMap map;
  std::optional<analysis::stability::Boundary> boundary;
  Clock::time_point t[4];
};

// The map of the study and, with boundary options, its boundary (and the refitted populations'
// intervals with --populations).
void run_stability(const StabilityCliOptions& o, const analysis::study::Study& s,
                   const std::optional<analysis::stability::BoundaryOptions>& bopt,
                   StabilityRun& run) {
  const std::vector<analysis::Config> configs = analysis::study::variant_configs(s);
  const analysis::stability::StudyPairs pairs = analysis::stability::study_pairs(s);
  run.t[1] = Clock::now();
  run.map = analysis::stability::analyse(pairs.vehicles, pairs.drivers);
  run.t[2] = Clock::now();
  if (bopt) run.boundary = analysis::stability::stability_boundary(configs, pairs.drivers, *bopt);
  if (run.boundary && o.populations > 0)
    analysis::stability::add_population_uncertainty(*run.boundary, s.config, configs,
                                                    o.populations);
  run.t[3] = Clock::now();
}

// /drivers, /variants and /stability, written atomically.
void write_stability(const std::string& out, const analysis::study::Study& s,
                     const StabilityRun& run, const std::string& command) {
  analysis::ResultsWriter w(out, analysis::study::results_header(s.config, s.variants, command),
                            analysis::ResultsWriter::Mode::atomic);
  w.write_drivers(s.drivers);
  w.write_variants(analysis::study::variants_table(s.config, s.variants));
  analysis::h5::Group file_root = w.file().root();
  analysis::stability::write(file_root, run.map, run.boundary ? &*run.boundary : nullptr);
  w.finish();
}

void run_stability_command(const StabilityCliOptions& o, const CLI::App* sub) {
  for (const char* opt : {"--boundary-range", "--bootstrap", "--populations"})
    if (sub->count(opt) > 0 && o.boundary.empty())
      throw std::invalid_argument(std::string(opt) + " needs --boundary KEY");
  const auto gc = thread_limit(o.threads);
  const bool default_study = o.config_toml.empty();
  analysis::Config cfg =
      default_study ? analysis::study::default_config() : analysis::load_config(o.config_toml);
  if (o.seed) cfg.seed = *o.seed, analysis::set_override_origin(cfg, "seed", "--seed");
  if (o.n) cfg.population.n = *o.n, analysis::set_override_origin(cfg, "population.n", "--n");
  // The output path first (an unwritable directory is a bad command line, not a full disk),
  // then the size, both before the variants are expanded; the path again with the population
  // file once it is resolved.
  check_output_path("--out", o.out, {o.config_toml}, o.force);
  remove_part_on_stop("--out", o.out);
  check_study_size(cfg, o.out);
  std::optional<analysis::stability::BoundaryOptions> bopt;
  StabilityRun run;
  analysis::study::ResolveOptions ro;
  ro.time_step = false;  // nothing is simulated
  ro.before_drivers = [&](const analysis::study::Study& s) {
    check_output_path("--out", o.out, {o.config_toml, s.population_file}, o.force);
    for (const auto& w : analysis::config_warnings(s.config))
      std::fprintf(stderr, "%s\n", w.c_str());
    for (const auto& w : unused_section_warnings(s.config, "stability"))
      std::fprintf(stderr, "%s\n", w.c_str());
    bopt = check_options(o, s);
    run.t[0] = Clock::now();
  };
  const std::string base_dir =
      default_study ? "" : std::filesystem::path(o.config_toml).parent_path().string();
  const analysis::study::Study s = analysis::study::resolve_study(std::move(cfg), base_dir, ro);
  run_stability(o, s, bopt, run);
  write_stability(o.out, s, run, command_line(sub));
  print_summary(run.map, s.variants, run.boundary ? &*run.boundary : nullptr);
  const auto secs = [&](int a, int b) {
    return std::chrono::duration<double>(run.t[b] - run.t[a]).count();
  };
  char boundary_time[64] = "";
  if (run.boundary)
    std::snprintf(boundary_time, sizeof boundary_time, ", boundary in %.2f s", secs(2, 3));
  std::printf(
      "%zu variants x %zu drivers = %zu pairs: margins and limit cycles in %.2f s%s "
      "(drivers and adaptation %.2f s); wrote %s\n",
      run.map.variants, run.map.drivers, run.map.pairs.size(), secs(1, 2), boundary_time,
      secs(0, 1), o.out.c_str());
}

}  // namespace

void add_stability(CLI::App& root) {
  auto o = std::make_shared<StabilityCliOptions>();
  auto* sub = root.add_subcommand(
      "stability",
      "Stability of every (variant, driver) pair without Monte Carlo (docs/stability.md):\n"
      "eigenvalues, gain/phase/delay margins, describing-function limit cycles and, with\n"
      "--boundary KEY, the parameter values at which 1 %, 5 %, 50 % of drivers are unstable.\n"
      "Without CONFIG: the built-in default study of `drivepop sweep`.");
  sub->add_option("config", o->config_toml, "Study configuration TOML (docs/configuration.md)")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "Output HDF5 file")->capture_default_str();
  sub->add_flag("--force", o->force, "Replace --out if it exists");
  sub->add_option("--threads", o->threads, "Worker threads (0: all cores)")->check(non_negative());
  sub->add_option("--seed", o->seed, "Master seed (overrides the configuration's seed)")
      ->check(seed_value());
  sub->add_option("--n", o->n, "Drivers to sample (overrides population.n)")->check(positive());
  sub->add_option("--boundary", o->boundary,
                  "Numeric vehicle key to find the stability boundary along, e.g. "
                  "vehicle.speed_ft_per_s");
  sub->add_option("--boundary-range", o->boundary_range,
                  "LOW,HIGH of the boundary search (default: a decade either side of the "
                  "configured value)")
      ->delimiter(',')
      ->expected(2);
  sub->add_option("--bootstrap", o->bootstrap, "Bootstrap resamples over drivers")
      ->check(positive())
      ->capture_default_str();
  sub->add_option("--populations", o->populations,
                  "With --boundary: P >= 2 refits of the population model to bootstrap "
                  "resamples of the subjects, each with its own drivers; adds intervals over "
                  "the model's uncertainty and the drivers (population.source = \"fit\")");
  sub->callback([o, sub] { run_stability_command(*o, sub); });
}

}  // namespace drivepop::app
