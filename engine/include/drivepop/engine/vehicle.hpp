#pragma once
// Vehicle models as continuous single-input state-space systems.
// Input: total steering D = delta + n (steering-wheel deg; n is the gust's equivalent steering).
// Outputs: lateral position y (ft), yaw psi (deg), lateral acceleration a_y (ft/s^2).

#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Dense>

#include "drivepop/engine/parameter_error.hpp"

namespace drivepop::engine {

// Thesis eq. 27: Y/D = K (s + a) / (s^2 (s^2 + b s + c)), Psi = k1 s Y, K = 3.92 u gain_scale.
// (1.96 u (2 s + 21) = 3.92 u (s + 10.5).) gain_scale is the calibrated analog scaling.
struct CarsonParams {
  double speed_ft_per_s = 80.67;  // 55 mph
  double gain_scale = 7.26e-4;    // calibrated on Tables 3 and 5 (docs/science/calibration.md, 5)
  double a = 10.5;                // 1/s
  double b = 1.6;                 // 1/s
  double c = 7.0;                 // 1/s^2
  double k1 = 1.17;               // deg per ft/s (Psi = k1 s Y)
};

// Linear single-track ("bicycle") model, SI parameters; small angles, lane-fixed y.
struct BicycleParams {
  double speed_ft_per_s = 80.67;
  double mass_kg = 1500.0;
  double yaw_inertia_kg_m2 = 2500.0;
  double front_axle_m = 1.2;                   // CG to front axle
  double rear_axle_m = 1.6;                    // CG to rear axle
  double cornering_front_n_per_rad = 80000.0;  // front axle (both tyres)
  double cornering_rear_n_per_rad = 100000.0;  // rear axle (both tyres)
  double steering_ratio = 16.0;                // steering-wheel angle / road-wheel angle
};

// Simplified plant of eqs. 7-8: Y/D = k / s^2, Psi/D = k k1 / s. The plant has no speed of its
// own; speed_ft_per_s is the speed along a course (the path acceleration u^2 kappa) only.
struct DoubleIntegratorParams {
  double k_ft_per_s2_per_deg = 0.5;
  double k1 = 1.17;               // deg per ft/s
  double speed_ft_per_s = 80.67;  // 55 mph, the thesis's speed
};

// The parameters of the models' structs that their constructors check: which field of which
// struct (CarsonParams, BicycleParams, DoubleIntegratorParams).
enum class VehicleField {
  kCarsonSpeedFtPerS,
  kCarsonGainScale,
  kCarsonA,
  kCarsonB,
  kCarsonC,
  kCarsonK1,
  kBicycleSpeedFtPerS,
  kBicycleMassKg,
  kBicycleYawInertiaKgM2,
  kBicycleFrontAxleM,
  kBicycleRearAxleM,
  kBicycleCorneringFrontNPerRad,
  kBicycleCorneringRearNPerRad,
  kBicycleSteeringRatio,
  kDoubleIntegratorK,
  kDoubleIntegratorK1,
  kDoubleIntegratorSpeedFtPerS,
};
inline constexpr VehicleField kVehicleFields[] = {VehicleField::kCarsonSpeedFtPerS,
                                                  VehicleField::kCarsonGainScale,
                                                  VehicleField::kCarsonA,
                                                  VehicleField::kCarsonB,
                                                  VehicleField::kCarsonC,
                                                  VehicleField::kCarsonK1,
                                                  VehicleField::kBicycleSpeedFtPerS,
                                                  VehicleField::kBicycleMassKg,
                                                  VehicleField::kBicycleYawInertiaKgM2,
                                                  VehicleField::kBicycleFrontAxleM,
                                                  VehicleField::kBicycleRearAxleM,
                                                  VehicleField::kBicycleCorneringFrontNPerRad,
                                                  VehicleField::kBicycleCorneringRearNPerRad,
                                                  VehicleField::kBicycleSteeringRatio,
                                                  VehicleField::kDoubleIntegratorK,
                                                  VehicleField::kDoubleIntegratorK1,
                                                  VehicleField::kDoubleIntegratorSpeedFtPerS};
const char* struct_name(VehicleField f);  // "CarsonParams", "BicycleParams", ...
const char* member_name(VehicleField f);  // "gain_scale", "mass_kg", "k_ft_per_s2_per_deg", ...

// A vehicle parameter its model's constructor refuses: which field of which parameter struct,
// the value and the rule, in the engine's own words (no configuration key); a caller that knows
// where the parameter came from (analysis's configuration) names it in its own terms.
// what() is "<struct>::<member> = <value> violates <rule>" ("violates: <rule>" for a
// requirement), the field named by its member name.
class VehicleParameterError : public std::invalid_argument {
 public:
  using RuleKind = ParameterError::RuleKind;
  // `rule` is text in which "{0}" stands for the field ("{0} > 0"), named by rule(name).
  VehicleParameterError(VehicleField field, double value, RuleKind kind, std::string rule);

  VehicleField field() const { return field_; }
  double value() const { return value_; }
  RuleKind kind() const { return kind_; }
  // The value as the message writes it: as std::ostream does (6 significant digits).
  std::string value_text() const;
  // The rule with the field named by `name` (default: member_name).
  std::string rule() const;
  std::string rule(std::string_view name) const;

 private:
  VehicleField field_;
  double value_;
  RuleKind kind_;
  std::string rule_;
};

class Vehicle {
 public:
  static Vehicle carson(const CarsonParams& p);
  static Vehicle bicycle(const BicycleParams& p);
  static Vehicle double_integrator(const DoubleIntegratorParams& p);

  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::VectorXd& B() const { return B_; }
  // Inputs of a lateral gust (GustEntry): B_force takes a lateral acceleration at the centre of
  // gravity (ft/s^2: y'' gains it at once, y' and y not), B_slip a lateral velocity of the path
  // that turns nothing (ft/s: y' gains it, psi and every other state's derivative not). Empty
  // where the vehicle cannot take it (eq. 27 with a = 0).
  const Eigen::VectorXd& B_force() const { return B_force_; }
  const Eigen::VectorXd& B_slip() const { return B_slip_; }
  // The path input (docs/science/model.md, "Courses"): the state's derivative per unit curvature
  // kappa (1/ft, > 0 bending towards +y) of the path followed, with y read as the lateral error
  // from the path and psi as the heading relative to its tangent (Frenet frame, small angles).
  // carson and double_integrator: the path acceleration -u^2 kappa at the position, through
  // B_force (y'' gains it; the transfer to y is 1/s^2); bicycle: psi' gains -u kappa (the yaw
  // state, rad/s per 1/ft). Empty where the vehicle cannot take it (eq. 27 with a = 0).
  const Eigen::VectorXd& B_path() const { return B_path_; }
  double speed_ft_per_s() const { return speed_ft_per_s_; }   // along the path
  const Eigen::RowVectorXd& c_lat() const { return c_lat_; }  // y, ft
  const Eigen::RowVectorXd& c_yaw() const { return c_yaw_; }  // psi, deg
  const Eigen::RowVectorXd& c_acc() const { return c_acc_; }  // a_y = y'' (from state)
  double d_acc() const { return d_acc_; }                     // a_y feed-through from D
  Eigen::Index states() const { return A_.rows(); }
  const std::string& name() const { return name_; }

 private:
  Vehicle() = default;
  Eigen::MatrixXd A_;
  Eigen::VectorXd B_, B_force_, B_slip_, B_path_;
  Eigen::RowVectorXd c_lat_, c_yaw_, c_acc_;
  double d_acc_ = 0.0;
  double speed_ft_per_s_ = 0.0;
  std::string name_;
};

// G_kappa (steering-wheel deg per 1/ft): the constant steering D = G_kappa kappa that holds the
// vehicle on a path of constant curvature kappa with the lateral error y = 0 and every state
// constant, solved from the matrices: [A B; c_lat 0] [x; G_kappa] = [-B_path; 0]. Closed forms:
// eq. 27 c u^2 / (K a), the double integrator u^2 / k, the bicycle ratio (L + K_us u^2) (its
// heading relative to the path then settles at minus the side-slip angle). Throws
// std::invalid_argument if the vehicle has no path input or the system is singular.
double steady_steering_per_curvature(const Vehicle& vehicle);

// The thesis vehicle (eq. 27 at 55 mph) with the engine's default gain_scale.
Vehicle thesis_vehicle();

}  // namespace drivepop::engine
