#pragma once
// Runs closed loops. A run is a pure function of (ClosedLoop, RunKey): its random streams are
// derived from the key alone, so a run replayed alone equals the same run inside any batch.
//
// The Kernel interface (a RunBatch in, one RunMeasures per run out) is the seam for faster
// implementations (the batched SIMD kernel): any kernel gives, for the same (loop, key), the
// measures ScalarKernel gives, to the tolerance the kernel documents.

#include <optional>
#include <span>
#include <vector>

#include <Eigen/Dense>

#include "drivepop/engine/closed_loop.hpp"
#include "drivepop/engine/measures.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/engine/segment_measures.hpp"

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
  // The course's measures per segment (course->segments().size() entries) and its gates, each
  // written when not null and the loop's environment has a course (segment_measures.hpp; NaN
  // if the run diverges).
  SegmentMeasures* segments = nullptr;
  GateMeasures* gates = nullptr;
};

// Simulates one run: warm-up then the measurement window, gates evaluated at every sample, in
// double arithmetic; the process noise drawn as the batched kernel draws it at the loop's
// precision (a float loop: float stream 2's normals, widened), so the run follows the batched
// kernel's run of the same key to that precision's rounding.
RunMeasures simulate_run(const ClosedLoop& loop, const RunKey& key, const RunOptions& opt = {});

// Steps per run for the loop's options (warm-up + window).
std::int64_t steps_per_run(const SimulationOptions& opt);

// The loop's path input per step (steps_per_run entries; empty unless loop.has_path()): the
// course's mean curvature over each step's stretch of path (curvature_per_step, 1/ft), the course
// starting at the measurement window's first step (t = warmup_s) at the vehicle's speed.
std::vector<double> path_curvature(const ClosedLoop& loop);
// The anticipation's feed-forward per step (deg, Environment::anticipation): entry k is
// loop.feedforward_per_curvature() times the path's mean curvature over step k + preview_steps();
// empty when the loop has none (gain 0 or a straight road).
std::vector<double> anticipation_per_step(const ClosedLoop& loop);

// The row c_v with dy/dt = c_v x (ft/s): c_lat A, the lateral velocity the state implies (the
// vehicle models have no feed-through to dy/dt; throws std::logic_error if the loop had one).
Eigen::RowVectorXd lateral_velocity_row(const ClosedLoop& loop);

// A vehicle and environment some runs of a batch share (RunBatch::plants).
struct Plant {
  const Vehicle* vehicle;
  const Environment* environment;
};

// A batch of runs on one vehicle, environment and options: run i is drivers[i] under keys[i]
// (a driver with R replicates appears R times). This is the unit the sweep hands a kernel and
// the seam of the batched kernel: drivers that share tau share the loop's Ad and Bd exactly.
//
// Runs on vehicles that differ in their numbers (a sensitivity study's vehicle and gust inputs):
// run i on plants[plant_of[i]] instead (vehicle and environment then unread). Every plant's
// vehicle must be of one model (Vehicle::name) with one state dimension; kernels throw
// std::invalid_argument otherwise. The batched kernel advances runs on different plants in the
// same SIMD lanes (each lane its own coefficients) wherever their loops have the same layout and
// per-step inputs (deterministic gust, path curvature, feed-forward), and a run's measures are
// the same bits whatever plants it shares a batch with.
struct RunBatch {
  const Vehicle& vehicle;
  const Environment& environment;
  const SimulationOptions& options;
  std::span<const Driver> drivers;
  std::span<const RunKey> keys;
  std::span<const Plant> plants = {};            // empty: every run on vehicle, environment
  std::span<const std::uint32_t> plant_of = {};  // one per run when plants is not empty

  const Vehicle& vehicle_of(std::size_t run) const {
    return plants.empty() ? vehicle : *plants[plant_of[run]].vehicle;
  }
  const Environment& environment_of(std::size_t run) const {
    return plants.empty() ? environment : *plants[plant_of[run]].environment;
  }
};

// Throws std::invalid_argument unless drivers, keys, out (and plant_of, if plants is given) have
// one entry per run, every plant_of is an index into plants and the plants' vehicles share one
// model and state dimension. `who` names the kernel in the message.
void validate_batch(const RunBatch& batch, std::size_t out_size, const char* who);

// Runs batches. Implementations must be deterministic per (vehicle, driver, environment,
// options, key): the measures of a run never depend on the rest of the batch, its order, its
// size or the thread count.
class Kernel {
 public:
  virtual ~Kernel() = default;
  virtual const char* name() const = 0;
  // out.size() == batch.drivers.size() == batch.keys.size(); throws std::invalid_argument.
  void run(const RunBatch& batch, std::span<RunMeasures> out) const { run(batch, out, {}); }
  // The same, and the course's measures per segment and gates (CourseOutput): course.segments
  // empty or of out.size() times the course's segment count, course.gates empty or of
  // out.size() (throws std::invalid_argument otherwise). A run's entries there are those
  // simulate_run writes, to the kernel's tolerance.
  virtual void run(const RunBatch& batch, std::span<RunMeasures> out,
                   const CourseOutput& course) const = 0;
};

// The checks every kernel makes of a CourseOutput against its batch (throws). With plants, run
// i's segments and gates are those of its own environment's course; a CourseOutput with
// segments asks every plant's course for the same segment count (std::invalid_argument
// otherwise; without segments asked for, plants' courses may differ freely).
void check_course_output(const RunBatch& batch, std::size_t runs, const CourseOutput& course);
// The segment count of the batch's course (of every plant's course, if plants is given; 0 on a
// straight road); throws std::invalid_argument if the plants' courses differ in it.
std::size_t course_segment_count(const RunBatch& batch);

// The reference kernel: simulate_run for each run, in parallel over runs with oneTBB. Double
// state only: run(batch) throws std::invalid_argument if batch.options.precision is kFloat.
class ScalarKernel final : public Kernel {
 public:
  const char* name() const override { return "scalar"; }
  using Kernel::run;
  void run(const RunBatch& batch, std::span<RunMeasures> out,
           const CourseOutput& course) const override;
  // Replicates of one loop: out[i] = simulate_run(loop, keys[i]).
  void run(const ClosedLoop& loop, std::span<const RunKey> keys, std::span<RunMeasures> out) const;
};

// Instruction-set path of the batched kernel: kAuto picks the widest this build has and the CPU
// supports (runtime dispatch; the build stays generic x86-64): AVX-512 (F, DQ, BW, VL), else
// AVX2 + FMA, else kGeneric (SSE2 or whatever the target has). Every path gives the same bits
// (one arithmetic: docs/performance.md); they differ in speed only.
enum class KernelPath { kAuto, kGeneric, kAvx2, kAvx512 };
const char* to_string(KernelPath p);  // "auto", "generic", "avx2", "avx512"

// The environment variable that forces the batched kernel's path for every command
// (default_kernel()): generic, avx2 or avx512; unset or empty: the widest available.
inline constexpr const char* kSimdPathVariable = "DRIVEPOP_SIMD_PATH";

// The path DRIVEPOP_SIMD_PATH asks for (kAuto if unset or empty); throws std::invalid_argument
// naming the variable, its value and the rule if it names no path or one this build or CPU lacks.
KernelPath kernel_path_from_environment();

// The batched kernel: runs whose loops share a layout advance together in SIMD lanes (structure
// of arrays, sparse Ad, branch-free gates and measures, per-source noise factors, xoshiro256+
// normals vectorised across lanes), each lane with its own loop's numbers where the lanes'
// loops differ (another tau or another plant), in parallel over lane groups with oneTBB. Same
// streams as ScalarKernel: every run agrees with it to rounding (the order of sums differs); bits
// are the same whatever the path, the batch, its order or the thread count.
//
// With options.precision = kFloat the state, Ad, Bd and noise factors are float in twice the
// lanes (16 AVX-512, 8 AVX2, 4 SSE2), the normals are float Box-Muller with both uniforms from
// one word of the same stream (normal pair i from word i; the streams stay a pure function of
// the key, but a float run does not draw its double run's normals) and the measures' sums are
// double: population means agree with double state's within their Monte Carlo error
// (docs/performance.md), and the same bits contract holds on every path.
class BatchedKernel final : public Kernel {
 public:
  // Throws std::invalid_argument if a path this build or CPU lacks is asked for.
  explicit BatchedKernel(KernelPath path = KernelPath::kAuto);
  const char* name() const override;  // "batched-avx512", "batched-avx2" or "batched-generic"
  KernelPath path() const { return path_; }
  using Kernel::run;
  void run(const RunBatch& batch, std::span<RunMeasures> out,
           const CourseOutput& course) const override;
  static bool avx2_available();    // compiled in and supported by this CPU (AVX2 + FMA)
  static bool avx512_available();  // compiled in and supported (AVX-512 F, DQ, BW, VL)
  static bool available(KernelPath p);
  static KernelPath best_path();  // the widest available

 private:
  KernelPath path_;
};

// The batched kernel on the path DRIVEPOP_SIMD_PATH names, else the fastest this build and CPU
// support, for every command (a process-wide instance; stateless, safe to share between
// threads). Throws as kernel_path_from_environment does (every call, until the variable is
// fixed: nothing is cached then).
const Kernel& default_kernel();
// default_kernel()'s path (generic, avx2 or avx512), as results files record it.
KernelPath default_kernel_path();

}  // namespace drivepop::engine
