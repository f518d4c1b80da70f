#include "drivepop/analysis/stability/stability.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/study/adaptation.hpp"
#include "drivepop/engine/describing_function.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/stability.hpp"

namespace drivepop::analysis::stability {

PairStability analyse_pair(const engine::LoopResponse& r, const engine::Driver& d) {
  PairStability p;
  p.linear = engine::linear_stability(r.vehicle(), d);
  p.margins = engine::loop_margins(r, d.k_y, d.k_psi, d.tau, p.linear.max_real < 0.0);
  for (const engine::LimitCycle& c : engine::predict_limit_cycles(r, d)) {
    if (c.stable) {
      if (p.stable_cycles++ == 0) {
        p.limit_cycle_amplitude_ft = c.amplitude_ft;
        p.limit_cycle_amplitude_deg = c.amplitude_deg;
        p.limit_cycle_freq_rad_per_s = c.freq_rad_per_s;
        const engine::RefinedCycle refined = engine::refine_limit_cycle(r, d, c);
        p.refined_status = refined.status;
        if (refined.status == engine::RefineStatus::kRefined) {
          p.refined_amplitude_ft = refined.cycle.amplitude_ft;
          p.refined_amplitude_deg = refined.cycle.amplitude_deg;
          p.refined_freq_rad_per_s = refined.cycle.freq_rad_per_s;
        }
      }
    } else if (p.unstable_cycles++ == 0) {
      p.unstable_cycle_amplitude_ft = c.amplitude_ft;
    }
  }
  return p;
}

StabilityMap analyse(const std::vector<engine::Vehicle>& vehicles,
                     const std::vector<std::vector<engine::Driver>>& drivers) {
  if (vehicles.size() != drivers.size())
    throw std::invalid_argument("stability::analyse: one driver list per vehicle is needed");
  StabilityMap map;
  map.variants = vehicles.size();
  map.drivers = drivers.empty() ? 0 : drivers[0].size();
  for (const auto& list : drivers)
    if (list.size() != map.drivers)
      throw std::invalid_argument("stability::analyse: every variant needs the same drivers");
  map.pairs.resize(map.variants * map.drivers);
  std::vector<std::optional<engine::LoopResponse>> responses(map.variants);
  engine::parallel_loop(std::size_t{0}, map.variants,
                        [&](std::size_t v) { responses[v].emplace(vehicles[v]); });
  // In slices of pairs (each pair on its own, so the bits do not depend on the slicing), a
  // cancel_point before each: a sweep's finish that computes /stability stops within a slice's
  // work (about 0.1 s of CPU) when asked to.
  constexpr std::size_t kSlice = 512;
  for (std::size_t first = 0; first < map.pairs.size(); first += kSlice) {
    h5::cancel_point("analysing the stability of the pairs");
    const std::size_t last = std::min(map.pairs.size(), first + kSlice);
    engine::parallel_loop(tbb::blocked_range<std::size_t>(first, last, 64),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                            for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              const std::size_t v = i / map.drivers, n = i % map.drivers;
                              map.pairs[i] = analyse_pair(*responses[v], drivers[v][n]);
                            }
                          });
  }
  return map;
}

namespace {

// The drivers of every variant vehicle, adapted by the rule from the reference vehicle.
StudyPairs adapted_pairs(const Config& cfg, std::vector<engine::Vehicle> vehicles,
                         const std::vector<engine::Driver>& drivers) {
  StudyPairs out;
  const study::AdaptationRule rule = study::parse_adaptation(cfg.population.adaptation);
  const engine::Vehicle reference = make_vehicle(cfg.vehicle);
  const std::vector<double> characteristic =
      study::reference_characteristics(rule, reference, drivers);
  out.vehicles = std::move(vehicles);
  for (const engine::Vehicle& v : out.vehicles) {
    std::vector<engine::Driver> list(drivers.size());
    engine::parallel_loop(std::size_t{0}, drivers.size(), [&](std::size_t n) {
      list[n] = study::adapt_driver(rule, reference, v, drivers[n], characteristic[n]).driver;
    });
    out.drivers.push_back(std::move(list));
  }
  return out;
}

}  // namespace

StudyPairs study_pairs(const Config& cfg, const std::vector<Config>& variant_configs,
                       const std::vector<engine::Driver>& drivers) {
  std::vector<engine::Vehicle> vehicles;
  vehicles.reserve(variant_configs.size());
  for (const Config& c : variant_configs) vehicles.push_back(make_vehicle(c.vehicle));
  return adapted_pairs(cfg, std::move(vehicles), drivers);
}

StudyPairs study_pairs(const study::Study& s) {
  std::vector<engine::Vehicle> vehicles;
  for (const study::Variant& v : s.variants) vehicles.push_back(v.vehicle);
  return adapted_pairs(s.config, std::move(vehicles), s.drivers);
}

StabilityMap analyse_study(const Config& cfg, const std::vector<Config>& variant_configs,
                           const std::vector<engine::Driver>& drivers) {
  const StudyPairs pairs = study_pairs(cfg, variant_configs, drivers);
  return analyse(pairs.vehicles, pairs.drivers);
}

StabilityMap analyse_study(const study::Study& s) {
  const StudyPairs pairs = study_pairs(s);
  return analyse(pairs.vehicles, pairs.drivers);
}

}  // namespace drivepop::analysis::stability
