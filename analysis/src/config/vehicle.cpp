#include "drivepop/analysis/config/vehicle.hpp"

#include <stdexcept>
#include <string>

#include "drivepop/analysis/config/key_violation.hpp"

namespace drivepop::analysis {

namespace {

engine::Vehicle build(const VehicleConfig& v) {
  switch (v.model) {
    case VehicleModel::kCarson: {
      engine::CarsonParams p = v.carson;
      p.speed_ft_per_s = v.speed_ft_per_s;
      return engine::Vehicle::carson(p);
    }
    case VehicleModel::kBicycle: {
      engine::BicycleParams p = v.bicycle;
      p.speed_ft_per_s = v.speed_ft_per_s;
      return engine::Vehicle::bicycle(p);
    }
    case VehicleModel::kDoubleIntegrator: {
      engine::DoubleIntegratorParams p = v.double_integrator;
      p.k1 = v.carson.k1;  // vehicle.k1 is shared by the carson and double_integrator models
      p.speed_ft_per_s = v.speed_ft_per_s;  // the speed along a course (its path acceleration)
      return engine::Vehicle::double_integrator(p);
    }
  }
  throw std::logic_error("make_vehicle: unknown model");
}

}  // namespace

engine::Vehicle make_vehicle(const VehicleConfig& v) {
  try {
    return build(v);
  } catch (const engine::VehicleParameterError& e) {
    // Each parameter of a model's struct is set by the vehicle key of its name.
    throw KeyViolation("vehicle." + e.parameter(), e.what());
  }
}

std::string_view to_string(VehicleModel m) {
  switch (m) {
    case VehicleModel::kCarson:
      return "carson";
    case VehicleModel::kBicycle:
      return "bicycle";
    case VehicleModel::kDoubleIntegrator:
      return "double_integrator";
  }
  return "?";
}

}  // namespace drivepop::analysis
