#pragma once
// Runs a set of drivers on one configured vehicle (variant), replicates included, in parallel
// over runs; every run is a pure function of (seed, variant, driver index, replicate).

#include <cstdint>
#include <string>
#include <vector>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/engine/stepper.hpp"

namespace drivepop::analysis {

struct SimulationOutput {
  std::size_t drivers = 0, replicates = 1;
  std::vector<engine::RunMeasures> runs;  // drivers x replicates, replicate fastest
  // The course's measures per segment (runs x segments) and gates (per run), as BlockResult's.
  std::vector<engine::SegmentMeasures> segments;
  std::vector<engine::GateMeasures> gates;
  std::vector<engine::LinearStability> linear;   // one per driver
  std::vector<engine::HistoryBuffer> histories;  // replicate 0 of each driver, if asked for
  const engine::RunMeasures& at(std::size_t driver, std::size_t rep = 0) const {
    return runs.at(driver * replicates + rep);
  }
};

// Simulates every driver `cfg.replicates` times on make_vehicle(cfg.vehicle).
SimulationOutput simulate_drivers(const Config& cfg, const std::vector<engine::Driver>& drivers,
                                  bool keep_history, std::uint64_t variant = 0);

// Writes /drivers, /runs (V = 1) and, when present, /history/<row>/{t,y,psi,delta,delta_l,
// delta_h,y_m,gust}; atomically (nothing is left under `path` if writing fails).
void write_simulation(const std::string& path, const Config& cfg,
                      const std::vector<engine::Driver>& drivers, const SimulationOutput& out,
                      const std::string& command);

}  // namespace drivepop::analysis
