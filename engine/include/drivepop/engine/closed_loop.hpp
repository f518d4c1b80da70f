#pragma once
// The closed driver-vehicle loop as one augmented linear system with three held inputs, the
// driver's un-lagged correction delta_L0 (gated, computed at every sample), a deterministic
// gust and the curvature of the course's path (Vehicle::B_path). Random processes are white noise
// through filters inside the same system, so the whole linear part is discretised exactly
// (zero-order hold; noise covariance by Van Loan).
//
// State layout: [ vehicle (nv) | delta_L | make-work (2) | y_m | gust | steering low-pass ], and
// a second gust state after the low-pass when the gust's spectrum is of second order.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/driver.hpp"
#include "drivepop/engine/parameter_error.hpp"
#include "drivepop/engine/vehicle.hpp"

namespace drivepop::engine {

// The settings' names: to_string, and parse_* for a caller that takes the names (the command
// line's options), refusing an unknown name as "unknown <setting> \"<name>\" (known: ...)".
// The configuration reads these settings as enums itself and names its key in its refusals.
enum class GustKind { kNone, kNoise, kStep, kSine };
GustKind parse_gust_kind(const std::string& s);  // "none" | "noise" | "step" | "sine"
const char* to_string(GustKind k);

// The noise gust's spectrum: white noise through a first-order low-pass w/(s + w), a
// second-order low-pass w^2/(s^2 + 2 zeta w s + w^2) or a band-pass
// 2 zeta w s/(s^2 + 2 zeta w s + w^2) (unit gain at w), w = corner_rad_per_s, zeta = damping.
enum class GustSpectrum { kFirstOrder, kSecondOrder, kBandPass };
GustSpectrum parse_gust_spectrum(const std::string& s);  // "first_order" | "second_order" | ...
const char* to_string(GustSpectrum s);

// Where the noise gust n enters the vehicle (Vehicle::B, B_force, B_slip):
//   kSteering      n is an equivalent steering (deg) added to the driver's, D = delta + n (eq. 9);
//   kLateralForce  n is a lateral acceleration (ft/s^2) at the centre of gravity;
//   kSideSlip      n is a lateral velocity (ft/s) of the path that does not turn the vehicle.
// A deterministic gust (step, sine) always enters at the steering (deg).
enum class GustEntry { kSteering, kLateralForce, kSideSlip };
GustEntry parse_gust_entry(const std::string& s);  // "steering" | "lateral_force" | "side_slip"
const char* to_string(GustEntry e);
const char* unit(GustEntry e);     // of n: "deg", "ft/s^2", "ft/s"
const char* ms_unit(GustEntry e);  // "deg^2", "ft^2/s^4", "ft^2/s^2"

// Lateral gust n, added at the vehicle input its entry names.
struct GustSpec {
  GustKind kind = GustKind::kNoise;
  // The defaults are the joint calibration on Tables 3 and 5 (docs/science/calibration.md section
  // 5): a band-pass gust at the steering, centred at 1 rad/s, intensity ms / w_g = 0.339 deg^2
  // s/rad.
  GustSpectrum spectrum = GustSpectrum::kBandPass;  // noise
  GustEntry entry = GustEntry::kSteering;           // noise
  double ms = 0.339;                                // noise: mean square of n in ms_unit(entry)
  double corner_rad_per_s = 1.0;        // noise: the spectrum's w_g (its centre for band-pass)
  double damping = 0.7071067811865476;  // noise, second order and band-pass: zeta
  double step_deg = 0.0;                // step: amplitude
  double step_time_s = 0.0;             // step: onset time
  double sine_amplitude_deg = 0.0;
  double sine_freq_rad_per_s = 1.0;
};

// Make-work delta_H: band-pass beta s / (s^2 + beta s + w0^2), w0 = sqrt(low high),
// beta = high - low; scaled to the driver's ms_delta_h.
struct MakeWorkSpec {
  double low_rad_per_s = 1.0;
  double high_rad_per_s = 2.5;
};

// Reference drift y_m: first-order low-pass, scaled to the driver's ms_y_m.
struct DriftSpec {
  double corner_rad_per_s = 0.1;
};

// Anticipatory steering (Donges' guidance level in its simplest form, docs/science/model.md):
// a curvature feed-forward delta_ff(t) = gain * G_kappa * kappa(s(t) + u preview_s), added to the
// driver's gated correction delta_L0 before the hold (so through the driver's lag tau), with
// G_kappa = steady_steering_per_curvature(vehicle) and kappa the path's mean curvature over the
// step previewed preview_s ahead (rounded to whole steps). gain = 0 (the default) is the thesis's
// compensatory driver bit for bit: the loop then computes nothing of it. The same for every lane
// of a batch (a per-step array like the path's curvature).
struct Anticipation {
  double gain = 0.0;       // g_ff, dimensionless (1: the vehicle's own steady-state steering)
  double preview_s = 1.0;  // T_p, s (no effect while gain = 0)
};

struct Environment {
  GustSpec gust;
  MakeWorkSpec make_work;
  DriftSpec drift;
  // The road the driver follows from the start of the measurement window (t = warmup_s); the
  // warm-up is a straight lead-in, and past the course's end the road is straight. Null: a
  // straight road throughout.
  std::shared_ptr<const Course> course;
  Anticipation anticipation;
};

// A course whose path curves somewhere (a segment with a non-zero curvature): the loops on it
// take the path input. A null course, or one of lines only (cone lanes or not), does not.
bool curves(const std::shared_ptr<const Course>& course);

// State precision of the batched kernel: kFloat runs the state and matrices in float (twice the
// SIMD lanes) with the measures' sums in double; the scalar reference kernel is double only.
enum class Precision { kDouble, kFloat };
Precision parse_precision(const std::string& s);  // "double" | "float"
const char* to_string(Precision p);

struct SimulationOptions {
  double dt_s = 0.01;
  double warmup_s = 50.0;
  double duration_s = 250.0;                 // measurement window T
  double divergence_bound_ft = 100.0;        // |y| beyond this flags the run as diverged
  double lane_margin_ft = 3.0;               // |y| > margin counts as out of lane
  double lane_width_ft = 12.0;               // lane width (US freeway lane): TLC, departures
  double vehicle_width_ft = 6.0;             // vehicle width (passenger car): TLC, departures
  double reversal_gap_deg = 0.5;             // steering reversal gap (SRR)
  double reversal_lowpass_hz = 0.6;          // SRR pre-filter cut-off (J2944: 0.6 Hz)
  Precision precision = Precision::kDouble;  // simulation.precision
};

// Each throws ParameterError (parameter_error.hpp) naming the field, its value and the rule.
void validate(const Environment& env);
// The noise gust's entry on this vehicle (Vehicle::B_force, B_slip): Field::kGustEntry if the
// vehicle cannot take it.
void validate(const Vehicle& vehicle, const GustSpec& gust);
void validate(const SimulationOptions& opt);

// Stationary mean squares of the threshold-free (linear) loop under the random processes.
struct StationaryMoments {
  double ms_steer, ms_steer_lp, ms_steer_hp, ms_delta_l, ms_delta_h, ms_lat, ms_yaw;
};

class ClosedLoop {
 public:
  static constexpr Eigen::Index kMaxStates = 12;
  // States besides the vehicle's: 6, or 7 with a second-order gust spectrum.
  static Eigen::Index loop_states(const GustSpec& g);

  ClosedLoop(const Vehicle& vehicle, const Driver& driver, const Environment& env,
             const SimulationOptions& opt);

  const Driver& driver() const { return driver_; }
  const Environment& environment() const { return env_; }
  const SimulationOptions& options() const { return opt_; }
  Eigen::Index states() const { return n_; }

  // Indices into the state.
  Eigen::Index vehicle_states() const { return nv_; }
  Eigen::Index i_delta_l() const { return nv_; }
  Eigen::Index i_make_work() const { return nv_ + 1; }  // two states
  Eigen::Index i_y_m() const { return nv_ + 3; }
  Eigen::Index i_gust() const { return nv_ + 4; }  // the gust's (first) filter state
  Eigen::Index i_low_pass() const { return nv_ + 5; }
  Eigen::Index gust_states() const { return n_ - nv_ - 5; }  // 1, or 2 (the second at nv + 6)

  // Continuous system x' = A x + Bu [delta_L0; n_det; kappa] + noise of spectral density Q, with
  // kappa the path's curvature (1/ft): Bu's column 2 is the vehicle's B_path when the course
  // curves (has_path()), else zero.
  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::MatrixXd& Bu() const { return Bu_; }
  bool has_path() const { return has_path_; }
  double speed_ft_per_s() const { return speed_ft_per_s_; }  // the vehicle's, along the path
  // The anticipation's gain * G_kappa (deg per 1/ft), 0 unless the gain is non-zero and the course
  // curves; its preview in whole steps (llround(preview_s / dt)).
  double feedforward_per_curvature() const { return ff_per_kappa_; }
  std::int64_t preview_steps() const { return preview_steps_; }
  const Eigen::MatrixXd& Q() const { return Q_; }
  // Exact discretisation over dt: x+ = Ad x + Bd u + L xi, xi ~ N(0, I_5). (Bd's column 2 is
  // discretised on its own: Ad and the first two columns are the same bits with or without a
  // course.)
  const Eigen::MatrixXd& Ad() const { return Ad_; }
  const Eigen::MatrixXd& Bd() const { return Bd_; }
  // Discrete noise covariance over dt: exact (Van Loan), and the one the steppers realise,
  // Qd = L L^T with L truncated per source (below). The truncated Qd is the exact reference
  // of the simulated loop; docs/performance.md gives what the truncation costs.
  const Eigen::MatrixXd& Qd_full() const { return Qd_full_; }
  const Eigen::MatrixXd& Qd() const { return Qd_; }
  // The noise is a sum over sources with unit mean square, Qd_full = ms_delta_h Qd_mw +
  // ms_y_m Qd_drift + ms_gust Qd_gust; each unit covariance is factored by its dominant
  // eigenvectors (make-work 2 columns, drift 1: exactly rank 1, gust 2). They depend on the
  // driver only through tau, so drivers sharing tau share them (the batched kernel's batch).
  struct NoiseFactors {
    Eigen::MatrixXd make_work, drift, gust;  // n x 2, n x 1, n x 2, unit mean square
    Eigen::Matrix2d initial_make_work;       // lower factor of the unit stationary covariance
    Eigen::MatrixXd initial_gust;  // n x gust_states(): factor of the gust filter's unit one
  };
  static constexpr Eigen::Index kNoiseNormals = 5;
  const NoiseFactors& unit_noise() const { return unit_; }
  double ms_gust() const { return ms_gust_; }  // 0 unless the gust is noise
  // L = [sqrt(ms_delta_h) F_mw | sqrt(ms_y_m) F_drift | sqrt(ms_gust) F_gust], n x 5.
  const Eigen::MatrixXd& L() const { return L_; }
  // Factor of the stationary covariance of the noise-filter states (initial draw),
  // n x (3 + gust_states()): columns make-work (2), drift, gust (1 or 2), each source scaled by
  // the square root of its mean square.
  const Eigen::MatrixXd& L0() const { return L0_; }

  // Output rows over the full state.
  const Eigen::RowVectorXd& c_lat() const { return c_lat_; }
  const Eigen::RowVectorXd& c_yaw() const { return c_yaw_; }
  const Eigen::RowVectorXd& c_error() const { return c_err_; }  // e = y - y_m
  const Eigen::RowVectorXd& c_delta_h() const { return c_dh_; }
  const Eigen::RowVectorXd& c_delta_l() const { return c_dl_; }
  const Eigen::RowVectorXd& c_steer() const { return c_steer_; }  // delta = delta_H + delta_L
  const Eigen::RowVectorXd& c_steer_lp() const { return c_lp_; }
  const Eigen::RowVectorXd& c_gust() const { return c_gust_; }  // the noise gust n

  // Deterministic gust at time t (deg).
  double deterministic_gust(double t) const;

  // delta_L0 = K x for the threshold-free driver (y0 = psi0 = 0).
  Eigen::RowVectorXd linear_feedback() const;
  // Threshold-free closed loop: continuous A + Bu_0 K, sampled Ad + Bd_0 K.
  Eigen::MatrixXd linear_closed_loop_continuous() const;
  Eigen::MatrixXd linear_closed_loop_discrete() const;
  // Stationary mean squares of the threshold-free loop (random processes only): from the
  // continuous Lyapunov equation, or the discrete one of the sampled loop (exact reference for
  // the stepper). Throw std::domain_error if the loop is not stable.
  StationaryMoments stationary_continuous() const;
  StationaryMoments stationary_discrete() const;
  StationaryMoments moments_from_covariance(const Eigen::MatrixXd& P) const;

 private:
  // The constructor's steps: the output rows (make-work's beta), then, after the continuous
  // matrices, the per-source noise factors and the initial state's factor (the gust filter's
  // input index, unit density and initial factor; make-work's beta, the drift's corner).
  void set_output_rows(const Vehicle& vehicle, double beta);
  // Ad and Bd by the zero-order hold (the path's column on its own, when the course curves).
  void discretize(const Vehicle& vehicle, const Environment& env);
  void factor_noise(Eigen::Index gust_input, double gust_density,
                    const Eigen::MatrixXd& gust_initial, double beta, double wd);

  Driver driver_;
  Environment env_;
  SimulationOptions opt_;
  Eigen::Index nv_ = 0, n_ = 0;
  double ms_gust_ = 0.0, speed_ft_per_s_ = 0.0, ff_per_kappa_ = 0.0;
  std::int64_t preview_steps_ = 0;
  bool has_path_ = false;
  NoiseFactors unit_;
  Eigen::MatrixXd A_, Bu_, Q_, Ad_, Bd_, Qd_full_, Qd_, L_, L0_;
  Eigen::RowVectorXd c_lat_, c_yaw_, c_err_, c_dh_, c_dl_, c_steer_, c_lp_, c_gust_;
};

}  // namespace drivepop::engine
