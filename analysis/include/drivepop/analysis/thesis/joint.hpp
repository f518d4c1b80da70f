#pragma once
// Joint calibration on Tables 3 and 5 (docs/science/calibration.md section 5):
// the thesis vehicle's gain_scale and the gust's intensity and corner by least squares on the
// logarithms of up to 60 values, Table 3's Phase-1 linear models (Table 2's gains, continuous
// Lyapunov equation, as calibrate()) and Table 5's Phase-2 threshold models (Table 4's
// parameters, tau = 0.5 s) run in the same environment. The threshold models' mean squares come
// from Monte Carlo with common random numbers (the same RunKeys at every evaluation, so the
// objective is a fixed function of theta) or from the statistical linearisation of the gates
// with Gaussian closure (engine/quasilinear.hpp), the fast approximation used for the grid and
// the first descent.

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "drivepop/analysis/thesis/thesis.hpp"

namespace drivepop::analysis::thesis {

enum class Table5Method { quasi_linear, monte_carlo };
const char* to_string(Table5Method m);

// Which of the 60 values enter. Table 5 repeats numbers (docs/science/calibration.md): model 10's
// steering and yaw equal Table 3's model 10 (only its lateral position differs, though Table 4
// gives it a drift y_m that must change its steering), and models 3 and 9 share their low-pass
// steering (0.1821) and yaw (0.1514) to four digits although Table 4 gives them different k_psi,
// ms_delta_h and ms_y_m. drop_suspect_copies leaves out model 10's low-pass and yaw and model 9's
// low-pass and yaw (the later row of each pair: 4 values).
struct JointSelection {
  bool table3 = true;
  bool table5 = true;
  bool drop_suspect_copies = false;
};

struct JointOptions {
  LowPassReading reading = LowPassReading::delta_l;
  // The gust's spectrum and entry (the fitted corner is the spectrum's w; the intensity is
  // ms / w in the entry's unit times s/rad).
  engine::GustSpectrum spectrum = engine::GustSpectrum::kFirstOrder;
  engine::GustEntry entry = engine::GustEntry::kSteering;
  JointSelection selection{};
  // Table 5 by Monte Carlo: 8 replicates of 250 s after 50 s per model at dt = 0.01 s, double
  // state (the objective's finite differences and the CRN smoothness do not depend on the SIMD
  // path's float rounding; a fit is still a few seconds).
  McOptions mc{{}, 8, 1975};
  // The grid, bounds and Nelder-Mead settings of the quasi-linear search (a coarser grid than
  // calibrate()'s: a quasi-linear evaluation of the 20 loops costs ~30 ms; the profile fields
  // are unused, the joint profile is profile_corners). The intensity grid is in steering terms
  // (deg^2 s/rad); for another entry calibrate_joint scales it by entry_intensity_scale().
  CalibrationOptions search{
      {5e-4, 1e-3, 2e-3}, {0.03, 0.1, 0.3}, {0.3, 3.0, 30.0}, 30.0, 2, 400, 1e-9, {}, {}};
  // Nelder-Mead evaluations of the Monte Carlo refinement from the quasi-linear optimum
  // (0: the fit stays quasi-linear).
  std::size_t mc_evaluations = 150;
  std::vector<double> profile_corners = {0.3, 1.0, 3.0, 10.0, 30.0};
  // Evaluations per profile point (2-parameter Nelder-Mead) under Monte Carlo.
  std::size_t profile_mc_evaluations = 60;
};

// The residual vector: 60 entries, Table 3 model-major (low-pass, lat, yaw), then Table 5
// model-major; NaN where the value is not selected or the loop is unstable.
inline constexpr std::size_t kJointValues = 60;
std::array<bool, kJointValues> joint_mask(const JointSelection& s);

// Sum of squared log errors over the selected values; an unstable Phase-1 loop, a quasi-linear
// loop without a fixed point or a diverged Monte Carlo run costs kUnstablePenalty (times
// a growing factor), never an exception.
double joint_objective(const CalibrationParams& p, const ThesisData& data, const JointOptions& opt,
                       Table5Method method, std::vector<double>* residuals = nullptr);

struct JointFit {
  JointOptions options;
  Table5Method method = Table5Method::quasi_linear;  // of the reported optimum
  bool fixed = false;  // evaluate_joint: parameters given, not fitted (no s.e., no profile)
  CalibrationParams params{};
  double objective = 0.0;
  std::size_t n_values = 0;       // selected values
  double rms_log_error = 0.0;     // over the selected values
  double rms_table3 = 0.0;        // over Table 3's selected values (NaN if none)
  double rms_table5 = 0.0;        // over Table 5's selected values (NaN if none)
  std::vector<double> residuals;  // 60, as joint_objective
  // The Monte Carlo noise floor at the optimum (joint_noise_floor): the rms log error a model
  // exactly right would leave on single 250 s measurements such as the thesis's.
  double noise_floor = 0.0;
  bool corner_at_bound = false;
  Identification identification;            // Gauss-Newton at the optimum, as calibrate()
  std::vector<ProfilePoint> profile;        // rms log error over the corner, others re-optimised
  CalibrationParams quasi_linear_params{};  // the quasi-linear optimum (start of the MC descent)
  double quasi_linear_rms = 0.0;
  std::size_t evaluations = 0;
  double seconds = 0.0;
};

JointFit calibrate_joint(const ThesisData& data, const JointOptions& opt = {});

// The same report at given parameters, without a search: residuals, rms per table and the noise
// floor under `method` (p's gust shape is used; opt's spectrum and entry are not).
JointFit evaluate_joint(const ThesisData& data, const CalibrationParams& p, const JointOptions& opt,
                        Table5Method method = Table5Method::monte_carlo);

// The rms over the selected values of the standard deviation of ln(MS) of one run (opt.mc.sim's
// window, 250 s) of each model at p, from `replicates` Monte Carlo runs per model (RunKey
// variant 15, other random numbers than the fit's). The thesis's tables are single runs of the
// analog computer, so a fit cannot be expected to go below this.
double joint_noise_floor(const CalibrationParams& p, const ThesisData& data,
                         const JointOptions& opt, std::size_t replicates = 32);

// The factor that turns a steering gust's intensity into one of similar effect at another entry:
// g^2 with g = K a / c, the thesis vehicle's steady lateral acceleration per degree of steering
// (eq. 27 at the given gain_scale), for a lateral force; g^2 / w_l^2 for a side slip, w_l =
// 1.5 rad/s the middle of the loop's band (make-work 1-2.5 rad/s). 1 at the steering.
double entry_intensity_scale(engine::GustEntry entry, double gain_scale);

// Phase 2 of the pipeline (fit_phase2 with Table 2's gains) at the fit's parameters, matching
// the fit's reading of the low-pass column; Phase2Subject::matched is the thesis pipeline's
// matching rule (the target bracketed by the threshold scan).
std::vector<Phase2Subject> phase2_at(const ThesisData& data, const JointFit& fit,
                                     Phase2Options opt = {});

// Markdown: one row per fit (reading, tables, copies, method, parameters with s.e., rms log
// error per table, corner profile, Phase-2 matches when given: phase2[i] empty = not run), then
// the residuals of each fit, value by value.
std::string joint_report_markdown(const ThesisData& data, const std::vector<JointFit>& fits,
                                  const std::vector<std::vector<Phase2Subject>>& phase2);

}  // namespace drivepop::analysis::thesis
