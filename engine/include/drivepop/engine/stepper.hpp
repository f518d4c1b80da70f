#pragma once
// Runs closed loops. A run is a pure function of (ClosedLoop, RunKey): its random streams are
// derived from the key alone, so a run replayed alone equals the same run inside any batch.
//
// The Kernel interface is the seam for faster implementations (a batched SIMD kernel): any
// kernel must give the same measures for the same (loop, key) as ScalarKernel's contract says.

#include <optional>
#include <span>
#include <vector>

#include <Eigen/Dense>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/rng.hpp"

namespace drivepop::engine {

// One recorded sample of a time history (every step from t = 0, warm-up included).
struct HistorySample {
  double t, y, psi, delta, delta_l, delta_h, y_m, gust;
};

class HistorySink {
 public:
  virtual ~HistorySink() = default;
  virtual void reserve(std::size_t samples) = 0;
  virtual void record(const HistorySample& s) = 0;
};

// Keeps a history in memory, one vector per signal.
class HistoryBuffer final : public HistorySink {
 public:
  void reserve(std::size_t n) override;
  void record(const HistorySample& s) override;
  std::vector<double> t, y, psi, delta, delta_l, delta_h, y_m, gust;
};

struct RunOptions {
  bool noise = true;                             // false: deterministic (no process noise)
  std::optional<Eigen::VectorXd> initial_state;  // overrides the stationary initial draw
  HistorySink* history = nullptr;
};

// Simulates one run: warm-up then the measurement window, gates evaluated at every sample.
RunMeasures simulate_run(const ClosedLoop& loop, const RunKey& key, const RunOptions& opt = {});

// Steps per run for the loop's options (warm-up + window).
std::int64_t steps_per_run(const SimulationOptions& opt);

// A batch of runs on one loop. Implementations must be deterministic per key.
class Kernel {
 public:
  virtual ~Kernel() = default;
  virtual void run(const ClosedLoop& loop, std::span<const RunKey> keys,
                   std::span<RunMeasures> out) const = 0;
};

// The reference kernel: simulate_run for each key, in parallel over keys with oneTBB.
class ScalarKernel final : public Kernel {
 public:
  void run(const ClosedLoop& loop, std::span<const RunKey> keys,
           std::span<RunMeasures> out) const override;
};

}  // namespace drivepop::engine
