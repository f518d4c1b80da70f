#include "drivepop/engine/closed_loop.hpp"

#include <cmath>
#include <initializer_list>
#include <iterator>
#include <sstream>
#include <utility>

#include "drivepop/engine/linear.hpp"

namespace drivepop::engine {

GustKind parse_gust_kind(const std::string& s) {
  if (s == "none") return GustKind::kNone;
  if (s == "noise") return GustKind::kNoise;
  if (s == "step") return GustKind::kStep;
  if (s == "sine") return GustKind::kSine;
  throw std::invalid_argument("unknown gust kind \"" + s + "\" (known: noise, step, sine, none)");
}

GustSpectrum parse_gust_spectrum(const std::string& s) {
  if (s == "first_order") return GustSpectrum::kFirstOrder;
  if (s == "second_order") return GustSpectrum::kSecondOrder;
  if (s == "band_pass") return GustSpectrum::kBandPass;
  throw std::invalid_argument("unknown gust spectrum \"" + s +
                              "\" (known: first_order, second_order, band_pass)");
}

const char* to_string(GustSpectrum s) {
  switch (s) {
    case GustSpectrum::kFirstOrder:
      return "first_order";
    case GustSpectrum::kSecondOrder:
      return "second_order";
    case GustSpectrum::kBandPass:
      return "band_pass";
  }
  return "?";
}

GustEntry parse_gust_entry(const std::string& s) {
  if (s == "steering") return GustEntry::kSteering;
  if (s == "lateral_force") return GustEntry::kLateralForce;
  if (s == "side_slip") return GustEntry::kSideSlip;
  throw std::invalid_argument("unknown gust entry \"" + s +
                              "\" (known: steering, lateral_force, side_slip)");
}

const char* to_string(GustEntry e) {
  switch (e) {
    case GustEntry::kSteering:
      return "steering";
    case GustEntry::kLateralForce:
      return "lateral_force";
    case GustEntry::kSideSlip:
      return "side_slip";
  }
  return "?";
}

const char* ms_unit(GustEntry e) {
  switch (e) {
    case GustEntry::kLateralForce:
      return "ft^2/s^4";
    case GustEntry::kSideSlip:
      return "ft^2/s^2";
    default:
      return "deg^2";
  }
}

const char* unit(GustEntry e) {
  switch (e) {
    case GustEntry::kLateralForce:
      return "ft/s^2";
    case GustEntry::kSideSlip:
      return "ft/s";
    default:
      return "deg";
  }
}

const char* struct_name(Field f) {
  switch (f) {
    case Field::kGustMs:
    case Field::kGustCornerRadPerS:
    case Field::kGustDamping:
    case Field::kGustStepDeg:
    case Field::kGustStepTimeS:
    case Field::kGustSineAmplitudeDeg:
    case Field::kGustSineFreqRadPerS:
    case Field::kGustEntry:
      return "GustSpec";
    case Field::kMakeWorkLowRadPerS:
    case Field::kMakeWorkHighRadPerS:
      return "MakeWorkSpec";
    case Field::kDriftCornerRadPerS:
      return "DriftSpec";
    case Field::kAnticipationGain:
    case Field::kAnticipationPreviewS:
      return "Anticipation";
    default:
      return "SimulationOptions";
  }
}

const char* member_name(Field f) {
  static constexpr const char* kNames[] = {"ms",
                                           "corner_rad_per_s",
                                           "damping",
                                           "step_deg",
                                           "step_time_s",
                                           "sine_amplitude_deg",
                                           "sine_freq_rad_per_s",
                                           "entry",
                                           "low_rad_per_s",
                                           "high_rad_per_s",
                                           "corner_rad_per_s",
                                           "gain",
                                           "preview_s",
                                           "dt_s",
                                           "warmup_s",
                                           "duration_s",
                                           "divergence_bound_ft",
                                           "lane_margin_ft",
                                           "lane_width_ft",
                                           "vehicle_width_ft",
                                           "reversal_gap_deg",
                                           "reversal_lowpass_hz"};
  static_assert(std::size(kNames) == std::size(kFields));
  return kNames[static_cast<std::size_t>(f)];
}

namespace {

std::string value_text(const ParameterError::Value& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return "\"" + *s + "\"";
  std::ostringstream os;
  os << std::get<double>(v);
  return os.str();
}

// The rule with "{i}" replaced by the name of operands[i].
std::string render(const std::string& rule, const std::vector<Field>& operands,
                   const std::function<std::string(Field)>& name) {
  std::string out;
  for (std::size_t i = 0; i < rule.size(); ++i) {
    const bool operand = rule[i] == '{' && i + 2 < rule.size() && rule[i + 2] == '}' &&
                         rule[i + 1] >= '0' && rule[i + 1] <= '9' &&
                         static_cast<std::size_t>(rule[i + 1] - '0') < operands.size();
    if (!operand) {
      out += rule[i];
      continue;
    }
    out += name(operands[static_cast<std::size_t>(rule[i + 1] - '0')]);
    i += 2;
  }
  return out;
}

std::string engine_name(Field f) {
  return member_name(f);
}

std::string message(Field field, const ParameterError::Value& value, ParameterError::RuleKind kind,
                    const std::string& rule, const std::vector<Field>& operands) {
  return std::string(struct_name(field)) + "::" + member_name(field) + " = " + value_text(value) +
         (kind == ParameterError::RuleKind::kRequirement ? " violates: " : " violates ") +
         render(rule, operands, engine_name);
}

}  // namespace

ParameterError::ParameterError(Field field, Value value, RuleKind kind, std::string rule,
                               std::vector<Field> operands)
    : std::invalid_argument(message(field, value, kind, rule, operands)),
      field_(field),
      value_(std::move(value)),
      kind_(kind),
      rule_(std::move(rule)),
      operands_(std::move(operands)) {}

std::string ParameterError::value_text() const {
  return drivepop::engine::value_text(value_);
}

std::string ParameterError::rule() const {
  return render(rule_, operands_, engine_name);
}

std::string ParameterError::rule(const std::function<std::string(Field)>& name) const {
  return render(rule_, operands_, name);
}

Precision parse_precision(const std::string& s) {
  if (s == "double") return Precision::kDouble;
  if (s == "float") return Precision::kFloat;
  throw std::invalid_argument("unknown precision \"" + s + "\" (known: double, float)");
}

const char* to_string(Precision p) {
  return p == Precision::kFloat ? "float" : "double";
}

const char* to_string(GustKind k) {
  switch (k) {
    case GustKind::kNone:
      return "none";
    case GustKind::kNoise:
      return "noise";
    case GustKind::kStep:
      return "step";
    case GustKind::kSine:
      return "sine";
  }
  return "?";
}

namespace {

using RuleKind = ParameterError::RuleKind;

// Refuses v unless it is finite and ok: rule is a formula on its field ({0}) and the operands
// after it.
void require(Field field, double v, bool ok, const char* rule, std::vector<Field> others = {}) {
  if (std::isfinite(v) && ok) return;
  if (!std::isfinite(v)) throw ParameterError(field, v, RuleKind::kCondition, "finite value");
  others.insert(others.begin(), field);
  throw ParameterError(field, v, RuleKind::kCondition, rule, std::move(others));
}

// Finite parameters can still make a noise filter's coefficients (w^2, 4 zeta w^3, its
// stationary variances) overflow or vanish: then the filter is not representable. Names the
// parameter farthest (in decades) from its default.
struct FilterParameter {
  Field field;
  double value, reference;
};

void require_representable(std::initializer_list<FilterParameter> params,
                           std::initializer_list<double> coefficients, const char* what) {
  bool ok = true;
  for (const double c : coefficients) ok = ok && std::isnormal(c);
  if (ok) return;
  const FilterParameter* worst = params.begin();
  const auto decades = [](const FilterParameter& q) {
    return std::abs(std::log10(q.value / q.reference));
  };
  for (const FilterParameter& q : params)
    if (decades(q) > decades(*worst)) worst = &q;
  throw ParameterError(worst->field, worst->value, RuleKind::kRequirement, what);
}

void validate_representable(const Environment& e) {
  const Environment d;
  const double w = e.gust.corner_rad_per_s, z = e.gust.damping;
  if (e.gust.kind == GustKind::kNoise && e.gust.spectrum != GustSpectrum::kFirstOrder)
    require_representable(
        {{Field::kGustCornerRadPerS, w, d.gust.corner_rad_per_s},
         {Field::kGustDamping, z, d.gust.damping}},
        {w * w, 2.0 * z * w, 4.0 * z * w * w * w, 1.0 / (z * w), 1.0 / (2.0 * z * w * w)},
        "the gust filter's coefficients and stationary variances normal "
        "doubles (w^2, 4 damping w^3, 1 / (2 damping w^2))");
  const double lo = e.make_work.low_rad_per_s, hi = e.make_work.high_rad_per_s;
  const double beta = hi - lo;
  require_representable({{Field::kMakeWorkLowRadPerS, lo, d.make_work.low_rad_per_s},
                         {Field::kMakeWorkHighRadPerS, hi, d.make_work.high_rad_per_s}},
                        {lo * hi, beta, 2.0 / beta, 1.0 / (beta * beta * lo * hi)},
                        "the make-work filter's coefficients and stationary variances normal "
                        "doubles (low high, 1 / (high - low)^2 / (low high))");
}

}  // namespace

void validate(const Environment& e) {
  const GustSpec& g = e.gust;
  require(Field::kGustMs, g.ms, g.ms >= 0, "{0} >= 0");
  require(Field::kGustCornerRadPerS, g.corner_rad_per_s, g.corner_rad_per_s > 0, "{0} > 0");
  require(Field::kGustDamping, g.damping, g.damping > 0, "{0} > 0");
  require(Field::kGustStepDeg, g.step_deg, true, "");
  require(Field::kGustStepTimeS, g.step_time_s, g.step_time_s >= 0, "{0} >= 0");
  require(Field::kGustSineAmplitudeDeg, g.sine_amplitude_deg, true, "");
  require(Field::kGustSineFreqRadPerS, g.sine_freq_rad_per_s, g.sine_freq_rad_per_s >= 0,
          "{0} >= 0");
  const MakeWorkSpec& m = e.make_work;
  require(Field::kMakeWorkLowRadPerS, m.low_rad_per_s, m.low_rad_per_s > 0, "{0} > 0");
  require(Field::kMakeWorkHighRadPerS, m.high_rad_per_s, m.high_rad_per_s > m.low_rad_per_s,
          "{0} > {1}", {Field::kMakeWorkLowRadPerS});
  require(Field::kDriftCornerRadPerS, e.drift.corner_rad_per_s, e.drift.corner_rad_per_s > 0,
          "{0} > 0");
  const Anticipation& a = e.anticipation;
  require(Field::kAnticipationGain, a.gain, true, "");
  require(Field::kAnticipationPreviewS, a.preview_s,
          std::isfinite(a.preview_s) && a.preview_s >= 0 && a.preview_s <= 60.0, "0 <= {0} <= 60");
  validate_representable(e);
}

void validate(const SimulationOptions& o) {
  require(Field::kDtS, o.dt_s, o.dt_s > 0 && o.dt_s <= 1.0, "0 < {0} <= 1");
  require(Field::kWarmupS, o.warmup_s, o.warmup_s >= 0, "{0} >= 0");
  require(Field::kDurationS, o.duration_s, o.duration_s >= o.dt_s, "{0} >= {1}", {Field::kDtS});
  require(Field::kDivergenceBoundFt, o.divergence_bound_ft, o.divergence_bound_ft > 0, "{0} > 0");
  require(Field::kLaneMarginFt, o.lane_margin_ft, o.lane_margin_ft > 0, "{0} > 0");
  require(Field::kReversalGapDeg, o.reversal_gap_deg, o.reversal_gap_deg > 0, "{0} > 0");
  require(Field::kLaneWidthFt, o.lane_width_ft,
          o.lane_width_ft > 0 && std::isfinite(o.lane_width_ft), "0 < {0} < infinity");
  require(Field::kVehicleWidthFt, o.vehicle_width_ft,
          o.vehicle_width_ft > 0 && o.vehicle_width_ft < o.lane_width_ft, "0 < {0} < {1}",
          {Field::kLaneWidthFt});
  require(Field::kReversalLowpassHz, o.reversal_lowpass_hz,
          o.reversal_lowpass_hz > 0 && o.reversal_lowpass_hz < 0.5 / o.dt_s,
          "0 < {0} < 1 / (2 {1}) (Nyquist)", {Field::kDtS});
  const double steps = (o.warmup_s + o.duration_s) / o.dt_s;
  require(Field::kDurationS, o.duration_s, steps < 1e10, "({1} + {0}) / {2} < 1e10 steps",
          {Field::kWarmupS, Field::kDtS});
}

bool curves(const std::shared_ptr<const Course>& course) {
  if (!course) return false;
  for (const CourseSegment& s : course->segments())
    if (s.curvature_start_per_ft != 0.0 || s.curvature_end_per_ft != 0.0) return true;
  return false;
}

Eigen::Index ClosedLoop::loop_states(const GustSpec& g) {
  return g.kind == GustKind::kNoise && g.spectrum != GustSpectrum::kFirstOrder ? 7 : 6;
}

namespace {

// The noise gust's filter over its states (g1 at i_gust, g2 at the last state): the matrix
// block, where the white noise enters, its density for unit mean square of n, the output row
// n = c x and the lower factor of the filter's unit stationary covariance.
struct GustFilter {
  Eigen::Index input;
  double density;
  Eigen::RowVectorXd c;
  Eigen::MatrixXd initial;  // n x gust states
};

GustFilter gust_filter(const GustSpec& g, Eigen::Index ig, Eigen::Index ig2, Eigen::Index n,
                       Eigen::MatrixXd& A) {
  const double w = g.corner_rad_per_s, z = g.damping;
  GustFilter f{ig, 2.0 * w, Eigen::RowVectorXd::Unit(n, ig), Eigen::MatrixXd::Zero(n, 1)};
  if (g.kind != GustKind::kNoise || g.spectrum == GustSpectrum::kFirstOrder) {
    // g' = -w g + xi, var = W / (2 w): W = 2 w for unit mean square.
    A(ig, ig) = -w;
    f.initial(ig, 0) = 1.0;
    return f;
  }
  // g1' = g2, g2' = -w^2 g1 - 2 zeta w g2 + xi: var g1 = W / (4 zeta w^3), var g2 = W / (4 zeta w),
  // uncorrelated. Second order: n = g1; band-pass: n = 2 zeta w g2.
  A(ig, ig2) = 1.0;
  A(ig2, ig) = -w * w;
  A(ig2, ig2) = -2.0 * z * w;
  f.input = ig2;
  f.initial = Eigen::MatrixXd::Zero(n, 2);
  if (g.spectrum == GustSpectrum::kSecondOrder) {
    f.density = 4.0 * z * w * w * w;
    f.initial(ig, 0) = 1.0;
    f.initial(ig2, 1) = w;
  } else {
    f.density = 1.0 / (z * w);
    f.c = 2.0 * z * w * Eigen::RowVectorXd::Unit(n, ig2);
    f.initial(ig, 0) = 1.0 / (2.0 * z * w * w);
    f.initial(ig2, 1) = 1.0 / (2.0 * z * w);
  }
  return f;
}

// The vehicle input of a noise gust entering elsewhere than at the steering.
const Eigen::VectorXd& gust_input(const Vehicle& v, GustEntry e) {
  return e == GustEntry::kLateralForce ? v.B_force() : v.B_slip();
}

}  // namespace

void validate(const Vehicle& vehicle, const GustSpec& gust) {
  if (gust.kind != GustKind::kNoise || gust.entry == GustEntry::kSteering) return;
  if (gust_input(vehicle, gust.entry).size() != vehicle.states())
    throw ParameterError(Field::kGustEntry, to_string(gust.entry), RuleKind::kRequirement,
                         "a vehicle that takes it (the " + vehicle.name() +
                             " vehicle as given does not; eq. 27 needs CarsonParams::a != 0)");
}

ClosedLoop::ClosedLoop(const Vehicle& vehicle, const Driver& driver, const Environment& env,
                       const SimulationOptions& opt)
    : driver_(driver), env_(env), opt_(opt) {
  validate(driver);
  validate(env);
  validate(opt);
  validate(vehicle, env.gust);
  nv_ = vehicle.states();
  n_ = nv_ + loop_states(env.gust);
  if (n_ > kMaxStates)
    throw std::invalid_argument("vehicle has " + std::to_string(nv_) +
                                " states; the stepper supports at most " +
                                std::to_string(kMaxStates - (n_ - nv_)) + " with this gust");
  const Eigen::Index idl = i_delta_l(), imw = i_make_work(), iym = i_y_m(), ig = i_gust(),
                     ilp = i_low_pass();

  // Make-work filter x1' = x2, x2' = -w0^2 x1 - beta x2 + w, delta_H = beta x2.
  const double w0sq = env.make_work.low_rad_per_s * env.make_work.high_rad_per_s;
  const double beta = env.make_work.high_rad_per_s - env.make_work.low_rad_per_s;
  const double wd = env.drift.corner_rad_per_s;
  const double ms_gust = env.gust.kind == GustKind::kNoise ? env.gust.ms : 0.0;

  set_output_rows(vehicle, beta);

  A_ = Eigen::MatrixXd::Zero(n_, n_);
  Bu_ = Eigen::MatrixXd::Zero(n_, 3);
  Q_ = Eigen::MatrixXd::Zero(n_, n_);
  const GustFilter gf = gust_filter(env.gust, ig, n_ - 1, n_, A_);
  c_gust_ = gf.c;
  // Vehicle, driven by D = delta_L + delta_H + n_det at the steering and the noise gust at its
  // entry (at the steering too by default: D = delta + n).
  A_.topLeftCorner(nv_, nv_) = vehicle.A();
  if (env.gust.kind == GustKind::kNoise && env.gust.entry != GustEntry::kSteering) {
    A_.block(0, 0, nv_, n_) += vehicle.B() * c_steer_;
    A_.block(0, 0, nv_, n_) += gust_input(vehicle, env.gust.entry) * c_gust_;
  } else {
    A_.block(0, 0, nv_, n_) += vehicle.B() * (c_steer_ + c_gust_);
  }
  Bu_.block(0, 1, nv_, 1) = vehicle.B();
  // Driver lag: tau delta_L' + delta_L = delta_L0.
  A_(idl, idl) = -1.0 / driver.tau;
  Bu_(idl, 0) = 1.0 / driver.tau;
  // Make-work: stationary var(beta x2) = beta W / 2 -> W = 2 ms / beta.
  A_(imw, imw + 1) = 1.0;
  A_(imw + 1, imw) = -w0sq;
  A_(imw + 1, imw + 1) = -beta;
  Q_(imw + 1, imw + 1) = 2.0 * driver.ms_delta_h / beta;
  // Drift: x' = -w x + xi, var = W / (2 w) -> W = 2 w ms; the gust's filter (above) likewise.
  A_(iym, iym) = -wd;
  Q_(iym, iym) = 2.0 * wd * driver.ms_y_m;
  Q_(gf.input, gf.input) = gf.density * ms_gust;
  // Steering low-pass G(s) = 1/(1+s) of delta (eq. 28).
  A_.row(ilp) += c_steer_;
  A_(ilp, ilp) -= 1.0;

  discretize(vehicle, env);
  Qd_full_ = van_loan_covariance(A_, Q_, opt.dt_s);

  ms_gust_ = ms_gust;
  factor_noise(gf.input, gf.density, gf.initial, beta, wd);
}

void ClosedLoop::discretize(const Vehicle& vehicle, const Environment& env) {
  const Discretized dz = discretize_zoh(A_, Bu_.leftCols(2), opt_.dt_s);
  Ad_ = dz.Ad;
  Bd_ = Eigen::MatrixXd::Zero(n_, 3);
  Bd_.leftCols(2) = dz.Bd;
  speed_ft_per_s_ = vehicle.speed_ft_per_s();
  has_path_ = curves(env.course);
  if (!has_path_) return;
  // The path's curvature, held over each step like the other inputs (its mean over the step).
  if (vehicle.B_path().size() != nv_)
    throw std::invalid_argument("course: the " + vehicle.name() +
                                " vehicle as given cannot follow a curved path (eq. 27 needs "
                                "CarsonParams::a != 0)");
  Bu_.block(0, 2, nv_, 1) = vehicle.B_path();
  Bd_.col(2) = discretize_zoh(A_, Bu_.col(2), opt_.dt_s).Bd;
  if (env.anticipation.gain == 0.0) return;
  ff_per_kappa_ = env.anticipation.gain * steady_steering_per_curvature(vehicle);
  preview_steps_ = std::llround(env.anticipation.preview_s / opt_.dt_s);
}

void ClosedLoop::set_output_rows(const Vehicle& vehicle, double beta) {
  const Eigen::Index idl = i_delta_l(), imw = i_make_work(), iym = i_y_m(), ilp = i_low_pass();
  c_lat_ = Eigen::RowVectorXd::Zero(n_);
  c_lat_.head(nv_) = vehicle.c_lat();
  c_yaw_ = Eigen::RowVectorXd::Zero(n_);
  c_yaw_.head(nv_) = vehicle.c_yaw();
  c_err_ = c_lat_;
  c_err_(iym) -= 1.0;
  c_dh_ = Eigen::RowVectorXd::Zero(n_);
  c_dh_(imw + 1) = beta;
  c_dl_ = Eigen::RowVectorXd::Unit(n_, idl);
  c_steer_ = c_dl_ + c_dh_;
  c_lp_ = Eigen::RowVectorXd::Unit(n_, ilp);
}

void ClosedLoop::factor_noise(Eigen::Index gust_input, double gust_density,
                              const Eigen::MatrixXd& gust_initial, double beta, double wd) {
  const Eigen::Index imw = i_make_work(), iym = i_y_m();
  const double dt = opt_.dt_s;
  // Per-source unit densities (mean square 1) and their truncated factors.
  auto unit = [&](Eigen::Index i, double density, Eigen::Index keep) {
    Eigen::MatrixXd Qu = Eigen::MatrixXd::Zero(n_, n_);
    Qu(i, i) = density;
    return dominant_factor(van_loan_covariance(A_, Qu, dt), keep);
  };
  unit_.make_work = unit(imw + 1, 2.0 / beta, 2);
  unit_.drift = unit(iym, 2.0 * wd, 1);
  unit_.gust = unit(gust_input, gust_density, 2);
  unit_.initial_gust = gust_initial;
  const double s_dh = std::sqrt(driver_.ms_delta_h), s_ym = std::sqrt(driver_.ms_y_m),
               s_g = std::sqrt(ms_gust_);
  L_.resize(n_, kNoiseNormals);
  L_ << s_dh * unit_.make_work, s_ym * unit_.drift, s_g * unit_.gust;
  Qd_ = L_ * L_.transpose();

  // Initial state: noise filters drawn from their stationary law; vehicle, lag, low-pass at rest.
  // Make-work's unit stationary covariance (x1' = x2, x2' = -w0^2 x1 - beta x2 + w, W = 2/beta)
  // and the unit-variance drift and gust (the three filters are uncoupled).
  const Eigen::Matrix2d Amw = A_.block(imw, imw, 2, 2);
  Eigen::Matrix2d Qmw = Eigen::Matrix2d::Zero();
  Qmw(1, 1) = 2.0 / beta;
  const Eigen::MatrixXd Pmw = lyapunov_continuous(Amw, Qmw);
  unit_.initial_make_work = Eigen::LLT<Eigen::Matrix2d>(Eigen::Matrix2d(Pmw)).matrixL();
  L0_ = Eigen::MatrixXd::Zero(n_, 3 + gust_initial.cols());
  L0_.block(imw, 0, 2, 2) = s_dh * unit_.initial_make_work;
  L0_(iym, 2) = s_ym;
  L0_.rightCols(gust_initial.cols()) = s_g * gust_initial;
}

double ClosedLoop::deterministic_gust(double t) const {
  switch (env_.gust.kind) {
    case GustKind::kStep:
      return t >= env_.gust.step_time_s ? env_.gust.step_deg : 0.0;
    case GustKind::kSine:
      return env_.gust.sine_amplitude_deg * std::sin(env_.gust.sine_freq_rad_per_s * t);
    default:
      return 0.0;
  }
}

Eigen::RowVectorXd ClosedLoop::linear_feedback() const {
  return -driver_.k_y * c_err_ - driver_.k_psi * c_yaw_;
}

Eigen::MatrixXd ClosedLoop::linear_closed_loop_continuous() const {
  return A_ + Bu_.col(0) * linear_feedback();
}

Eigen::MatrixXd ClosedLoop::linear_closed_loop_discrete() const {
  return Ad_ + Bd_.col(0) * linear_feedback();
}

StationaryMoments ClosedLoop::moments_from_covariance(const Eigen::MatrixXd& P) const {
  auto ms = [&](const Eigen::RowVectorXd& c) { return (c * P * c.transpose())(0, 0); };
  StationaryMoments m{};
  m.ms_steer = ms(c_steer_);
  m.ms_steer_lp = ms(c_lp_);
  m.ms_steer_hp = ms(c_steer_ - c_lp_);
  m.ms_delta_l = ms(c_dl_);
  m.ms_delta_h = ms(c_dh_);
  m.ms_lat = ms(c_lat_);
  m.ms_yaw = ms(c_yaw_);
  return m;
}

StationaryMoments ClosedLoop::stationary_continuous() const {
  return moments_from_covariance(lyapunov_continuous(linear_closed_loop_continuous(), Q_));
}

StationaryMoments ClosedLoop::stationary_discrete() const {
  return moments_from_covariance(lyapunov_discrete(linear_closed_loop_discrete(), Qd_));
}

}  // namespace drivepop::engine
