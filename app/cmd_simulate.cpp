// drivepop simulate: one or a few drivers on one configured vehicle; prints their measures and,
// with --out, writes them (and time histories) to HDF5. Without --drivers it runs the ten
// Phase-2 drivers of Table 4 and prints their mean squares beside the thesis's Table 5.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <tbb/global_control.h>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/study/study.hpp"
#include "drivepop/analysis/sweep/simulate.hpp"
#include "drivepop/population/tables.hpp"
#include "stop_signal.hpp"

namespace drivepop::app {

namespace {

struct SimulateOptions {
  std::string drivers_csv;
  std::string config_toml;
  std::optional<std::uint64_t> seed;
  bool history = false;
  std::string out;  // empty: print only, write nothing
  bool force = false;
  int threads = 0;
};

std::string fmt_ms(double v) {
  char buf[32];
  if (std::isnan(v)) return "     -";
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

void print_table(const std::vector<engine::Driver>& drivers, const analysis::SimulationOutput& out,
                 bool thesis) {
  std::optional<population::Table> t5;
  if (thesis) t5 = population::embedded_table("carson1975_table5_phase2_models");
  std::printf(
      "Mean squares over the window (replicate 0); steering deg^2, lateral ft^2, yaw deg^2\n");
  if (thesis)
    std::printf("%-3s | %-24s | %-24s | %-24s | %-24s | %s\n", "#", "MS steer  (Table 5)",
                "MS delta_L (Table 5)", "MS y      (Table 5)", "MS psi    (Table 5)", "lin max Re");
  else
    std::printf("%-3s | %-8s | %-8s | %-8s | %-8s | %-6s | %s\n", "#", "MS steer", "MS dL", "MS y",
                "MS psi", "SDLP", "lin max Re");
  for (std::size_t i = 0; i < drivers.size(); ++i) {
    const engine::RunMeasures& m = out.at(i);
    const std::string div = m.diverged ? "  DIVERGED" : "";
    if (thesis) {
      const auto& row = t5->rows.at(i);
      auto cell = [&](double v, const char* col) {
        return fmt_ms(v) + "  (" + fmt_ms(row[t5->column(col)]) + ")";
      };
      std::printf("%-3zu | %-24s | %-24s | %-24s | %-24s | %+.3f%s\n", i + 1,
                  cell(m.ms_steer, "ms_steer_total").c_str(),
                  cell(m.ms_delta_l, "ms_steer_lowpass").c_str(), cell(m.ms_lat, "ms_lat").c_str(),
                  cell(m.ms_yaw, "ms_yaw").c_str(), out.linear[i].max_real, div.c_str());
    } else {
      std::printf("%-3zu | %-8s | %-8s | %-8s | %-8s | %-6s | %+.3f%s\n", i + 1,
                  fmt_ms(m.ms_steer).c_str(), fmt_ms(m.ms_delta_l).c_str(),
                  fmt_ms(m.ms_lat).c_str(), fmt_ms(m.ms_yaw).c_str(), fmt_ms(m.sdlp).c_str(),
                  out.linear[i].max_real, div.c_str());
    }
  }
}

// Refuses configuration content that does nothing in a command running one vehicle, before any
// work: a [[sweep.axis]] (named by its file:line, the origin of the key it sets) or
// sweep.combine.
void refuse_inactive_sections(const analysis::Config& cfg) {
  if (cfg.origin.count("sweep.combine"))
    throw std::invalid_argument(analysis::origin_of(cfg, "sweep.combine") +
                                ": sweep.combine does nothing in `drivepop simulate` (it runs one "
                                "vehicle; use `drivepop sweep`)");
  if (cfg.sweep_axes.empty()) return;
  throw std::invalid_argument(analysis::origin_of(cfg, cfg.sweep_axes.front().key()) +
                              ": sweep.axis does nothing in `drivepop simulate` (it runs one "
                              "vehicle; use `drivepop sweep`)");
}

}  // namespace

void add_simulate(CLI::App& root) {
  auto o = std::make_shared<SimulateOptions>();
  auto* sub = root.add_subcommand(
      "simulate",
      "Simulate drivers on one configured vehicle and print their measures; with --out, also\n"
      "write them (and, with --history, time histories) to HDF5. Without --out nothing is\n"
      "written. Without --drivers: the ten Phase-2 drivers of Table 4, printed beside Table 5.");
  sub->add_option(
      "--drivers", o->drivers_csv,
      "Driver CSV with header k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m (one driver a row)");
  sub->add_option("--config", o->config_toml, "Configuration TOML (see README)");
  sub->add_option("--seed", o->seed, "Master seed (overrides the configuration's seed)")
      ->check(seed_value());
  auto* out_opt = sub->add_option("--out", o->out, "Output HDF5 file (without it: print only)");
  sub->add_flag("--history", o->history, "Also write /history/<row>/{t,y,psi,delta,...} to --out")
      ->needs(out_opt);
  sub->add_flag("--force", o->force, "Replace --out if it exists")->needs(out_opt);
  sub->add_option("--threads", o->threads, "Worker threads (0: all cores)")->check(non_negative());
  sub->callback([o, sub] {
    const auto gc = thread_limit(o->threads);
    const bool write = !o->out.empty();
    if (write) check_output_path("--out", o->out, {o->drivers_csv, o->config_toml}, o->force);
    if (write) remove_part_on_stop("--out", o->out);
    analysis::Config cfg;
    if (!o->config_toml.empty()) cfg = analysis::load_config(o->config_toml);
    refuse_inactive_sections(cfg);
    if (o->seed) {
      cfg.seed = *o->seed;
      analysis::set_override_origin(cfg, "seed", "--seed");
    }
    for (const auto& w : analysis::config_warnings(cfg)) std::fprintf(stderr, "%s\n", w.c_str());
    for (const auto& w : unused_section_warnings(cfg, "simulate"))
      std::fprintf(stderr, "%s\n", w.c_str());
    const bool thesis = o->drivers_csv.empty();
    const std::vector<engine::Driver> drivers = thesis
                                                    ? population::carson1975_phase2_drivers()
                                                    : population::read_driver_csv(o->drivers_csv);
    analysis::study::check_time_step(cfg, drivers);
    const double steps = (cfg.simulation.warmup_s + cfg.simulation.duration_s) /
                         cfg.simulation.dt_s * static_cast<double>(cfg.replicates);
    const double bytes =
        static_cast<double>(drivers.size()) * (o->history ? steps * 10.0 * sizeof(double) : 512.0);
    check_size("simulate: " + std::to_string(drivers.size()) + " drivers" +
                   (o->history ? " with --history" : ""),
               bytes, write ? bytes : 0.0, o->out);
    const analysis::SimulationOutput out = analysis::simulate_drivers(cfg, drivers, o->history);
    if (write)
      analysis::write_simulation(o->out, cfg, drivers, out, command_line(sub));  // atomic (.part)
    if (thesis)
      std::printf(
          "Table 4 drivers on the thesis vehicle (gain_scale = %g, gust MS %g %s at %g rad/s, %s "
          "spectrum, entry %s)\n",
          cfg.vehicle.carson.gain_scale, cfg.environment.gust.ms,
          engine::ms_unit(cfg.environment.gust.entry), cfg.environment.gust.corner_rad_per_s,
          engine::to_string(cfg.environment.gust.spectrum),
          engine::to_string(cfg.environment.gust.entry));
    print_table(drivers, out, thesis);
    std::size_t diverged = 0;
    for (const auto& m : out.runs) diverged += m.diverged;
    if (write)
      std::printf("%zu runs, %zu diverged; wrote %s\n", out.runs.size(), diverged, o->out.c_str());
    else
      std::printf("%zu runs, %zu diverged (no --out: nothing written)\n", out.runs.size(),
                  diverged);
  });
}

}  // namespace drivepop::app
