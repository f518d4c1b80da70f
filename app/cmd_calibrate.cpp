// drivepop calibrate --joint: the thesis vehicle's gain_scale and the gust's intensity and corner
// fitted on Tables 3 and 5 together (docs/science/calibration.md section 5), under either
// reading of the "low-pass" column, optionally on one table alone, with Phase 2 redone at the
// optimum; prints the comparison (Markdown). --spectrum and --entry fit other gusts (a fit per
// combination of reading, spectrum, entry and table set).
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/thesis/joint.hpp"

namespace drivepop::app {

namespace {

struct CalibrateCliOptions {
  bool joint = false;
  std::vector<std::string> readings = {"steer_lp"};  // the adopted reading
  std::vector<std::string> tables = {"3+5"};
  std::vector<std::string> spectra = {"band_pass"};  // the adopted gust
  std::vector<std::string> entries = {"steering"};
  bool drop_copies = false;
  std::size_t mc_evaluations = 150;
  std::size_t replicates = 8;
  std::uint64_t seed = 1975;
  bool phase2 = false;
  bool quick = false;
  bool at_defaults = false;
  bool at_table3_fit = false;
  int threads = 0;
};

analysis::thesis::JointSelection selection_of(const std::string& t, bool drop) {
  analysis::thesis::JointSelection s;
  s.drop_suspect_copies = drop;
  if (t == "3") {
    s.table5 = false;
  } else if (t == "5") {
    s.table3 = false;
  } else if (t != "3+5") {
    throw std::invalid_argument("--tables = \"" + t + "\" violates one of \"3\", \"5\", \"3+5\"");
  }
  return s;
}

// The fit's options for one combination of the command's lists.
analysis::thesis::JointOptions joint_options(const CalibrateCliOptions& o,
                                             const std::string& reading,
                                             const std::string& spectrum, const std::string& entry,
                                             const std::string& tables) {
  namespace th = analysis::thesis;
  th::JointOptions opt;
  opt.reading = th::parse_low_pass_reading(reading);
  opt.spectrum = engine::parse_gust_spectrum(spectrum);
  opt.entry = engine::parse_gust_entry(entry);
  opt.selection = selection_of(tables, o.drop_copies);
  opt.mc.replicates = o.replicates;
  opt.mc.seed = o.seed;
  opt.mc_evaluations = o.mc_evaluations;
  if (o.quick) {
    opt.search.grid_gain_scale = {5e-4, 1e-3, 2e-3};
    opt.search.grid_gust_intensity = {0.03, 0.1, 0.3};
    opt.search.grid_corner = {1.0, 10.0};
    opt.search.n_starts = 1;
    opt.search.max_evaluations = 200;
    opt.profile_corners = {1.0, 10.0};
    opt.profile_mc_evaluations = 20;
  }
  return opt;
}

// Every combination of the lists fitted (or evaluated), Phase 2 redone when asked; prints the
// report.
void run_calibrate(const CalibrateCliOptions& o) {
  const auto gc = thread_limit(o.threads);
  namespace th = analysis::thesis;
  const th::ThesisData data = th::load_thesis_data();
  std::vector<th::JointFit> fits;
  std::vector<std::vector<th::Phase2Subject>> phase2;
  for (const std::string& reading : o.readings)
    for (const std::string& spectrum : o.spectra)
      for (const std::string& entry : o.entries)
        for (const std::string& tables : o.tables) {
          const th::JointOptions opt = joint_options(o, reading, spectrum, entry, tables);
          if (o.at_defaults) {
            fits.push_back(th::evaluate_joint(data, th::engine_default_params(), opt));
          } else if (o.at_table3_fit) {
            fits.push_back(th::evaluate_joint(data, th::table3_fit_params(), opt));
          } else {
            fits.push_back(th::calibrate_joint(data, opt));
          }
          th::Phase2Options p2;
          p2.search.seed = p2.final.seed = o.seed;
          phase2.push_back(o.phase2 ? th::phase2_at(data, fits.back(), p2)
                                    : std::vector<th::Phase2Subject>{});
        }
  std::fputs(th::joint_report_markdown(data, fits, phase2).c_str(), stdout);
}

}  // namespace

void add_calibrate(CLI::App& root) {
  auto o = std::make_shared<CalibrateCliOptions>();
  auto* sub = root.add_subcommand(
      "calibrate",
      "Calibrate the thesis vehicle's gain_scale and the gust (intensity, corner) on Tables 3\n"
      "and 5 jointly (--joint): Table 3 by Lyapunov, Table 5's threshold models by a\n"
      "quasi-linear closure then Monte Carlo with common random numbers (docs/calibration.md).");
  sub->add_flag("--joint", o->joint,
                "The joint fit (required: the Table-3-only fit is `reproduce`)")
      ->required();
  sub->add_option("--reading", o->readings,
                  "Reading(s) of the low-pass column: delta_l (MS delta_L) and/or steer_lp "
                  "(MS of the 1/(1+s)-filtered total steering)")
      ->check(CLI::IsMember({"delta_l", "steer_lp"}))
      ->capture_default_str();
  sub->add_option("--tables", o->tables, "Table set(s) fitted: 3, 5, 3+5")
      ->check(CLI::IsMember({"3", "5", "3+5"}))
      ->capture_default_str();
  auto* spectrum_opt = sub->add_option("--spectrum", o->spectra,
                                       "Gust spectrum (or spectra): first_order, second_order, "
                                       "band_pass")
                           ->check(CLI::IsMember({"first_order", "second_order", "band_pass"}))
                           ->capture_default_str();
  auto* entry_opt = sub->add_option("--entry", o->entries,
                                    "Gust entry point(s): steering, lateral_force, "
                                    "side_slip")
                        ->check(CLI::IsMember({"steering", "lateral_force", "side_slip"}))
                        ->capture_default_str();
  auto* at_defaults =
      sub->add_flag("--at-defaults", o->at_defaults,
                    "No fit: evaluate the engine's default vehicle and gust (Monte Carlo) per "
                    "reading and table set")
          ->excludes(spectrum_opt)
          ->excludes(entry_opt);
  sub->add_flag("--at-table3-fit", o->at_table3_fit,
                "No fit: evaluate the Table-3-only calibration's environment (first-order gust "
                "at 30 rad/s, the engine default before the joint calibration) likewise")
      ->excludes(spectrum_opt)
      ->excludes(entry_opt)
      ->excludes(at_defaults);
  sub->add_flag("--drop-copies", o->drop_copies,
                "Leave out Table 5's suspect copies (model 10's and model 9's low-pass and yaw)");
  sub->add_option("--mc-evaluations", o->mc_evaluations,
                  "Nelder-Mead evaluations of the Monte Carlo refinement (0: quasi-linear only)")
      ->check(count_value(false))
      ->capture_default_str();
  sub->add_option("--replicates", o->replicates, "Monte Carlo replicates per model (250 s each)")
      ->check(CLI::Range(2, 256))
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "Seed of the Monte Carlo parts")
      ->check(seed_value())
      ->capture_default_str();
  sub->add_flag("--phase2", o->phase2, "Redo Phase 2 at each optimum and count matched subjects");
  sub->add_flag("--quick", o->quick,
                "Reduced search (small grid, one start, short profile) for tests");
  sub->add_option("--threads", o->threads, "Worker threads (0: all cores)")->check(non_negative());
  sub->callback([o] { run_calibrate(*o); });
}

}  // namespace drivepop::app
