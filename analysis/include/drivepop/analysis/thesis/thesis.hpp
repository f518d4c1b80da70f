#pragma once
// The thesis pipeline of Carson (1975), automated (docs/science/model.md,
// docs/science/calibration.md):
//   1. gain estimation (eqs. 12-13) from Table 1 -> Table 2;
//   2. calibration of what the thesis left unspecified (the vehicle's gain_scale, the gust's
//      intensity and corner, the corner bounded above) by least squares on the logarithms of
//      Table 3's 30 Phase-1 values, with the stationary (Lyapunov) covariance in the inner loop
//      and a Monte Carlo check (docs/science/calibration.md);
//   3. Phase 2: thresholds y0, psi0 (gains raised by H(R), eq. 26) so that the model's MS
//      delta_L matches the subject's low-pass MS, then MS y_m from eq. 30, by Monte Carlo;
//   4. Table 6: regression slope, correlation and paired t-tests of model vs subject RMS.
// reproduce() runs all of it; write_reproduction() writes the HDF5 file of
// docs/guide/results-format.md
// ("drivepop.reproduce", kReproduceFormatVersion below) and report_markdown() the side-by-side
// report.
//
// Units as in the thesis: steering deg^2 (wheel), lateral position ft^2, yaw deg^2, k_y deg/ft,
// k_psi deg/deg, y0 ft, psi0 deg, gust mean square deg^2 (steering-equivalent), corner rad/s.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::analysis::thesis {

inline constexpr std::size_t kSubjects = 10;
inline constexpr std::string_view kReproduceFormat = "drivepop.reproduce";
inline constexpr std::int64_t kReproduceFormatVersion = 2;

// One row of Tables 1, 3 or 5. For subjects, ms_low/ms_high are the 1/(1+s) low-pass and the
// high-pass parts of the steering; for models, ms_low is MS(delta_L) and ms_high MS(delta_H).
// Table 5 has no high-pass column (NaN).
struct MeanSquareRow {
  double ms_steer;  // deg^2
  double ms_low;    // deg^2
  double ms_high;   // deg^2
  double ms_lat;    // ft^2
  double ms_yaw;    // deg^2
};

struct Gains {
  double k_y;    // deg/ft
  double k_psi;  // deg/deg
};

// The thesis's tables, from the copies compiled into the library (data/carson1975/).
struct ThesisData {
  std::vector<MeanSquareRow> table1;  // subjects
  std::vector<Gains> table2;
  std::vector<MeanSquareRow> table3;   // Phase-1 models
  std::vector<engine::Driver> table4;  // Phase-2 models
  std::vector<MeanSquareRow> table5;   // Phase-2 models (ms_high NaN)
  std::array<double, 3> table6_b{};    // steer, lat, yaw
  std::array<double, 3> table6_r{};
};
// Throws std::invalid_argument if a table does not have the ten subjects 1..10 in order.
ThesisData load_thesis_data();

// ---- 1. gains (eqs. 12-13) ----------------------------------------------------------------
// k_y = sigma_L / sigma_y, k_psi = sigma_L / sigma_psi with sigma_L the subject's low-pass
// steering (the thesis's Table 2; eqs. 17-18 with the total steering do not reproduce it).
Gains estimate_gains(const MeanSquareRow& subject);
std::vector<Gains> estimate_gains(const std::vector<MeanSquareRow>& subjects);

// ---- 2. calibration -----------------------------------------------------------------------
struct CalibrationParams {
  double gain_scale;             // K = 3.92 u gain_scale (eq. 27), u = 80.67 ft/s
  double gust_ms;                // mean square of the gust n, in engine::ms_unit(gust_entry)
  double gust_corner_rad_per_s;  // its corner (the first-order low-pass's by default)
  // The gust's shape (the engine's defaults: first-order spectrum at the steering, eq. 9).
  engine::GustSpectrum gust_spectrum = engine::GustSpectrum::kFirstOrder;
  engine::GustEntry gust_entry = engine::GustEntry::kSteering;
  // The gust's intensity gust_ms / corner, deg^2 s/rad: its one-sided PSD at low frequency is
  // (2/pi) times this. What Table 3 identifies when the corner is far above the loop's bandwidth.
  double gust_intensity() const { return gust_ms / gust_corner_rad_per_s; }
};

// The thesis vehicle (eq. 27 at 55 mph) with the given gain_scale, and the environment with the
// given noise gust (make-work and drift at the engine's defaults).
engine::Vehicle thesis_vehicle(const CalibrationParams& p);
// The engine's default thesis vehicle and gust (engine::CarsonParams, engine::GustSpec) as
// calibration parameters: the joint fit on Tables 3 and 5 of docs/science/calibration.md section 5
// (band-pass gust at the steering near 1 rad/s, low-pass column read as steer_lp).
CalibrationParams engine_default_params();
// Section 2's fit on Table 3 alone rounded to three digits (gain_scale 9.0e-4, a first-order gust
// of 2.59 deg^2 at its 30 rad/s bound, at the steering): the engine default until the joint
// calibration replaced it, kept so that both results can be reproduced side by side.
CalibrationParams table3_fit_params();
engine::Environment thesis_environment(const CalibrationParams& p);

// The ten Phase-1 models: the given gains, y0 = psi0 = 0, tau = 0.5 s, ms_delta_h = the
// high-pass MS of Table 3 (= Table 1's), ms_y_m = 0.
std::vector<engine::Driver> phase1_drivers(const ThesisData& data, const std::vector<Gains>& gains);

// Sum over the models of the squared log errors of MS delta_L, MS y and MS psi against Table 3
// (30 terms for the ten), from the continuous Lyapunov equation. A loop that is unstable for any
// driver (or parameters out of range) gives kUnstablePenalty + a term growing with the
// instability, never an exception. residuals (if given) receives the log errors, model-major
// (dL, y, psi per model; NaN where unstable).
inline constexpr double kUnstablePenalty = 1e6;
double phase1_objective(const CalibrationParams& p, const std::vector<engine::Driver>& drivers,
                        const std::vector<MeanSquareRow>& table3,
                        std::vector<double>* residuals = nullptr);

// The fit is parameterised by theta = (ln gain_scale, ln gust intensity, ln corner): Table 3
// constrains the gust's low-frequency PSD level far better than its mean square.
inline constexpr std::array<std::string_view, 3> kCalibrationParameters = {
    "gain_scale", "gust_intensity_deg2_s_per_rad", "gust_corner_rad_per_s"};

struct CalibrationOptions {
  // Coarse grid of starting points (log-spaced), the best n_starts refined by Nelder-Mead in
  // theta.
  std::vector<double> grid_gain_scale = {2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3};
  std::vector<double> grid_gust_intensity = {0.003, 0.01, 0.03, 0.1, 0.3, 1.0};  // deg^2 s/rad
  std::vector<double> grid_corner = {0.3, 1.0, 3.0, 10.0, 30.0};                 // rad/s
  // Upper bound of the corner. The fit wants a gust that is white relative to the loop (the
  // objective keeps falling, ever more slowly, as the corner rises: rms log error 0.2146 at
  // 10 rad/s, 0.2142 at 30, 0.2141 at 1000). 30 rad/s is more than ten times every time scale
  // of the loop (the vehicle's resonance sqrt(c) = 2.65 rad/s, the driver's lag 1/tau = 2 rad/s,
  // the make-work band 1-2.5 rad/s) and a tenth of the Nyquist frequency at dt = 0.01 s
  // (314 rad/s). See docs/science/calibration.md.
  double corner_max_rad_per_s = 30.0;
  std::size_t n_starts = 3;
  std::size_t max_evaluations = 2000;  // per Nelder-Mead run
  double tolerance = 1e-10;            // on the spread of objective values over the simplex
  // Profile of the objective: gain_scale and the intensity fixed at optimum x these factors, the
  // corner at these values (rad/s), the other parameters re-optimised. Empty: no profile.
  std::vector<double> profile_factors = {0.5, 0.8, 1.25, 2.0};
  std::vector<double> profile_corners = {0.3, 1.0, 3.0, 10.0};
};

// Identification from the Gauss-Newton curvature of the least-squares problem at the optimum,
// over the free parameters (those not at a bound): cov = s^2 (J'J)^-1, s^2 = SSR / (m - k) with
// m residuals and k free parameters. A parameter at its bound is not identified (free false,
// se_log 0, its corr row and column 0 but for 1 on the diagonal).
struct Identification {
  std::array<bool, 3> free{true, true, true};
  std::array<double, 3> se_log{};               // standard errors of ln(parameter)
  std::array<std::array<double, 3>, 3> corr{};  // their correlation matrix
  std::size_t n_free = 3;
  std::array<double, 3> hessian_eigenvalues{};  // eigenvalues of J'J (ascending), n_free used
  std::array<std::array<double, 3>, 3> hessian_eigenvectors{};  // columns, full theta order
};

struct ProfilePoint {
  std::size_t parameter;  // 0 gain_scale, 1 gust intensity, 2 corner
  double value;           // the fixed value of the parameter
  double rms_log_error;   // with the other two re-optimised
};

struct CalibrationResult {
  CalibrationParams params{};
  double objective = 0.0;         // sum of the squared log errors
  double rms_log_error = 0.0;     // sqrt(objective / number of residuals)
  std::vector<double> residuals;  // log errors, model-major (dL, y, psi)
  std::size_t evaluations = 0;
  bool corner_at_bound = false;  // the optimum's corner is at corner_max_rad_per_s
  // The corner's lower bound: the smallest corner (searched between 0.1 rad/s and the optimum)
  // whose profile stays within the 95 % likelihood-ratio limit, n ln(SSR / SSR_min) <= 3.84.
  double corner_lower_bound_rad_per_s = 0.0;
  Identification identification;
  std::vector<ProfilePoint> profile;
};

CalibrationResult calibrate(const ThesisData& data, const std::vector<Gains>& gains,
                            const CalibrationOptions& opt = {});

// ---- Monte Carlo ----------------------------------------------------------------------------
struct McOptions {
  engine::SimulationOptions sim{};  // dt 0.01 s, warm-up 50 s, window 250 s (the thesis's T)
  std::size_t replicates = 16;
  std::uint64_t seed = 1975;
};

// Means over replicates and their standard errors (sd / sqrt(n)). Diverged runs are counted
// and left out of the means.
struct McMeans {
  double ms_steer = 0, ms_steer_lp = 0, ms_delta_l = 0, ms_lat = 0, ms_yaw = 0;
  double se_steer = 0, se_steer_lp = 0, se_delta_l = 0, se_lat = 0, se_yaw = 0;
  std::size_t runs = 0, diverged = 0;
};

// Runs opt.replicates replicates of one closed loop with RunKey{opt.seed, variant, subject, r}
// (common random numbers: the same keys for every candidate of a search).
McMeans monte_carlo(const engine::Vehicle& vehicle, const engine::Driver& driver,
                    const engine::Environment& env, const McOptions& opt, std::uint64_t variant,
                    std::uint64_t subject);

// One Monte Carlo of a batch: a driver's opt.replicates replicates under
// RunKey{opt.seed, variant, subject, r}.
struct McRequest {
  engine::Driver driver{};
  std::uint64_t variant = 0, subject = 0;
};
// Several of them on one vehicle and environment, every run in one RunBatch (full SIMD lanes:
// the kernel's lane groups take runs of different drivers): out[i] has the bits
// monte_carlo(vehicle, requests[i].driver, env, opt, requests[i].variant, requests[i].subject)
// gives (a run's bits never depend on its batch). Throws as monte_carlo does.
std::vector<McMeans> monte_carlo(const engine::Vehicle& vehicle, const engine::Environment& env,
                                 const McOptions& opt, std::span<const McRequest> requests);

// What the "low-pass" column of Tables 1, 3 and 5 is read as for a model: MS of the
// lagged correction delta_L (the literal reading of the Phase-2 text; the default, and what the
// Table-3-only calibration uses), or MS of eq. 28's 1/(1+s)-filtered total steering, the way the
// subjects' steering was analysed (ms_steer_lp).
enum class LowPassReading { delta_l, steer_lp };
const char* to_string(LowPassReading r);
LowPassReading parse_low_pass_reading(const std::string& s);  // "delta_l" | "steer_lp"
// The model's measure under that reading.
double low_pass_measure(const engine::StationaryMoments& m, LowPassReading r);
double low_pass_measure(const McMeans& m, LowPassReading r);
double low_pass_measure(const engine::RunMeasures& m, LowPassReading r);

// ---- 3. Phase 2 -----------------------------------------------------------------------------
// How the two thresholds are set:
//  two_targets:  (R_y, R_psi) together, so that the model's low-pass steering and its yaw
//                match the subject's (Table 1), by Newton steps on the Monte Carlo means with
//                common random numbers, the Jacobian and the starting point from the
//                quasi-linear closure (engine/quasilinear.hpp);
//  equal_ratio:  R_y = y0 / sigma_y = R_psi = psi0 / sigma_psi (one relative threshold per
//                driver, low-pass steering alone; yaw left as a check);
//  thesis_ratio: psi0 / y0 as in the thesis's Table 4 for that subject (y0 scanned).
enum class ThresholdRule { two_targets, equal_ratio, thesis_ratio };
const char* to_string(ThresholdRule r);
ThresholdRule parse_threshold_rule(const std::string& s);  // the names above

// Where eq. 30's drift enters:
//  fixed_point:  inside the search: MS(y_m) += MS_subject(y) - MS_model(y) (eq. 30 applied to
//                the model with its current drift) and the thresholds searched again with it,
//                until MS y is the subject's within twice its Monte Carlo error;
//  after_search: once, after a search without drift (the former procedure, for comparison).
enum class DriftMode { fixed_point, after_search };
const char* to_string(DriftMode m);
DriftMode parse_drift_mode(const std::string& s);

struct Phase2Options {
  // equal_ratio by default: two_targets cannot use the yaw in the default environment (no
  // threshold pair lowers it to Table 1's, and the low-pass steering and the yaw respond to the
  // two thresholds almost in proportion; docs/science/calibration.md section 3).
  ThresholdRule rule = ThresholdRule::equal_ratio;
  DriftMode drift = DriftMode::fixed_point;
  std::size_t drift_iterations = 8;  // at most, of the fixed point
  std::size_t newton_steps = 10;     // at most, per two-target search
  // The model measure matched to the subject's low-pass MS (and reported as search_ms_delta_l,
  // scan, min_ms_delta_l): MS delta_L (default) or the filtered total steering.
  LowPassReading reading = LowPassReading::delta_l;
  McOptions search{{}, 8, 1975};  // replicates per candidate threshold
  McOptions final{{}, 32, 1975};  // the reported models (other replicate indices)
  // Scan of the search variable (R_y) before the bisection: 0, step, ..., max.
  double scan_step = 0.2;
  double scan_max = 2.0;
  std::size_t bisection_steps = 7;
  // The subjects' searches in lockstep: each runs on its own thread up to its next Monte Carlo,
  // and the candidates of all subjects go into one batch (McBatcher, thesis_batch.hpp; at most
  // the oneTBB thread limit of them computing between batches). false: each subject in turn,
  // one batch per candidate. The results are the same bits either way (tested). The caller's
  // thread waits for the subjects' threads: call fit_phase2 from a plain thread, not from inside
  // a oneTBB task.
  bool lockstep = true;
};

struct Phase2Subject {
  engine::Driver driver{};            // final model (gains raised by H(R), thresholds, MS y_m)
  double sigma_y = 0, sigma_psi = 0;  // of the Phase-1 loop (Lyapunov), ft / deg
  double r_y = 0, r_psi = 0;          // y0 / sigma_y, psi0 / sigma_psi
  double h_y = 1, h_psi = 1;          // H(R) factors applied to Table 2's gains
  double target_ms_delta_l = 0;       // Table 1 low-pass, deg^2
  double target_ms_yaw = 0;           // Table 1 yaw, deg^2 (a target of two_targets only)
  double search_ms_delta_l = 0;       // MS delta_L at the chosen thresholds (search replicates)
  McMeans search;                     // the search's Monte Carlo at the chosen thresholds
  // equal_ratio, thesis_ratio: target bracketed by the scan and bisected; two_targets: the
  // search ended with both the low-pass steering and the yaw within twice their Monte Carlo
  // errors (search replicates) of the targets.
  bool matched = false;
  std::size_t drift_iterations = 0;  // searches run (1 with DriftMode::after_search)
  bool drift_converged = false;      // final MS y within 2 s.e. of the subject's
  // Every candidate evaluated (scan, then bisection): R_y and its MS delta_L (search replicates).
  // Without a bracket the chosen R_y is the one minimising |ln(MS delta_L / target)|.
  std::vector<std::array<double, 2>> scan;
  double min_ms_delta_l = 0;        // smallest MS delta_L over the candidates, deg^2
  double ms_lat_without_drift = 0;  // MC MS y before y_m is added, ft^2
  bool y_m_clipped = false;         // eq. 30 gave a negative MS(y_m): set to 0
  McMeans final;                    // final model, final replicates
};

// The match of one column of Table 5 for one model: ln(model / subject) and the tolerance
// 2 s, s the Monte Carlo standard error of that ln (relative s.e. of the model's mean; for a
// searched column the search's and the final run's combined, sqrt(s_search^2 + s_final^2)).
struct ColumnMatch {
  double ln = 0, tolerance = 0;
  bool matched() const { return std::abs(ln) <= tolerance; }
};
// Columns: steer (total), low (the reading's measure), lat, yaw.
std::array<ColumnMatch, 4> phase2_match(const Phase2Subject& s, const MeanSquareRow& subject,
                                        LowPassReading reading);
std::array<ColumnMatch, 4> model_match(const McMeans& m, const MeanSquareRow& subject,
                                       LowPassReading reading);

std::vector<Phase2Subject> fit_phase2(const ThesisData& data, const std::vector<Gains>& gains,
                                      const CalibrationParams& params,
                                      const Phase2Options& opt = {});

// ---- 4. Table 6 ------------------------------------------------------------------------------
// x = model RMS, y = subject RMS (square roots of the mean squares): slope b_xy = s_xy / s_x^2
// (eq. 31; subject regressed on model: the direction that reproduces the thesis's yaw 0.78),
// the reverse slope s_xy / s_y^2, r (eq. 32), the paired t-test of model - subject (df = n-1,
// two-sided p) and the test of the slope against 0.
struct Comparison {
  double b = 0;          // subject on model (x = model)
  double b_reverse = 0;  // model on subject (x = subject)
  double r = 0;
  double t = 0;                     // paired: mean(model - subject) / (sd / sqrt(n))
  double p = 0;                     // two-sided, Student t with n - 1 degrees of freedom
  double t_slope = 0, p_slope = 0;  // r sqrt(n-2) / sqrt(1-r^2), Student t with n - 2
};
Comparison compare_rms(const std::vector<double>& model_ms, const std::vector<double>& subject_ms);

struct Table6 {
  std::array<Comparison, 3> measures;  // steer (total), lat, yaw
};
Table6 table6(const std::vector<MeanSquareRow>& subjects, const std::vector<double>& model_steer,
              const std::vector<double>& model_lat, const std::vector<double>& model_yaw);
inline constexpr std::array<std::string_view, 3> kTable6Measures = {"steer", "lat", "yaw"};

// ---- the whole pipeline ---------------------------------------------------------------------
// The vehicle and gust in which Phase 1's Monte Carlo, the thesis's Table-4 models and Phase 2
// run, with the reading of the low-pass column that goes with it:
//   engine_default  the engine's defaults (the joint fit on Tables 3 and 5), read as steer_lp;
//   table3_fit      this run's section-2 calibration on Table 3 alone, read as delta_l (the
//                   pipeline before the joint calibration was adopted).
enum class ReproduceEnvironment { engine_default, table3_fit };
const char* to_string(ReproduceEnvironment e);
ReproduceEnvironment parse_reproduce_environment(const std::string& s);  // "default" | "table3"

struct ReproduceOptions {
  std::uint64_t seed = 1975;
  // Sets phase2.reading (steer_lp for engine_default, delta_l for table3_fit) in reproduce().
  ReproduceEnvironment environment = ReproduceEnvironment::engine_default;
  CalibrationOptions calibration{};
  McOptions phase1_mc{{}, 32, 1975};
  Phase2Options phase2{};
};

struct Reproduction {
  ReproduceOptions options;
  ThesisData data;
  std::vector<Gains> gains;  // estimated (Table 2 recomputed)
  CalibrationResult calibration;
  CalibrationParams environment{};  // the vehicle and gust of phase1*, table4_models, phase2
  std::vector<engine::StationaryMoments> phase1;           // continuous Lyapunov
  std::vector<engine::StationaryMoments> phase1_discrete;  // sampled loop at phase1_mc dt
  std::vector<McMeans> phase1_mc;
  // The thesis's own Phase-2 models (Table 4, tau = 0.5 s) run in the environment
  // (phase1_mc's Monte Carlo options): how far Table 5 is from what drivepop makes of Table 4.
  std::vector<McMeans> table4_models;
  std::vector<Phase2Subject> phase2;
  Table6 table6_thesis;             // Table 5's models against Table 1's subjects
  Table6 table6_drivepop;           // drivepop's Phase-2 models against Table 1's subjects
  std::array<double, 4> seconds{};  // calibration, phase-1 MC, phase 2, total
};

// Sets the seeds of all Monte Carlo parts to opt.seed and runs 1-4.
Reproduction reproduce(ReproduceOptions opt = {});

// The side-by-side report (Markdown): each thesis table beside drivepop's numbers.
std::string report_markdown(const Reproduction& r);

// The HDF5 file of docs/guide/results-format.md, written atomically (path.part, then renamed).
void write_reproduction(const std::string& path, const Reproduction& r, const std::string& command);

}  // namespace drivepop::analysis::thesis
