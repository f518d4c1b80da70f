// Malformed inputs, one per case, across every loader (configuration TOML, driver CSV, subject
// CSV, population model file) and the command-line options of every command. Each case asserts
// the documented exit status (README "Exit status"), that the one error line names the culprit
// (file:line and key, column, or option) and that no output file, nor its .part, is left behind.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"
#include "run_binary.hpp"

namespace fs = std::filesystem;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

constexpr int kBadInput = 1, kBadCommandLine = 2;

struct Case {
  std::string name;
  std::vector<std::pair<std::string, std::string>> files;  // written into the case's folder
  std::string args;                                        // {d} is the case's folder
  int status;
  std::vector<std::string> needles;  // each must appear in the error line ({d} expanded)
  std::string out = "out.h5";        // must not exist afterwards (nor out.part)
  // > 0: run under `ulimit -v` of that many MiB, so that a size the pre-flight lets through
  // fails (bad_alloc, a signal) instead of eating the machine.
  long memory_limit_mib = 0;
};

// A study of `axes` factorial axes (carson vehicle and noise-gust keys), each of `count`
// distinct values: count^axes variants.
std::string axes_study(int axes, int count) {
  static const char* keys[] = {"vehicle.speed_ft_per_s",
                               "vehicle.gain_scale",
                               "vehicle.a",
                               "vehicle.b",
                               "vehicle.c",
                               "vehicle.k1",
                               "gust.ms_deg2",
                               "gust.corner_rad_per_s"};
  std::string t;
  for (int k = 0; k < axes; ++k)
    t += std::string("[[sweep.axis]]\nparameter = \"") + keys[k] +
         "\"\nstart = 0.5\nstop = 2.0\ncount = " + std::to_string(count) + "\n";
  return t;
}

const std::string kDriverHeader = "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n";
const std::string kDriverRow = "0.54,1.13,0.59,0.28,0.5,0.0552,0.1847\n";
const std::string kSubjects =
    "k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m\n"
    "0.54,1.13,0.59,0.28,0.0552,0.1847\n0.84,1.31,0.59,0.07,0.1163,0.1378\n"
    "0.61,1.06,0.67,0.36,0.0693,0.2990\n0.56,1.30,0.00,0.00,0.0834,0.2990\n"
    "0.70,1.20,0.40,0.20,0.0700,0.2000\n0.65,1.10,0.50,0.30,0.0600,0.2500\n";

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
    s.replace(p, from.size(), to);
  return s;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A valid population model file written by `drivepop fit`, to be broken case by case.
const std::string& model_text() {
  static const std::string text = [] {
    const fs::path dir =
        fs::temp_directory_path() / ("drivepop_malformed_model_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const Result r = run("fit --bootstrap 0 --out " + (dir / "m.toml").string());
    if (r.status != 0) return std::string("fit failed: ") + r.out;
    std::string t = slurp(dir / "m.toml");
    fs::remove_all(dir);
    return t;
  }();
  return text;
}

std::string model_with(const std::string& regex, const std::string& with) {
  return std::regex_replace(model_text(), std::regex(regex), with,
                            std::regex_constants::format_first_only);
}

std::vector<Case> config_cases() {
  const std::string sim = "simulate --config {d}/c.toml --out {d}/out.h5";
  auto cfg = [&](std::string name, std::string toml, std::vector<std::string> needles) {
    return Case{std::move(name), {{"c.toml", std::move(toml)}}, sim, kBadInput, std::move(needles)};
  };
  return {
      cfg("config_toml_syntax", "[simulation\n", {"c.toml:1:"}),
      cfg("config_unknown_key", "[lane]\nmargin = 3\n",
          {"c.toml:2: lane.margin: unknown key (allowed here: margin_ft, width_ft, "
           "vehicle_width_ft)"}),
      cfg("config_unknown_section", "[weather]\nrain = 1\n",
          {"c.toml:1: weather: unknown key (allowed here: seed, simulation, vehicle, "}),
      cfg("config_duplicate_key", "seed = 1\nseed = 2\n", {"c.toml:2:"}),
      cfg("config_seed_negative", "seed = -1\n", {"c.toml:1: seed = -1 violates seed >= 0"}),
      cfg("config_seed_string", "seed = \"x\"\n", {"c.toml:1: seed = \"x\" violates type integer"}),
      cfg("config_dt_zero", "[simulation]\ndt_s = 0.0\n",
          {"c.toml:2: simulation.dt_s = 0 violates 0 < dt_s <= 1"}),
      cfg("config_dt_string", "[simulation]\ndt_s = \"fast\"\n",
          {"c.toml:2: simulation.dt_s = \"fast\" violates type number"}),
      cfg("config_dt_nan", "[simulation]\ndt_s = nan\n",
          {"c.toml:2: simulation.dt_s", "finite value"}),
      cfg("config_dt_inf", "[simulation]\ndt_s = inf\n",
          {"c.toml:2: simulation.dt_s", "finite value"}),
      cfg("config_dt_coarse", "[simulation]\ndt_s = 0.5\n",
          {"c.toml:2: simulation.dt_s = 0.5 violates dt_s <= T/10", "fastest time constant",
           "allow_coarse_dt"}),
      cfg("config_allow_coarse_dt_not_bool", "[simulation]\nallow_coarse_dt = \"yes\"\n",
          {"c.toml:2: simulation.allow_coarse_dt = \"yes\" violates type boolean"}),
      cfg("config_duration_negative", "[simulation]\nduration_s = -5\n",
          {"c.toml:2: simulation.duration_s = -5 violates duration_s >= dt_s"}),
      cfg("config_warmup_negative", "[simulation]\nwarmup_s = -1\n",
          {"c.toml:2: simulation.warmup_s = -1 violates warmup_s >= 0"}),
      cfg("config_divergence_bound_zero", "[simulation]\ndivergence_bound_ft = 0\n",
          {"c.toml:2: simulation.divergence_bound_ft = 0"}),
      cfg("config_replicates_zero", "[simulation]\nreplicates = 0\n",
          {"c.toml:2: simulation.replicates = 0 violates simulation.replicates >= 1"}),
      cfg("config_replicates_fraction", "[simulation]\nreplicates = 1.5\n",
          {"c.toml:2: simulation.replicates = 1.5 violates type integer"}),
      cfg("config_vehicle_model_unknown", "[vehicle]\nmodel = \"truck\"\n",
          {"c.toml:2: vehicle.model = \"truck\" violates one of"}),
      cfg("config_speed_negative", "[vehicle]\nspeed_ft_per_s = -1\n",
          {"c.toml:2: vehicle.speed_ft_per_s = -1 violates speed_ft_per_s > 0"}),
      cfg("config_gain_scale_zero", "[vehicle]\ngain_scale = 0\n",
          {"c.toml:2: vehicle.gain_scale = 0 violates gain_scale > 0"}),
      cfg("config_bicycle_key_under_carson", "[vehicle]\nmass_kg = 1500\n",
          {"c.toml:2: vehicle.mass_kg = 1500 violates: not a parameter of vehicle.model = "
           "\"carson\""}),
      cfg("config_carson_key_under_bicycle", "[vehicle]\nmodel = \"bicycle\"\na = 3\n",
          {"c.toml:3: vehicle.a = 3 violates: not a parameter of vehicle.model = \"bicycle\""}),
      cfg("config_speed_under_double_integrator",
          "[vehicle]\nmodel = \"double_integrator\"\nspeed_ft_per_s = 60\n",
          {"c.toml:3: vehicle.speed_ft_per_s = 60", "double_integrator"}),
      cfg("config_bicycle_mass_zero", "[vehicle]\nmodel = \"bicycle\"\nmass_kg = 0\n",
          {"c.toml:3: vehicle.mass_kg = 0 violates mass_kg > 0"}),
      // Values echoed from the file read back as typed (the shortest round-trip form), not
      // with 17 significant digits (0.29999999999999999).
      cfg("config_inactive_value_as_typed",
          "[vehicle]\nmodel = \"double_integrator\"\ngain_scale = 0.3\n",
          {"c.toml:3: vehicle.gain_scale = 0.3 violates: not a parameter"}),
      cfg("config_sensitivity_range_as_typed",
          "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 0.3\n"
          "high = 0.1\n",
          {"c.toml:1: sensitivity.input 'vehicle.speed_ft_per_s' low = 0.3, high = 0.1 violates "
           "low < high"}),
      cfg("config_sensitivity_range_end_as_typed",
          "[[sensitivity.input]]\nparameter = \"vehicle.gain_scale\"\nlow = -0.1\nhigh = 0.3\n",
          {"c.toml:1: sensitivity.input 'vehicle.gain_scale' range [-0.1, 0.3] violates: at -0.1: "
           "vehicle.gain_scale = -0.1 violates gain_scale > 0"}),
      cfg("config_gust_noise_key_under_none", "[gust]\nkind = \"none\"\nms_deg2 = 1.0\n",
          {"c.toml:3: gust.ms_deg2 = 1 violates: does nothing with gust.kind = \"none\""}),
      cfg("config_gust_step_key_under_noise", "[gust]\nstep_deg = 1.0\n",
          {"c.toml:2: gust.step_deg = 1 violates: does nothing with gust.kind = \"noise\""}),
      cfg("config_gust_sine_key_under_step", "[gust]\nkind = \"step\"\nsine_freq_rad_per_s = 2\n",
          {"c.toml:3: gust.sine_freq_rad_per_s = 2", "gust.kind = \"step\""}),
      cfg("config_gust_kind_unknown", "[gust]\nkind = \"storm\"\n",
          {"c.toml:2: gust.kind = \"storm\" violates one of"}),
      cfg("config_gust_ms_negative", "[gust]\nms_deg2 = -0.2\n",
          {"c.toml:2: gust.ms_deg2 = -0.2 violates ms_deg2 >= 0"}),
      cfg("config_gust_entry_without_its_mean_square", "[gust]\nentry = \"side_slip\"\n",
          {"c.toml:2: gust.entry = \"side_slip\" violates: needs gust.ms_ft2_per_s2 (ft^2/s^2; "
           "the default gust.ms_deg2 is a steering's)"}),
      cfg("config_gust_ms_key_of_another_entry",
          "[gust]\nentry = \"lateral_force\"\nms_deg2 = 1.0\n",
          {"c.toml:3: gust.ms_deg2 = 1 violates: does nothing with gust.entry = \"lateral_force\" "
           "(its mean square is gust.ms_ft2_per_s4)"}),
      cfg("config_gust_damping_under_first_order",
          "[gust]\nspectrum = \"first_order\"\ndamping = 0.5\n",
          {"c.toml:3: gust.damping = 0.5 violates: does nothing with gust.spectrum = "
           "\"first_order\""}),
      cfg("config_gust_spectrum_under_step", "[gust]\nkind = \"step\"\nspectrum = \"band_pass\"\n",
          {"c.toml:3: gust.spectrum = \"band_pass\" violates: does nothing with gust.kind = "
           "\"step\""}),
      cfg("config_gust_spectrum_unknown", "[gust]\nspectrum = \"pink\"\n",
          {"c.toml:2: gust.spectrum = \"pink\" violates one of"}),
      cfg("config_gust_damping_zero", "[gust]\nspectrum = \"band_pass\"\ndamping = 0\n",
          {"c.toml:3: gust.damping = 0 violates damping > 0"}),
      cfg("config_gust_corner_zero", "[gust]\ncorner_rad_per_s = 0\n",
          {"c.toml:2: gust.corner_rad_per_s = 0 violates corner_rad_per_s > 0"}),
      cfg("config_course_kind_unknown", "[course]\nkind = \"oval\"\n",
          {"c.toml:2: course.kind = \"oval\" violates one of"}),
      cfg("config_course_key_under_straight", "[course]\nradius_ft = 500\n",
          {"c.toml:2: course.radius_ft = 500 violates: does nothing with course.kind = "
           "\"straight\""}),
      cfg("config_course_entry_under_constant_radius",
          "[course]\nkind = \"constant_radius\"\nentry_length_ft = 100\n",
          {"c.toml:3: course.entry_length_ft = 100 violates: does nothing with course.kind = "
           "\"constant_radius\""}),
      cfg("config_course_radius_zero", "[course]\nkind = \"constant_radius\"\nradius_ft = 0\n",
          {"c.toml:3: course.radius_ft = 0 violates radius_ft != 0 and finite"}),
      cfg("config_course_arc_length_negative",
          "[course]\nkind = \"clothoid_curve\"\narc_length_ft = -5\n",
          {"c.toml:3: course.arc_length_ft = -5 violates arc_length_ft >= 0 and finite"}),
      cfg("config_course_iso_offset_zero", "[course]\nkind = \"iso3888_1\"\niso_offset_ft = 0\n",
          {"c.toml:3: course.iso_offset_ft = 0 violates 0 < |iso_offset_ft| <= 10 m"}),
      cfg("config_course_iso_vehicle_width_zero",
          "[course]\nkind = \"iso3888_1\"\n[lane]\nvehicle_width_ft = 0\n",
          {"c.toml:4: lane.vehicle_width_ft = 0 violates"}),
      cfg("config_course_longer_than_the_window",
          "[simulation]\nduration_s = 10\n[course]\nkind = \"constant_radius\"\n"
          "arc_length_ft = 2000\n",
          {"c.toml:2: simulation.duration_s = 10 violates duration_s >= the course's length / "
           "speed (2000 ft / 80.67 ft/s = 24.7924 s)"}),
      cfg("config_course_segments_without_tables", "[course]\nkind = \"segments\"\n",
          {"c.toml:2: course.kind = \"segments\" violates: needs [[course.segment]] tables"}),
      cfg("config_course_segment_under_a_builtin",
          "[course]\nkind = \"iso3888_1\"\n[[course.segment]]\nlength_ft = 10\n",
          {"c.toml:3: course.segment violates: does nothing with course.kind = \"iso3888_1\""}),
      cfg("config_course_segment_length_negative",
          "[course]\nkind = \"segments\"\n[[course.segment]]\nlength_ft = 10\n"
          "[[course.segment]]\nname = \"arc\"\nlength_ft = -1\n",
          {"c.toml:5: course.segment.length_ft = -1 violates length_ft > 0 and finite (segment 2, "
           "\"arc\")"}),
      cfg("config_course_segment_without_length",
          "[course]\nkind = \"segments\"\n[[course.segment]]\ncurvature_start_per_ft = 0.001\n",
          {"c.toml:3: course.segment violates: each segment needs 'length_ft' (segment 1)"}),
      cfg("config_course_opendrive_missing_file",
          "[course]\nkind = \"opendrive\"\nopendrive_file = \"road.xodr\"\n",
          {"c.toml:3: course.opendrive_file = \"road.xodr\" violates: {d}/road.xodr: OpenDRIVE "
           "file violates: the file exists"}),
      cfg("config_course_segment_unknown_key",
          "[course]\nkind = \"segments\"\n[[course.segment]]\nlength_ft = 10\nradius_ft = 5\n",
          {"c.toml:5: course.segment.radius_ft: unknown key (allowed here: name, length_ft, "
           "curvature_start_per_ft, curvature_end_per_ft)"}),
      cfg("config_course_segment_curvature_string",
          "[course]\nkind = \"segments\"\n[[course.segment]]\nlength_ft = 10\n"
          "curvature_end_per_ft = \"left\"\n",
          {"c.toml:5: course.segment.curvature_end_per_ft = \"left\" violates type number"}),
      cfg("config_course_segment_not_a_table", "[course]\nsegment = 3\n",
          {"c.toml:2: course.segment violates: use [[course.segment]] tables"}),
      cfg("config_anticipation_preview_too_long",
          "[course]\nkind = \"constant_radius\"\n[anticipation]\npreview_s = 90\n",
          {"c.toml:4: anticipation.preview_s = 90 violates 0 <= preview_s <= 60"}),
      cfg("config_anticipation_preview_negative",
          "[course]\nkind = \"constant_radius\"\n[anticipation]\npreview_s = -0.5\n",
          {"c.toml:4: anticipation.preview_s = -0.5 violates 0 <= preview_s <= 60"}),
      cfg("config_anticipation_gain_nan",
          "[course]\nkind = \"constant_radius\"\n[anticipation]\ngain = nan\n",
          {"c.toml:4: anticipation.gain = nan violates finite value"}),
      cfg("config_anticipation_on_the_straight_road", "[anticipation]\ngain = 1.0\n",
          {"c.toml:2: anticipation.gain = 1 violates: does nothing with course.kind = "
           "\"straight\""}),
      cfg("config_anticipation_unknown_key",
          "[course]\nkind = \"constant_radius\"\n[anticipation]\npreveiw_s = 1\n",
          {"c.toml:4: anticipation.preveiw_s: unknown key (allowed here: gain, preview_s)"}),
      cfg("config_make_work_inverted", "[make_work]\nlow_rad_per_s = 3.0\nhigh_rad_per_s = 2.0\n",
          {"c.toml:3: make_work.high_rad_per_s = 2 violates high_rad_per_s > low_rad_per_s"}),
      cfg("config_drift_corner_zero", "[reference_drift]\ncorner_rad_per_s = 0\n",
          {"c.toml:2: reference_drift.corner_rad_per_s = 0"}),
      cfg("config_lane_margin_zero", "[lane]\nmargin_ft = 0\n",
          {"c.toml:2: lane.margin_ft = 0 violates margin_ft > 0"}),
      cfg("config_reversal_gap_zero", "[measures]\nreversal_gap_deg = 0\n",
          {"c.toml:2: measures.reversal_gap_deg = 0"}),
      cfg("config_population_source_unknown", "[population]\nsource = \"table\"\n",
          {"c.toml:2: population.source = \"table\" violates one of"}),
      cfg("config_population_file_under_fit", "[population]\nfile = \"d.csv\"\n",
          {"c.toml:2: population.file = \"d.csv\" violates: does nothing with population.source "
           "= \"fit\""}),
      cfg("config_population_file_missing", "[population]\nsource = \"file\"\n",
          {"population.file = \"\" violates: required when source = \"file\""}),
      cfg("config_population_n_zero", "[population]\nn = 0\n",
          {"c.toml:2: population.n = 0 violates population.n >= 1"}),
      cfg("config_population_method_unknown", "[population]\nmethod = \"grid\"\n",
          {"c.toml:2: population.method = \"grid\" violates one of"}),
      cfg("config_sweep_combine_unknown", "[sweep]\ncombine = \"cross\"\n",
          {"c.toml:2: sweep.combine = \"cross\" violates one of"}),
      cfg("config_precision_unknown", "[simulation]\nprecision = \"half\"\n",
          {"c.toml:2: simulation.precision = \"half\" violates one of"}),
      cfg("config_sweep_axis_unknown_parameter",
          "[[sweep.axis]]\nparameter = \"vehicle.colour\"\nvalues = [1]\n",
          {"c.toml:2: sweep.axis.parameter = \"vehicle.colour\" violates"}),
      cfg("config_sweep_axis_values_and_range",
          "[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\nvalues = [1]\nstart = 1\n",
          {"sweep.axis 'vehicle.gain_scale' violates: give either 'values' or start/stop/count"}),
      // Found by the configuration fuzzer (out of memory before the check):
      // tests/fuzz/regressions/config/oom_axis_count.toml.
      cfg("config_sweep_axis_count_huge",
          "[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\nstart = 0.001\nstop = 0.002\n"
          "count = 477777777777777\n",
          {"sweep.axis.count = 477777777777777 violates count <= 1000000"}),
      cfg("config_sweep_axis_empty_values",
          "[[sweep.axis]]\nparameter = \"vehicle.a\"\nvalues = []\n",
          {"c.toml:3: sweep.axis.values = (array) violates non-empty array"}),
      Case{"config_config_missing",
           {},
           sim,
           kBadInput,
           {"{d}/c.toml: cannot open configuration file"}},
  };
}

std::vector<Case> driver_csv_cases() {
  const std::string sim = "simulate --drivers {d}/d.csv --out {d}/out.h5";
  auto csv = [&](std::string name, std::string text, std::vector<std::string> needles) {
    return Case{std::move(name), {{"d.csv", std::move(text)}}, sim, kBadInput, std::move(needles)};
  };
  return {
      csv("drivers_missing_column", "k_y,k_psi,y0,psi0,tau,ms_delta_h\n0.5,1,0,0,0.5,0.1\n",
          {"{d}/d.csv: missing column 'ms_y_m'"}),
      csv("drivers_duplicated_column",
          "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m,k_y\n" + replace_all(kDriverRow, "\n", ",0.6\n"),
          {"{d}/d.csv:1: column 'k_y' appears twice (fields 1 and 8)"}),
      csv("drivers_duplicated_column_by_case",
          "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m,K_Y\n" + replace_all(kDriverRow, "\n", ",0.6\n"),
          {"{d}/d.csv:1: column 'k_y' appears twice"}),
      csv("drivers_unknown_column",
          "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m,colour\n" +
              replace_all(kDriverRow, "\n", ",1\n"),
          {"{d}/d.csv: unknown column 'colour'"}),
      csv("drivers_not_a_number", kDriverHeader + "abc,1.13,0.59,0.28,0.5,0.0552,0.1847\n",
          {"{d}/d.csv:2: column 'k_y' value 'abc' is not a finite number"}),
      csv("drivers_nan_value", kDriverHeader + "0.5,nan,0,0,0.5,0.1,0.1\n",
          {"{d}/d.csv:2: column 'k_psi' value 'nan' is not a finite number"}),
      csv("drivers_inf_value", kDriverHeader + kDriverRow + "0.5,1,inf,0,0.5,0.1,0.1\n",
          {"{d}/d.csv:3: column 'y0' value 'inf' is not a finite number"}),
      csv("drivers_short_row", kDriverHeader + "0.5,1,0,0,0.5,0.1\n",
          {"{d}/d.csv:2: has 6 fields, header has 7"}),
      csv("drivers_long_row", kDriverHeader + kDriverRow + "0.5,1,0,0,0.5,0.1,0.1,9\n",
          {"{d}/d.csv:3: has 8 fields, header has 7"}),
      csv("drivers_empty_file", "", {"{d}/d.csv: no header line"}),
      csv("drivers_header_only", kDriverHeader, {"{d}/d.csv: no driver rows"}),
      csv("drivers_empty_column_name", "k_y,,k_psi\n1,2,3\n",
          {"{d}/d.csv:1: empty column name in header"}),
      csv("drivers_tau_zero", kDriverHeader + "0.5,1,0,0,0,0.1,0.1\n",
          {"{d}/d.csv: driver row 1: tau = 0 violates tau > 0"}),
      csv("drivers_ms_delta_h_negative", kDriverHeader + kDriverRow + "0.5,1,0,0,0.5,-0.1,0.1\n",
          {"{d}/d.csv: driver row 2: ms_delta_h = -0.1 violates ms_delta_h >= 0"}),
      Case{"drivers_drivers_missing", {}, sim, kBadInput, {"{d}/d.csv: cannot open"}},
  };
}

std::vector<Case> subject_csv_cases() {
  const std::string fit = "fit --bootstrap 0 --subjects {d}/s.csv --out {d}/m.toml";
  auto csv = [&](std::string name, std::string text, std::vector<std::string> needles) {
    return Case{std::move(name), {{"s.csv", std::move(text)}}, fit,
                kBadInput,       std::move(needles),           "m.toml"};
  };
  const std::string first_two =
      kSubjects.substr(0, kSubjects.find('\n', kSubjects.find('\n') + 1) + 1);
  return {
      csv("subjects_too_few_subjects", first_two, {"{d}/s.csv: 1 subject rows violate n >= 5"}),
      csv("subjects_missing_column", std::regex_replace(kSubjects, std::regex(",[^,\n]*\n"), "\n"),
          {"{d}/s.csv: missing column 'ms_y_m'"}),
      csv("subjects_duplicated_column", replace_all(kSubjects, "ms_y_m\n", "ms_y_m,k_psi\n"),
          {"{d}/s.csv:1: column 'k_psi' appears twice (fields 2 and 7)"}),
      csv("subjects_negative_psi0", replace_all(kSubjects, "0.59,0.28", "0.59,-0.28"),
          {"{d}/s.csv:2: column 'psi0' value -0.28"}),
      csv("subjects_unequal_tau",
          "k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m\n0.54,1.13,0.59,0.28,0.5,0.0552,0.1847\n"
          "0.84,1.31,0.59,0.07,0.4,0.1163,0.1378\n0.61,1.06,0.67,0.36,0.5,0.0693,0.2990\n"
          "0.56,1.30,0,0,0.5,0.0834,0.2990\n0.7,1.2,0.4,0.2,0.5,0.07,0.2\n",
          {"{d}/s.csv:3: column 'tau' value 0.4 violates tau equal for every subject"}),
      csv("subjects_text_value", replace_all(kSubjects, "0.84,1.31", "0.84,x"),
          {"{d}/s.csv:3: column 'k_psi' value 'x' is not a finite number"}),
  };
}

std::vector<Case> model_file_cases() {
  const std::string sample = "sample --model {d}/m.toml --n 10 --out {d}/out.csv";
  auto model = [&](std::string name, std::string text, std::vector<std::string> needles) {
    return Case{
        std::move(name), {{"m.toml", std::move(text)}}, sample, kBadInput, std::move(needles),
        "out.csv"};
  };
  return {
      model("model_format_version_other",
            model_with("format_version = [0-9]+", "format_version = 99"),
            {"{d}/m.toml:", ": format_version: 99 is not supported"}),
      model("model_format_version_missing", model_with("format_version = [0-9]+\n", ""),
            {"{d}/m.toml", ": format_version: missing key"}),
      model("model_format_other",
            model_with("format = \"[^\"]*\"", "format = \"drivepop.results\""),
            {"{d}/m.toml", "format", "is not a population model"}),
      model("model_unknown_top_key", "colour = 1\n" + model_text(),
            {"{d}/m.toml:1: colour: unknown key"}),
      model("model_tau_zero", model_with("tau_s = [0-9.e-]+", "tau_s = 0"),
            {"{d}/m.toml:", ": provenance.tau_s: 0", "violates tau_s > 0"}),
      model("model_not_toml", "this is not toml\n", {"{d}/m.toml:1"}),
      model("model_truncated", model_text().substr(0, model_text().size() / 3), {"{d}/m.toml"}),
      model("model_empty", "", {"{d}/m.toml", ": format: missing key"}),
      Case{"model_model_missing",
           {},
           sample,
           kBadInput,
           {"{d}/m.toml: cannot open model file"},
           "out.csv"},
  };
}

std::vector<Case> option_cases() {
  const std::string drivers = kDriverHeader + kDriverRow;
  return {
      {"seed_negative_simulate",
       {},
       "simulate --seed -3 --out {d}/out.h5",
       kBadCommandLine,
       {"--seed", "-3", "2^63"}},
      {"seed_negative_sweep",
       {},
       "sweep --seed -3 --out {d}/out.h5",
       kBadCommandLine,
       {"--seed", "-3", "2^63"}},
      {"seed_text_sample",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --seed x1 --out {d}/out.csv",
       kBadCommandLine,
       {"--seed", "x1"},
       "out.csv"},
      {"seed_too_large_fit",
       {},
       "fit --seed 9223372036854775808 --out {d}/m.toml",
       kBadCommandLine,
       {"--seed", "9223372036854775808"},
       "m.toml"},
      {"seed_negative_reproduce",
       {},
       "reproduce --seed -1 --out {d}/out.h5",
       kBadCommandLine,
       {"--seed", "-1"}},
      {"threads_negative",
       {},
       "simulate --threads -1 --out {d}/out.h5",
       kBadCommandLine,
       {"--threads: -1 violates >= 0"}},
      {"unknown_option", {}, "simulate --bogus --out {d}/out.h5", kBadCommandLine, {"--bogus"}},
      {"unknown_subcommand",
       {},
       "simulat --out {d}/out.h5",
       kBadCommandLine,
       {"unknown command 'simulat'"}},
      {"out_missing_directory",
       {},
       "simulate --out {d}/no/such/out.h5",
       kBadCommandLine,
       {"--out = \"{d}/no/such/out.h5\" violates: directory '{d}/no/such' does not exist"}},
      {"out_is_directory",
       {{"dir/keep", "x"}},
       "simulate --out {d}/dir",
       kBadCommandLine,
       {"--out = \"{d}/dir\" violates: is a directory"}},
      {"out_equals_config",
       {{"c.toml", "seed = 3\n"}},
       "simulate --config {d}/c.toml --out {d}/c.toml",
       kBadCommandLine,
       {"--out = \"{d}/c.toml\" violates: is the input file"},
       "c.toml.part"},
      {"out_equals_drivers",
       {{"d.csv", drivers}},
       "simulate --drivers {d}/d.csv --out {d}/./d.csv",
       kBadCommandLine,
       {"--out", "is the input file"},
       "d.csv.part"},
      {"out_equals_subjects",
       {{"s.csv", kSubjects}},
       "fit --bootstrap 0 --subjects {d}/s.csv --out {d}/s.csv",
       kBadCommandLine,
       {"--out", "is the input file"},
       "s.csv.part"},
      {"out_equals_model",
       {{"m.csv", model_text()}},
       "sample --model {d}/m.csv --out {d}/m.csv",
       kBadCommandLine,
       {"--out = \"{d}/m.csv\" violates: is the input file"},
       "m.csv.part"},
      {"sample_out_extension",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --out {d}/out.txt",
       kBadCommandLine,
       {"--out = \"{d}/out.txt\" violates: must end in .csv or .h5"},
       "out.txt"},
      {"sample_n_zero",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --n 0 --out {d}/out.csv",
       kBadCommandLine,
       {"--n: 0 violates > 0"},
       "out.csv"},
      {"sample_size_preflight",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --n 1000000000000 --out {d}/out.csv",
       kBadInput,
       {"sample: --n 1000000000000", "pre-flight", "GiB"},
       "out.csv"},
      {"sweep_size_preflight",
       {{"c.toml", "[population]\nn = 1000000000000\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep:", "pre-flight", "GiB"}},
      {"sweep_duration_option",
       {},
       "sweep -q --duration -5 --out {d}/out.h5",
       kBadCommandLine,
       {"--duration: simulation.duration_s = -5 violates duration_s >= dt_s"}},
      {"sweep_warmup_option",
       {{"c.toml", "[simulation]\nduration_s = 10\n"}},
       "sweep -q {d}/c.toml --warmup -1 --out {d}/out.h5",
       kBadCommandLine,
       {"--warmup: simulation.warmup_s = -1 violates warmup_s >= 0"}},
      {"sweep_adaptation_option",
       {},
       "sweep -q --adaptation sideways --out {d}/out.h5",
       kBadCommandLine,
       {"--adaptation", "sideways"}},
      {"sweep_replicates_zero",
       {},
       "sweep -q --replicates 0 --out {d}/out.h5",
       kBadCommandLine,
       {"--replicates: 0 violates > 0"}},
      {"sweep_out_equals_config",
       {{"c.toml", "seed = 3\n"}},
       "sweep -q {d}/c.toml --out {d}/c.toml",
       kBadCommandLine,
       {"--out", "is the input file"},
       "c.toml.part"},
      {"fit_force_form",
       {},
       "fit --force k_y --out {d}/m.toml",
       kBadCommandLine,
       {"--force: 'k_y' violates the form PARAM=FAMILY"},
       "m.toml"},
      {"fit_force_unknown_parameter",
       {},
       "fit --force colour=gamma --out {d}/m.toml",
       kBadCommandLine,
       {"--force: unknown parameter 'colour'"},
       "m.toml"},
      {"reproduce_out_equals_report",
       {},
       "reproduce --out {d}/r.h5 --report {d}/r.h5",
       kBadCommandLine,
       {"--report", "is also --out"},
       "r.h5"},
      {"reproduce_corner",
       {},
       "reproduce --gust-corner-max 0.01 --out {d}/out.h5",
       kBadCommandLine,
       {"--gust-corner-max", "violates 0.2 <= corner <= 1000"}},
      // grids: a factorial axis lists each value once, refused before any file is made
      {"sweep_axis_repeated_value",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
         "values = [60.0, 60.0]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: sweep.axis 'vehicle.speed_ft_per_s' violates: value 60 is repeated",
        "lists each value once"}},
      {"sweep_axis_range_start_equals_stop",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
         "start = 0.001\nstop = 0.001\ncount = 3\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: sweep.axis 'vehicle.gain_scale' violates: value 0.001 is repeated",
        "start = stop needs count = 1"}},
      {"stability_axis_repeated_value",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
         "values = [60.0, 70.0, 60.0]\n"}},
       "stability {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: sweep.axis 'vehicle.speed_ft_per_s' violates: value 60 is repeated"}},
      {"sweep_axis_course_key_of_another_kind",
       {{"c.toml",
         "[population]\nn = 3\n[course]\nkind = \"iso3888_1\"\n[[sweep.axis]]\n"
         "parameter = \"course.radius_ft\"\nvalues = [500.0, 1000.0]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:5: sweep.axis 'course.radius_ft' violates: does nothing with course.kind = "
        "\"iso3888_1\""}},
      // a list of courses: each name read as course.kind reads it, each variant's course
      // checked on its own, a course key accepted when some course of the list uses it
      {"sweep_axis_course_kind_unknown",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
         "values = [\"straight\", \"oval\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:5: course.kind = \"oval\" violates one of \"straight\" \"constant_radius\""}},
      {"sweep_axis_course_kind_number",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\nvalues = [1.0]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:5: course.kind = 1.0 violates type string"}},
      {"sweep_axis_course_kind_range",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
         "start = 1\nstop = 2\ncount = 2\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: sweep.axis 'course.kind' violates: a list of courses gives 'values' (names), "
        "not start/stop/count"}},
      {"sweep_axis_course_kind_repeated",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
         "values = [\"iso3888_1\", \"straight\", \"iso3888_1\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: sweep.axis 'course.kind' violates: value \"iso3888_1\" is repeated"}},
      {"sweep_axis_string_key_not_sweepable",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.road_id\"\n"
         "values = [\"1\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:4: sweep.axis.parameter = \"course.road_id\" violates: a numeric configuration "
        "key or course.kind"}},
      {"sweep_axis_course_kind_variant_radius_zero",
       {{"c.toml",
         "[population]\nn = 3\n[course]\nradius_ft = 0.0\n[[sweep.axis]]\n"
         "parameter = \"course.kind\"\nvalues = [\"straight\", \"constant_radius\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep variant 1 (course.kind = \"constant_radius\")",
        "c.toml:4: course.radius_ft = 0 violates radius_ft != 0 and finite"}},
      {"sweep_axis_course_kind_key_no_course_uses",
       {{"c.toml",
         "[population]\nn = 3\n[course]\niso_offset_ft = 10.0\n[[sweep.axis]]\n"
         "parameter = \"course.kind\"\nvalues = [\"straight\", \"constant_radius\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:4: course.iso_offset_ft = 10 violates: does nothing with any course of the "
        "sweep.axis 'course.kind' (\"straight\", \"constant_radius\")"}},
      {"sweep_axis_course_kind_segments_without_tables",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
         "values = [\"straight\", \"segments\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep variant 1 (course.kind = \"segments\")",
        "course.kind = \"segments\" violates: needs [[course.segment]] tables"}},
      {"sweep_axis_course_kind_opendrive_without_file",
       {{"c.toml",
         "[population]\nn = 3\n[[sweep.axis]]\nparameter = \"course.kind\"\n"
         "values = [\"straight\", \"opendrive\"]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: course.kind = \"opendrive\" violates: needs course.opendrive_file"}},
      {"sweep_variant_course_outgrows_the_window",
       {{"c.toml",
         "[population]\nn = 3\n[simulation]\nduration_s = 30\n[course]\n"
         "kind = \"constant_radius\"\n[[sweep.axis]]\nparameter = \"course.arc_length_ft\"\n"
         "values = [1000.0, 3000.0]\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep variant 1 (course.arc_length_ft = 3000)",
        "c.toml:4: simulation.duration_s = 30 "
        "violates duration_s >= the course's length / speed"}},
      // end of grids
      // numerics, boundary, sizes
      {"vehicle_gain_overflows_simulate",
       {{"c.toml", "[vehicle]\ngain_scale = 1e308\n[simulation]\nallow_coarse_dt = true\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:2: vehicle.gain_scale = 1e+308 violates: the carson model's matrices finite"}},
      {"vehicle_gain_overflows_stability",
       {{"c.toml", "[vehicle]\ngain_scale = 1e308\n"}},
       "stability {d}/c.toml --n 5 --out {d}/out.h5",
       kBadInput,
       {"c.toml:2: vehicle.gain_scale = 1e+308 violates: the carson model's matrices finite"}},
      {"vehicle_bicycle_axle_overflows",
       {{"c.toml", "[vehicle]\nmodel = \"bicycle\"\nfront_axle_m = 1e300\n"}},
       "stability {d}/c.toml --n 5 --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: vehicle.front_axle_m = 1e+300 violates: the bicycle model's matrices finite"}},
      {"stability_boundary_unknown_key",
       {},
       "stability --n 5 --boundary vehicle.speeed --out {d}/out.h5",
       kBadCommandLine,
       {"--boundary = \"vehicle.speeed\" violates"}},
      {"stability_boundary_range_alone",
       {},
       "stability --n 5 --boundary-range 1,2 --out {d}/out.h5",
       kBadCommandLine,
       {"--boundary-range needs --boundary KEY"}},
      {"stability_bootstrap_alone",
       {},
       "stability --n 5 --bootstrap 7 --out {d}/out.h5",
       kBadCommandLine,
       {"--bootstrap needs --boundary KEY"}},
      {"stability_populations_zero_alone",
       {},
       "stability --n 5 --populations 0 --out {d}/out.h5",
       kBadCommandLine,
       {"--populations needs --boundary KEY"}},
      {"gust_corner_overflows",
       {{"c.toml", "[gust]\nspectrum = \"band_pass\"\ncorner_rad_per_s = 1e300\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:3: gust.corner_rad_per_s = 1e+300 violates: the gust filter's coefficients"}},
      {"make_work_overflows",
       {{"c.toml", "[make_work]\nhigh_rad_per_s = 1e300\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"c.toml:2: make_work.high_rad_per_s = 1e+300 violates: the make-work filter's"}},
      {"stability_n_preflight",
       {},
       "stability --n 2147483648 --out {d}/out.h5",
       kBadInput,
       {"stability: 25 variants x 2147483648 drivers violates the memory pre-flight", "GiB"}},
      {"stability_variants_preflight",
       {{"c.toml",
         "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nstart = 40\nstop = 120\n"
         "count = 31623\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\nstart = 1e-4\n"
         "stop = 1e-3\ncount = 31623\n"}},
       "stability {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"stability: 1000014129 variants x 1000 drivers violates the memory pre-flight"}},
      {"bench_runs_preflight",
       {},
       "bench --runs 2147483647",
       kBadCommandLine,
       {"--runs = 2147483647 violates the memory pre-flight", "GiB"}},
      // An extreme but finite gain: the loop's fastest time constant (eigenvalues of the
      // balanced loop) makes the default dt far too coarse, refused before any run.
      {"vehicle_gain_1e100_time_step",
       {{"c.toml", "[vehicle]\ngain_scale = 1e100\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"simulation.dt_s = 0.01 violates dt_s <= T/10", "fastest time constant"}},
      // end of numerics, boundary, sizes
  };
}

// integrity, paths, options: sweep files made once and damaged case by case (a 25-variant
// study of 8 drivers, one block per variant: block b is variant b, drivers [0, 8)).
enum class SweepFile {
  complete,
  part_finite,
  part_nan,
  part_bytes,
  part_unsummed,
  part_truncated,
  damaged
};

std::string sweep_file(SweepFile kind) {
  namespace h5 = drivepop::analysis::h5;
  static const fs::path dir =
      fs::temp_directory_path() / ("drivepop_malformed_sweep_" + std::to_string(::getpid()));
  static const std::string complete = [] {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const Result r =
        run("sweep -q --n 8 --replicates 1 --duration 20 --out " + (dir / "c.h5").string());
    return r.status == 0 ? slurp(dir / "c.h5") : "sweep failed: " + r.out;
  }();
  if (kind == SweepFile::complete) return complete;
  const fs::path f = dir / "x.h5";
  std::ofstream(f, std::ios::binary) << complete;
  {
    h5::File file = h5::File::open(f.string(), h5::Access::read_write);
    h5::Group root = file.root();
    if (kind != SweepFile::damaged) root.set_attribute("complete", std::int64_t{0});
    h5::Dataset sdlp = root.open_dataset("runs/sdlp");
    const double finite = 1e6, nan = std::nan("");
    if (kind == SweepFile::part_finite || kind == SweepFile::damaged)
      sdlp.write_slab(std::span<const double>(&finite, 1), {0, 3, 0}, {1, 1, 1});
    if (kind == SweepFile::part_nan)
      sdlp.write_slab(std::span<const double>(&nan, 1), {0, 3, 0}, {1, 1, 1});
    if (kind == SweepFile::part_unsummed)
      (void)H5Ldelete(file.id(), "checkpoint/block_fnv1a64", H5P_DEFAULT);
    file.close();
  }
  std::string bytes = slurp(f);
  if (kind == SweepFile::part_bytes) {  // three bytes of cell (0, 5, 0) of /runs/lin_max_real
    const h5::File file = h5::File::open(f.string());
    const auto off = file.root().open_dataset("runs/lin_max_real").raw_extent().first;
    bytes.replace(off + 5 * 8 + 2, 3, "\x5a\xa5\x3c");
  }
  if (kind == SweepFile::part_truncated) bytes.resize(bytes.size() / 3);  // a full disk
  return bytes;
}

std::vector<Case> integrity_path_option_cases() {
  const std::string sweep_resume = "sweep -q --n 8 --replicates 1 --duration 20 --resume --out ";
  const std::string block0 = "block 0 (variant 0, drivers [0, 8))";
  const std::string proc = "--out = \"/proc/x.h5\" violates: directory '/proc' is not writable";
  auto resume = [&](std::string name, SweepFile kind, int status,
                    std::vector<std::string> needles) {
    return Case{std::move(name),
                {{"out.h5.part", sweep_file(kind)}},
                sweep_resume + "{d}/out.h5",
                status,
                std::move(needles),
                "out.h5.part.new"};  // out.h5.part is the case's input: left as it was
  };
  auto check = [&](std::string name, std::string text, int status,
                   std::vector<std::string> needles) {
    return Case{
        std::move(name), {{"r.h5", std::move(text)}}, "check {d}/r.h5", status, std::move(needles)};
  };
  return {
      // integrity, paths, options
      {"resume_part_empty",
       {{"out.h5.part", ""}},
       sweep_resume + "{d}/out.h5",
       kBadInput,
       {"'{d}/out.h5.part' cannot be opened (damaged: it is empty)", "--force starts again"},
       "out.h5.part.new"},
      resume("resume_part_complete_file", SweepFile::complete, kBadCommandLine,
             {"{d}/out.h5.part' is a complete results file", "--force"}),
      resume("resume_part_finite_garbage", SweepFile::part_finite, kBadInput,
             {"{d}/out.h5.part': damaged: " + block0, "--force"}),
      resume("resume_part_nan_in_cell", SweepFile::part_nan, kBadInput,
             {"{d}/out.h5.part': damaged: " + block0, "--force"}),
      resume("resume_part_random_bytes", SweepFile::part_bytes, kBadInput,
             {"{d}/out.h5.part': damaged: " + block0, "--force"}),
      resume("resume_part_truncated", SweepFile::part_truncated, kBadInput,
             {"cannot resume", "{d}/out.h5.part", "--force starts again"}),
      check("check_truncated_file", sweep_file(SweepFile::part_truncated), kBadInput,
            {"check: '{d}/r.h5' is damaged"}),
      resume("resume_part_without_checksums", SweepFile::part_unsummed, kBadCommandLine,
             {"{d}/out.h5.part': it has no block checksums", "earlier drivepop", "--force"}),
      check("check_damaged_complete_file", sweep_file(SweepFile::damaged), kBadInput,
            {"check: '{d}/r.h5' is damaged: " + block0 + " does not match its checksum"}),
      check("check_damaged_part", sweep_file(SweepFile::part_finite), kBadInput,
            {"check: '{d}/r.h5' is damaged: " + block0}),
      check("check_without_checksums", sweep_file(SweepFile::part_unsummed), kBadInput,
            {"check: cannot verify '{d}/r.h5'", "no block checksums"}),
      check("check_empty_file", "", kBadInput,
            {"check: '{d}/r.h5' is damaged: it cannot be opened as HDF5"}),
      check("check_not_hdf5", "k_y,k_psi\n1,2\n", kBadInput,
            {"check: '{d}/r.h5' is damaged: it cannot be opened as HDF5"}),
      {"check_missing_file", {}, "check {d}/none.h5", kBadCommandLine, {"FILE", "none.h5"}},
      {"check_no_file", {}, "check", kBadCommandLine, {"FILE is required"}},
      {"check_two_files", {{"r.h5", ""}}, "check {d}/r.h5 {d}/r.h5", kBadCommandLine, {}},
      {"out_proc_sweep", {}, "sweep -q --n 8 --out /proc/x.h5", kBadCommandLine, {proc}},
      {"out_proc_simulate", {}, "simulate --out /proc/x.h5", kBadCommandLine, {proc}},
      {"out_proc_stability", {}, "stability --n 8 --out /proc/x.h5", kBadCommandLine, {proc}},
      {"out_proc_sensitivity",
       {{"c.toml",
         "[sensitivity]\noutputs = [\"sdlp\"]\ndrivers = [\"k_y\"]\n"
         "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 60\n"
         "high = 100\n"}},
       "sensitivity {d}/c.toml --out /proc/x.h5",
       kBadCommandLine,
       {proc}},
      {"sensitivity_without_out",
       {{"c.toml",
         "[sensitivity]\noutputs = [\"sdlp\"]\ndrivers = [\"k_y\"]\n"
         "[[sensitivity.input]]\nparameter = \"vehicle.speed_ft_per_s\"\nlow = 60\n"
         "high = 100\n"}},
       "sensitivity {d}/c.toml",
       kBadCommandLine,
       {"--out is required"}},
      {"out_proc_reproduce", {}, "reproduce --out /proc/x.h5", kBadCommandLine, {proc}},
      {"out_proc_sample",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --out /proc/x.csv",
       kBadCommandLine,
       {"--out = \"/proc/x.csv\" violates: directory '/proc' is not writable"}},
      {"out_proc_fit",
       {},
       "fit --bootstrap 0 --out /proc/m.toml",
       kBadCommandLine,
       {"--out = \"/proc/m.toml\" violates: directory '/proc' is not writable"}},
      {"out_device_force",
       {},
       "simulate --force --out /dev/null",
       kBadCommandLine,
       {"'/dev/null' is a character device, not a regular file"}},
      {"out_device_sweep_force",
       {},
       "sweep -q --n 8 --force --out /dev/null",
       kBadCommandLine,
       {"'/dev/null' is a character device, not a regular file"}},
      {"fit_shrinkage_intensity_above_one",
       {},
       "fit --shrinkage-intensity 2 --out {d}/m.toml",
       kBadCommandLine,
       {"--shrinkage-intensity: 2 violates 0 <= intensity <= 1"},
       "m.toml"},
      {"fit_ci_level_above_one",
       {},
       "fit --ci-level 1.5 --out {d}/m.toml",
       kBadCommandLine,
       {"--ci-level: 1.5 violates 0 < level < 1"},
       "m.toml"},
      {"fit_families_unknown",
       {},
       "fit --families bogus --out {d}/m.toml",
       kBadCommandLine,
       {"--families: bogus not in {lognormal,gamma,"},
       "m.toml"},
      {"fit_copula_unknown",
       {},
       "fit --copula t --out {d}/m.toml",
       kBadCommandLine,
       {"--copula: t not in {gaussian,independence}"},
       "m.toml"},
      {"fit_shrinkage_unknown",
       {},
       "fit --shrinkage most --out {d}/m.toml",
       kBadCommandLine,
       {"--shrinkage: most not in {schafer_strimmer,loo_cv,fixed}"},
       "m.toml"},
      {"fit_bootstrap_negative",
       {},
       "fit --bootstrap -1 --out {d}/m.toml",
       kBadCommandLine,
       {"--bootstrap: -1 violates >= 0"},
       "m.toml"},
      {"fit_force_unknown_family",
       {},
       "fit --force k_y=bogus --out {d}/m.toml",
       kBadCommandLine,
       {"--force: 'k_y=bogus': family bogus not in {lognormal,gamma,"},
       "m.toml"},
      {"fit_exists_names_overwrite",
       {{"m.toml", "kept\n"}},
       "fit --bootstrap 0 --out {d}/m.toml",
       kBadCommandLine,
       {"the file exists (pass --overwrite to replace it)"},
       "m2.toml"},
      {"sample_method_unknown",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --method bogus --out {d}/out.csv",
       kBadCommandLine,
       {"--method: bogus not in {mc,lhs,sobol}"},
       "out.csv"},
      {"sample_n_negative",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --n -5 --out {d}/out.csv",
       kBadCommandLine,
       {"--n: -5 violates > 0 (a whole number)"},
       "out.csv"},
      {"sample_populations_negative",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --populations -1 --out {d}/out.csv",
       kBadCommandLine,
       {"--populations: -1 violates >= 0"},
       "out.csv"},
      {"sample_max_attempts_zero",
       {{"m.toml", model_text()}},
       "sample --model {d}/m.toml --max-attempts 0 --out {d}/out.csv",
       kBadCommandLine,
       {"--max-attempts: 0 violates > 0"},
       "out.csv"},
      {"calibrate_mc_evaluations_negative",
       {},
       "calibrate --mc-evaluations -1",
       kBadCommandLine,
       {"--mc-evaluations: -1 violates >= 0 (a whole number)"}},
      // papercuts: simulate runs one vehicle and writes only with --out; a refused --resume is
      // the only line even without -q (the header comes once the output is accepted)
      {"simulate_sweep_axis",
       {{"c.toml",
         "seed = 4\n\n[[sweep.axis]]\nparameter = \"vehicle.gain_scale\"\n"
         "values = [0.001, 0.002]\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"{d}/c.toml:3: sweep.axis does nothing in `drivepop simulate`",
        "(it runs one vehicle; use `drivepop sweep`)"}},
      {"simulate_sweep_axis_without_out",
       {{"c.toml", "[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\nvalues = [60.0]\n"}},
       "simulate --config {d}/c.toml",
       kBadInput,
       {"{d}/c.toml:1: sweep.axis does nothing in `drivepop simulate`"}},
      {"simulate_sweep_combine",
       {{"c.toml", "[sweep]\ncombine = \"zip\"\n"}},
       "simulate --config {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"{d}/c.toml:2: sweep.combine does nothing in `drivepop simulate`"}},
      {"simulate_history_without_out",
       {},
       "simulate --history",
       kBadCommandLine,
       {"--history requires --out"}},
      {"simulate_force_without_out",
       {},
       "simulate --force",
       kBadCommandLine,
       {"--force requires --out"}},
      {"sweep_resume_nothing_not_quiet",
       {},
       "sweep --n 8 --replicates 1 --duration 20 --resume --out {d}/out.h5",
       kBadCommandLine,
       {"--out: nothing to resume: no '{d}/out.h5.part'"},
       "out.h5"},
      {"reproduce_corner_huge",
       {},
       "reproduce --gust-corner-max 1e300 --out {d}/out.h5",
       kBadCommandLine,
       {"--gust-corner-max = 1e300 violates 0.2 <= corner <= 1000 rad/s"}},
      // end of papercuts
      // stops, sizes: refused from the parsed study before the variants are expanded.
      {"sweep_variants_1e9",
       {{"c.toml", axes_study(3, 1000)}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep: 1000000000 variants x ", "memory pre-flight", "GiB"},
       "out.h5",
       4096},
      {"sweep_variants_1e18",
       {{"c.toml", axes_study(6, 1000)}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep: 1000000000000000000 variants x ", "memory pre-flight", "GiB"},
       "out.h5",
       4096},
      {"sweep_variants_beyond_2_64",
       {{"c.toml", axes_study(7, 1000)}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"{d}/c.toml", "sweep.axis 'gust.ms_deg2' violates the size pre-flight",
        "more than 2^64 variants"},
       "out.h5",
       4096},
      {"stability_variants_beyond_2_64",
       {{"c.toml", axes_study(7, 1000)}},
       "stability {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"{d}/c.toml:", "sweep.axis 'gust.ms_deg2' violates the size pre-flight",
        "more than 2^64 variants"},
       "out.h5",
       4096},
      {"sweep_runs_1e9",
       {{"c.toml", "[population]\nn = 1000\n[simulation]\nreplicates = 1000000\n"}},
       "sweep -q {d}/c.toml --out {d}/out.h5",
       kBadInput,
       {"sweep: 1 variants x 1000 drivers x 1000000 replicates", "pre-flight", "GiB"},
       "out.h5",
       4096},
      {"sweep_runs_1e9_replicates_option",
       {},
       "sweep -q --n 1000 --replicates 1000000 --out {d}/out.h5",
       kBadInput,
       {"x 1000 drivers x 1000000 replicates", "pre-flight", "GiB"},
       "out.h5",
       4096},
      // end of stops, sizes
  };
}

// AddressSanitizer reserves terabytes of shadow address space as the binary starts, so under an
// address-space limit the sanitized binary (this build's) dies before main(): there the cases
// run without the limit (the pre-flight refuses before allocating either way, and a huge
// allocation that got through would end in ASan's own loud refusal, failing the case).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

// drivepop with args under an address-space limit of mib MiB (the shell's ulimit -v, then
// exec: a signal that kills the binary still reaches the status).
Result run_limited(const std::string& args, long mib) {
  const std::string cmd = "ulimit -v " + std::to_string(mib * 1024) + " && exec " +
                          std::string(DRIVEPOP_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, "popen failed", false};
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  return drivepop::test::decode_wait_status(pclose(p), std::move(out));
}

std::string expand(std::string s, const fs::path& d) {
  return replace_all(std::move(s), "{d}", d.string());
}

std::vector<Case> all_cases() {
  std::vector<Case> all;
  for (auto part : {config_cases(), driver_csv_cases(), subject_csv_cases(), model_file_cases(),
                    option_cases(), integrity_path_option_cases()})
    for (auto& c : part) all.push_back(std::move(c));
  return all;
}

}  // namespace

TEST(MalformedInput, AtLeastOneHundredTwentyDistinctCases) {
  const auto cases = all_cases();
  std::set<std::string> names;
  for (const auto& c : cases) EXPECT_TRUE(names.insert(c.name).second) << "duplicate " << c.name;
  EXPECT_GE(names.size(), 120u);  // 175 now
}

TEST(MalformedInput, EachIsRefusedByNameWithItsStatusAndNoOutput) {
  ASSERT_EQ(model_text().rfind("fit failed", 0), std::string::npos) << model_text();
  const fs::path root =
      fs::temp_directory_path() / ("drivepop_malformed_" + std::to_string(::getpid()));
  fs::remove_all(root);
  for (const auto& c : all_cases()) {
    SCOPED_TRACE(c.name);
    const fs::path d = root / c.name;
    fs::create_directories(d);
    for (const auto& [name, text] : c.files) {
      fs::create_directories((d / name).parent_path());
      std::ofstream(d / name, std::ios::binary) << text;
    }
    const Result r = c.memory_limit_mib > 0 && !kAddressSanitizer
                         ? run_limited(expand(c.args, d), c.memory_limit_mib)
                         : run(expand(c.args, d));
    EXPECT_FALSE(r.signalled) << r.out;
    EXPECT_EQ(r.status, c.status) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_EQ(r.out.rfind("drivepop: error: ", 0), 0u) << r.out;
    for (const auto& n : c.needles)
      EXPECT_NE(r.out.find(expand(n, d)), std::string::npos)
          << "want: " << expand(n, d) << "\ngot:  " << r.out;
    // Nothing left behind: only the case's own inputs remain in its folder.
    EXPECT_FALSE(fs::exists(d / c.out)) << c.out;
    EXPECT_FALSE(fs::exists(d / (c.out + ".part")));
    std::size_t files = 0;
    for (const auto& e : fs::recursive_directory_iterator(d)) files += e.is_regular_file();
    EXPECT_EQ(files, c.files.size());
    // Inputs are never modified.
    for (const auto& [name, text] : c.files) EXPECT_EQ(slurp(d / name), text) << name;
  }
  fs::remove_all(root);
}
