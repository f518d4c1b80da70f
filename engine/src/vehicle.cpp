#include "drivepop/engine/vehicle.hpp"

#include <cmath>
#include <initializer_list>
#include <iterator>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace drivepop::engine {

const char* struct_name(VehicleField f) {
  switch (f) {
    case VehicleField::kCarsonSpeedFtPerS:
    case VehicleField::kCarsonGainScale:
    case VehicleField::kCarsonA:
    case VehicleField::kCarsonB:
    case VehicleField::kCarsonC:
    case VehicleField::kCarsonK1:
      return "CarsonParams";
    case VehicleField::kDoubleIntegratorK:
    case VehicleField::kDoubleIntegratorK1:
    case VehicleField::kDoubleIntegratorSpeedFtPerS:
      return "DoubleIntegratorParams";
    default:
      return "BicycleParams";
  }
}

const char* member_name(VehicleField f) {
  static constexpr const char* kNames[] = {"speed_ft_per_s",
                                           "gain_scale",
                                           "a",
                                           "b",
                                           "c",
                                           "k1",
                                           "speed_ft_per_s",
                                           "mass_kg",
                                           "yaw_inertia_kg_m2",
                                           "front_axle_m",
                                           "rear_axle_m",
                                           "cornering_front_n_per_rad",
                                           "cornering_rear_n_per_rad",
                                           "steering_ratio",
                                           "k_ft_per_s2_per_deg",
                                           "k1",
                                           "speed_ft_per_s"};
  static_assert(std::size(kNames) == std::size(kVehicleFields));
  return kNames[static_cast<std::size_t>(f)];
}

namespace {

using RuleKind = VehicleParameterError::RuleKind;

std::string render(const std::string& rule, std::string_view name) {
  std::string out;
  for (std::size_t i = 0; i < rule.size(); ++i) {
    if (rule.compare(i, 3, "{0}") == 0) {
      out += name;
      i += 2;
    } else {
      out += rule[i];
    }
  }
  return out;
}

std::string number_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string message(VehicleField f, double value, RuleKind kind, const std::string& rule) {
  return std::string(struct_name(f)) + "::" + member_name(f) + " = " + number_text(value) +
         (kind == RuleKind::kRequirement ? " violates: " : " violates ") +
         render(rule, member_name(f));
}

}  // namespace

VehicleParameterError::VehicleParameterError(VehicleField field, double value, RuleKind kind,
                                             std::string rule)
    : std::invalid_argument(message(field, value, kind, rule)),
      field_(field),
      value_(value),
      kind_(kind),
      rule_(std::move(rule)) {}

std::string VehicleParameterError::value_text() const {
  return number_text(value_);
}

std::string VehicleParameterError::rule() const {
  return render(rule_, member_name(field_));
}

std::string VehicleParameterError::rule(std::string_view name) const {
  return render(rule_, name);
}

namespace {

// Refuses v unless it is finite and ok; rule is a formula on the field ({0}).
void check(VehicleField field, double v, bool ok, const char* rule) {
  if (std::isfinite(v) && ok) return;
  throw VehicleParameterError(field, v, RuleKind::kCondition,
                              std::isfinite(v) ? rule : "finite value");
}

struct Parameter {
  VehicleField field;
  double value, reference;  // reference: the model's default
};

// Every parameter finite can still overflow the model's matrices (3.92 u gain_scale a k1,
// a^2 C_f, ...): then nothing downstream is defined. Names the parameter farthest (in decades)
// from its default as the culprit.
void check_model(const Vehicle& v, std::initializer_list<Parameter> params) {
  if (v.A().allFinite() && v.B().allFinite() && v.c_lat().allFinite() && v.c_yaw().allFinite() &&
      v.c_acc().allFinite() && std::isfinite(v.d_acc()) && v.B_force().allFinite() &&
      v.B_slip().allFinite())
    return;
  const Parameter* worst = params.begin();
  const auto decades = [](const Parameter& q) {
    return std::abs(std::log10(std::abs(q.value) / std::abs(q.reference)));
  };
  for (const Parameter& q : params)
    if (q.value != 0.0 && decades(q) > decades(*worst)) worst = &q;
  throw VehicleParameterError(
      worst->field, worst->value, RuleKind::kRequirement,
      "the " + v.name() + " model's matrices finite (a product of its parameters overflows)");
}

}  // namespace

Vehicle Vehicle::carson(const CarsonParams& p) {
  check(VehicleField::kCarsonSpeedFtPerS, p.speed_ft_per_s, p.speed_ft_per_s > 0, "{0} > 0");
  check(VehicleField::kCarsonGainScale, p.gain_scale, p.gain_scale > 0, "{0} > 0");
  check(VehicleField::kCarsonA, p.a, true, "finite value");
  check(VehicleField::kCarsonB, p.b, true, "finite value");
  check(VehicleField::kCarsonC, p.c, true, "finite value");
  check(VehicleField::kCarsonK1, p.k1, true, "finite value");
  // Controllable canonical form of 1/(s^4 + b s^3 + c s^2): w'''' = -b w''' - c w'' + D,
  // state (w, w', w'', w'''). Y = K (a w + w'), Psi = k1 s Y = k1 K (a w' + w'').
  const double K = 3.92 * p.speed_ft_per_s * p.gain_scale;
  Vehicle v;
  v.name_ = "carson";
  v.A_ = Eigen::MatrixXd::Zero(4, 4);
  v.A_(0, 1) = 1.0;
  v.A_(1, 2) = 1.0;
  v.A_(2, 3) = 1.0;
  v.A_(3, 2) = -p.c;
  v.A_(3, 3) = -p.b;
  v.B_ = Eigen::VectorXd::Zero(4);
  v.B_(3) = 1.0;
  v.c_lat_ = Eigen::RowVectorXd::Zero(4);
  v.c_lat_ << K * p.a, K, 0.0, 0.0;
  v.c_yaw_ = Eigen::RowVectorXd::Zero(4);
  v.c_yaw_ << 0.0, p.k1 * K * p.a, p.k1 * K, 0.0;
  v.c_acc_ = Eigen::RowVectorXd::Zero(4);
  v.c_acc_ << 0.0, 0.0, K * p.a, K;  // y'' = K (a w'' + w''')
  // Nothing depends on w (A's column 0 is zero) and y = K (a w + w'): a velocity n / (K a) added
  // to w' moves y' by n and psi not (side slip); a force enters through w and w' so that y and
  // y' stay continuous and y'' gains n (y' = K (a w' + w''), and psi = k1 y' follows it).
  // (Left empty, as with a = 0, where 1 / (K a) overflows: the gust's entry check then refuses
  // those entries, and the steering entry still runs.)
  if (p.a != 0.0) {
    const Eigen::VectorXd slip = Eigen::VectorXd::Unit(4, 0) / (K * p.a);
    const Eigen::VectorXd force =
        (Eigen::VectorXd::Unit(4, 1) - Eigen::VectorXd::Unit(4, 0) / p.a) / (K * p.a);
    if (slip.allFinite() && force.allFinite()) {
      v.B_slip_ = slip;
      v.B_force_ = force;
      // The path acceleration -u^2 kappa enters where the force does (Y = N / s^2 from it;
      // left empty if u^2 overflows, as the force is with a = 0).
      const Eigen::VectorXd path = -(p.speed_ft_per_s * p.speed_ft_per_s) * force;
      if (path.allFinite()) v.B_path_ = path;
    }
  }
  v.speed_ft_per_s_ = p.speed_ft_per_s;
  const CarsonParams d;
  check_model(v, {{VehicleField::kCarsonSpeedFtPerS, p.speed_ft_per_s, d.speed_ft_per_s},
                  {VehicleField::kCarsonGainScale, p.gain_scale, d.gain_scale},
                  {VehicleField::kCarsonA, p.a, d.a},
                  {VehicleField::kCarsonB, p.b, d.b},
                  {VehicleField::kCarsonC, p.c, d.c},
                  {VehicleField::kCarsonK1, p.k1, d.k1}});
  return v;
}

Vehicle Vehicle::bicycle(const BicycleParams& p) {
  check(VehicleField::kBicycleSpeedFtPerS, p.speed_ft_per_s, p.speed_ft_per_s > 0, "{0} > 0");
  check(VehicleField::kBicycleMassKg, p.mass_kg, p.mass_kg > 0, "{0} > 0");
  check(VehicleField::kBicycleYawInertiaKgM2, p.yaw_inertia_kg_m2, p.yaw_inertia_kg_m2 > 0,
        "{0} > 0");
  check(VehicleField::kBicycleFrontAxleM, p.front_axle_m, p.front_axle_m > 0, "{0} > 0");
  check(VehicleField::kBicycleRearAxleM, p.rear_axle_m, p.rear_axle_m > 0, "{0} > 0");
  check(VehicleField::kBicycleCorneringFrontNPerRad, p.cornering_front_n_per_rad,
        p.cornering_front_n_per_rad > 0, "{0} > 0");
  check(VehicleField::kBicycleCorneringRearNPerRad, p.cornering_rear_n_per_rad,
        p.cornering_rear_n_per_rad > 0, "{0} > 0");
  check(VehicleField::kBicycleSteeringRatio, p.steering_ratio, p.steering_ratio > 0, "{0} > 0");
  constexpr double kFt = 0.3048;                     // m per ft
  constexpr double kDeg = std::numbers::pi / 180.0;  // rad per deg
  const double u = p.speed_ft_per_s * kFt, m = p.mass_kg, I = p.yaw_inertia_kg_m2;
  const double a = p.front_axle_m, b = p.rear_axle_m;
  const double Cf = p.cornering_front_n_per_rad, Cr = p.cornering_rear_n_per_rad;
  const double g = kDeg / p.steering_ratio;  // road-wheel rad per steering-wheel deg
  // SI state (v lateral velocity m/s, r yaw rate rad/s, psi rad, y m), lane-fixed y' = v + u psi.
  Vehicle v;
  v.name_ = "bicycle";
  v.A_ = Eigen::MatrixXd::Zero(4, 4);
  v.A_(0, 0) = -(Cf + Cr) / (m * u);
  v.A_(0, 1) = -(a * Cf - b * Cr) / (m * u) - u;
  v.A_(1, 0) = -(a * Cf - b * Cr) / (I * u);
  v.A_(1, 1) = -(a * a * Cf + b * b * Cr) / (I * u);
  v.A_(2, 1) = 1.0;
  v.A_(3, 0) = 1.0;
  v.A_(3, 2) = u;
  v.B_ = Eigen::VectorXd::Zero(4);
  v.B_(0) = Cf / m * g;
  v.B_(1) = a * Cf / I * g;
  v.c_lat_ = Eigen::RowVectorXd::Zero(4);
  v.c_lat_(3) = 1.0 / kFt;
  v.c_yaw_ = Eigen::RowVectorXd::Zero(4);
  v.c_yaw_(2) = 1.0 / kDeg;
  // y'' = v' + u psi' = v' + u r.
  v.c_acc_ = (v.A_.row(0) + u * Eigen::RowVectorXd::Unit(4, 1)) / kFt;
  v.d_acc_ = v.B_(0) / kFt;
  // A force per unit mass at the CG enters v' (the tyres then respond); a side slip enters y'.
  v.B_force_ = kFt * Eigen::VectorXd::Unit(4, 0);
  v.B_slip_ = kFt * Eigen::VectorXd::Unit(4, 3);
  // Frenet frame: psi is the heading relative to the path's tangent, psi' = r - u kappa
  // (u kappa in rad/s for u in ft/s and kappa in 1/ft); y' = v + u psi is then the lateral
  // error's rate.
  v.B_path_ = -p.speed_ft_per_s * Eigen::VectorXd::Unit(4, 2);
  v.speed_ft_per_s_ = p.speed_ft_per_s;
  const BicycleParams d;
  check_model(v, {{VehicleField::kBicycleSpeedFtPerS, p.speed_ft_per_s, d.speed_ft_per_s},
                  {VehicleField::kBicycleMassKg, p.mass_kg, d.mass_kg},
                  {VehicleField::kBicycleYawInertiaKgM2, p.yaw_inertia_kg_m2, d.yaw_inertia_kg_m2},
                  {VehicleField::kBicycleFrontAxleM, p.front_axle_m, d.front_axle_m},
                  {VehicleField::kBicycleRearAxleM, p.rear_axle_m, d.rear_axle_m},
                  {VehicleField::kBicycleCorneringFrontNPerRad, p.cornering_front_n_per_rad,
                   d.cornering_front_n_per_rad},
                  {VehicleField::kBicycleCorneringRearNPerRad, p.cornering_rear_n_per_rad,
                   d.cornering_rear_n_per_rad},
                  {VehicleField::kBicycleSteeringRatio, p.steering_ratio, d.steering_ratio}});
  return v;
}

Vehicle Vehicle::double_integrator(const DoubleIntegratorParams& p) {
  check(VehicleField::kDoubleIntegratorK, p.k_ft_per_s2_per_deg, p.k_ft_per_s2_per_deg > 0,
        "{0} > 0");
  check(VehicleField::kDoubleIntegratorK1, p.k1, true, "finite value");
  check(VehicleField::kDoubleIntegratorSpeedFtPerS, p.speed_ft_per_s, p.speed_ft_per_s > 0,
        "{0} > 0");
  Vehicle v;
  v.name_ = "double_integrator";
  v.A_ = Eigen::MatrixXd::Zero(2, 2);
  v.A_(0, 1) = 1.0;
  v.B_ = Eigen::VectorXd::Zero(2);
  v.B_(1) = p.k_ft_per_s2_per_deg;
  v.c_lat_ = Eigen::RowVectorXd::Unit(2, 0);
  v.c_yaw_ = p.k1 * Eigen::RowVectorXd::Unit(2, 1);  // psi = k1 y'
  v.c_acc_ = Eigen::RowVectorXd::Zero(2);
  v.d_acc_ = p.k_ft_per_s2_per_deg;
  v.B_force_ = Eigen::VectorXd::Unit(2, 1);
  v.B_slip_ = Eigen::VectorXd::Unit(2, 0);
  const Eigen::VectorXd path = -(p.speed_ft_per_s * p.speed_ft_per_s) * v.B_force_;
  if (path.allFinite()) v.B_path_ = path;  // y'' gains -u^2 kappa
  v.speed_ft_per_s_ = p.speed_ft_per_s;
  const DoubleIntegratorParams d;
  check_model(v,
              {{VehicleField::kDoubleIntegratorK, p.k_ft_per_s2_per_deg, d.k_ft_per_s2_per_deg},
               {VehicleField::kDoubleIntegratorK1, p.k1, d.k1},
               {VehicleField::kDoubleIntegratorSpeedFtPerS, p.speed_ft_per_s, d.speed_ft_per_s}});
  return v;
}

Vehicle thesis_vehicle() {
  return Vehicle::carson(CarsonParams{});
}

double steady_steering_per_curvature(const Vehicle& v) {
  const Eigen::Index n = v.states();
  if (v.B_path().size() != n)
    throw std::invalid_argument("steady_steering_per_curvature: the " + v.name() +
                                " vehicle has no path input");
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 1, n + 1);
  m.topLeftCorner(n, n) = v.A();
  m.topRightCorner(n, 1) = v.B();
  m.bottomLeftCorner(1, n) = v.c_lat();
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + 1);
  rhs.head(n) = -v.B_path();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
  if (!lu.isInvertible())
    throw std::invalid_argument("steady_steering_per_curvature: the " + v.name() +
                                " vehicle has no unique steady state on an arc");
  const Eigen::VectorXd x = lu.solve(rhs);
  return x(n);
}

}  // namespace drivepop::engine
