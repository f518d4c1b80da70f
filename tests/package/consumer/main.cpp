// Uses all three installed libraries: thesis drivers (population), stability (engine) and the
// configuration registry (analysis).
#include <cstdio>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/population/tables.hpp"

int main() {
  const auto drivers = drivepop::population::carson1975_phase2_drivers();
  const auto cfg = drivepop::analysis::parse_config("seed = 3\n", "inline");
  const auto v = drivepop::analysis::make_vehicle(cfg.vehicle);
  const auto s = drivepop::engine::linear_stability(v, drivers.at(0));
  std::printf("%zu drivers; subject 1 %s (max Re = %.4f 1/s)\n", drivers.size(),
              s.max_real < 0 ? "stable" : "unstable", s.max_real);
  return s.max_real < 0 ? 0 : 1;
}
