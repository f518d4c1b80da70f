#include "drivepop/engine/stepper.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "drivepop/engine/field_measures.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/segment_measures.hpp"
#include "normal_math.hpp"

namespace drivepop::engine {

namespace {

// The process noise's normals as the batched kernel draws them at the loop's precision: double
// state, NormalStream's (two words a pair); float state, float stream 2's (one word a pair,
// float_normal_pair), widened to double. So a run recorded here (a history) follows the batched
// kernel's run of the same key in either precision, to that precision's rounding.
class ProcessNormals {
 public:
  ProcessNormals(const RunKey& key, Precision p)
      : g_(key, Stream::kProcess), float_stream_(p == Precision::kFloat) {}
  double operator()() {
    if (!float_stream_) return g_();
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    float z0 = 0, z1 = 0;
    float_normal_pair(g_.next_word(), z0, z1);
    spare_ = z1;
    has_spare_ = true;
    return z0;
  }

 private:
  NormalStream g_;
  bool float_stream_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace

void HistoryBuffer::reserve(std::size_t n) {
  for (auto* v : {&t, &y, &psi, &delta, &delta_l, &delta_h, &y_m, &gust}) v->reserve(n);
}

void HistoryBuffer::record(const HistorySample& s) {
  t.push_back(s.t);
  y.push_back(s.y);
  psi.push_back(s.psi);
  delta.push_back(s.delta);
  delta_l.push_back(s.delta_l);
  delta_h.push_back(s.delta_h);
  y_m.push_back(s.y_m);
  gust.push_back(s.gust);
}

std::int64_t steps_per_run(const SimulationOptions& opt) {
  return std::llround((opt.warmup_s + opt.duration_s) / opt.dt_s);
}

std::vector<double> path_curvature(const ClosedLoop& loop) {
  if (!loop.has_path()) return {};
  const SimulationOptions& so = loop.options();
  return curvature_per_step(*loop.environment().course, loop.speed_ft_per_s(), so.dt_s,
                            steps_per_run(so), std::llround(so.warmup_s / so.dt_s));
}

std::vector<double> anticipation_per_step(const ClosedLoop& loop) {
  const double g = loop.feedforward_per_curvature();
  if (g == 0.0) return {};
  const SimulationOptions& so = loop.options();
  const std::int64_t total = steps_per_run(so), p = loop.preview_steps();
  const std::vector<double> ahead =
      curvature_per_step(*loop.environment().course, loop.speed_ft_per_s(), so.dt_s, total + p,
                         std::llround(so.warmup_s / so.dt_s));
  std::vector<double> out(static_cast<std::size_t>(total));
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = g * ahead[k + static_cast<std::size_t>(p)];
  return out;
}

Eigen::RowVectorXd lateral_velocity_row(const ClosedLoop& loop) {
  const Eigen::RowVectorXd& c = loop.c_lat();
  // The path's column (eq. 27's: through the force entry, whose y' is K (a b_0 + b_1) = 0 to
  // rounding) within rounding of zero; the others exactly.
  const Eigen::VectorXd path = loop.Bu().col(2);
  if ((c * loop.Bu().leftCols(2)).cwiseAbs().maxCoeff() != 0.0 ||
      std::abs(c.dot(path)) > 1e-14 * c.cwiseAbs().dot(path.cwiseAbs()) ||
      (c * loop.Q() * c.transpose())(0, 0) != 0.0)
    throw std::logic_error("lateral_velocity_row: dy/dt has a direct input");
  return c * loop.A();
}

namespace {

// Bit-for-bit equality of two drivers' parameters: then they close the same loop. (A memcmp of
// the struct would also compare padding, if Driver ever had any.)
bool same_bits(const Driver& a, const Driver& b) {
  for (std::size_t c = 0; c < kDriverColumns.size(); ++c)
    if (std::bit_cast<std::uint64_t>(driver_field(a, c)) !=
        std::bit_cast<std::uint64_t>(driver_field(b, c)))
      return false;
  return true;
}

// The earlier streaming steering-reversal counter (srr_unfiltered): a reversal is a change of
// direction of at least `gap` from the running extreme, on the raw signal.
class ReversalCounter {
 public:
  explicit ReversalCounter(double gap) : gap_(gap) {}
  void add(double s) {
    if (first_) {
      first_ = false;
      lo_ = hi_ = s;
      return;
    }
    if (dir_ == 0) {
      lo_ = std::min(lo_, s);
      hi_ = std::max(hi_, s);
      if (s - lo_ >= gap_) {
        dir_ = 1;
        ext_ = s;
      } else if (hi_ - s >= gap_) {
        dir_ = -1;
        ext_ = s;
      }
    } else if (dir_ > 0) {
      if (s > ext_) {
        ext_ = s;
      } else if (ext_ - s >= gap_) {
        ++count_;
        dir_ = -1;
        ext_ = s;
      }
    } else {
      if (s < ext_) {
        ext_ = s;
      } else if (s - ext_ >= gap_) {
        ++count_;
        dir_ = 1;
        ext_ = s;
      }
    }
  }
  std::int64_t count() const { return count_; }

 private:
  double gap_, lo_ = 0, hi_ = 0, ext_ = 0;
  int dir_ = 0;
  bool first_ = true;
  std::int64_t count_ = 0;
};

constexpr int kMax = static_cast<int>(ClosedLoop::kMaxStates);

// The run's initial state: the one given, a stationary draw (kInitialState stream) or zero.
template <class Vec>
Vec initial_state(const ClosedLoop& loop, const RunKey& key, const RunOptions& ro) {
  const Eigen::Index n = loop.states();
  if (ro.initial_state) {
    if (ro.initial_state->size() != n)
      throw std::invalid_argument("simulate_run: initial_state has wrong size");
    return *ro.initial_state;
  }
  Vec x = Vec::Zero(n);
  if (ro.noise) {
    NormalStream g0(key, Stream::kInitialState);
    Eigen::VectorXd z(loop.L0().cols());
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = g0();
    x = loop.L0() * z;
  }
  return x;
}

// Every measure's accumulators over the window, and the measures they give.
class Window {
 public:
  explicit Window(const ClosedLoop& loop)
      : so_(loop.options()),
        raw_reversals_(so_.reversal_gap_deg),
        reversals_(so_.reversal_gap_deg),
        c_vel_(lateral_velocity_row(loop)),
        half_(0.5 * (so_.lane_width_ft - so_.vehicle_width_ft)) {}

  // One sample: the outputs y and psi, the steering (delta_L, delta_H, their sum and its
  // pre-filtered value), the low-pass state lp and the state x (for dy/dt).
  template <class Vec>
  void add(double y, double psi, double dl, double dh, double steer, double steer_f, double lp,
           const Vec& x) {
    const double hp = steer - lp;
    s_steer_ += steer * steer;
    s_lp_ += lp * lp;
    s_hp_ += hp * hp;
    s_dl_ += dl * dl;
    s_dh_ += dh * dh;
    s_y2_ += y * y;
    s_psi_ += psi * psi;
    s_y_ += y;
    max_abs_y_ = std::max(max_abs_y_, std::abs(y));
    out_of_lane_ += std::abs(y) > so_.lane_margin_ft;
    raw_reversals_.add(steer);
    reversals_.add(steer_f);
    double v = 0;
    for (Eigen::Index i = 0; i < x.size(); ++i) v += c_vel_(i) * x(i);
    ++tlc_[static_cast<std::size_t>(tlc_bin(time_to_line_crossing(y, v, half_)))];
    departures_.add(std::abs(y) > half_);
    ++samples_;
  }

  WindowSnapshot snapshot() const {
    WindowSnapshot w;
    w.y = s_y_;
    w.y2 = s_y2_;
    w.departures = static_cast<double>(departures_.count());
    w.over_edge = static_cast<double>(departures_.samples_over());
    w.reversals = static_cast<double>(reversals_.count());
    w.samples = samples_;
    w.tlc = tlc_;
    return w;
  }

  void finish(RunMeasures& m) const {
    const double count = static_cast<double>(samples_);
    m.samples = samples_;
    if (samples_ == 0) return;
    m.ms_steer = s_steer_ / count;
    m.ms_steer_lp = s_lp_ / count;
    m.ms_steer_hp = s_hp_ / count;
    m.ms_delta_l = s_dl_ / count;
    m.ms_delta_h = s_dh_ / count;
    m.ms_lat = s_y2_ / count;
    m.ms_yaw = s_psi_ / count;
    m.mean_lat = s_y_ / count;
    m.sdlp = std::sqrt(std::max(0.0, m.ms_lat - m.mean_lat * m.mean_lat));
    m.max_abs_lat = max_abs_y_;
    m.lane_exceed_frac = static_cast<double>(out_of_lane_) / count;
    const double minutes = count * so_.dt_s / 60.0;
    m.srr = static_cast<double>(reversals_.count()) / minutes;
    m.srr_unfiltered = static_cast<double>(raw_reversals_.count()) / minutes;
    m.tlc_p50 = tlc_quantile(tlc_, 0.50);
    m.tlc_p05 = tlc_quantile(tlc_, 0.05);
    m.tlc_below_1s_frac = tlc_fraction_below_one_second(tlc_);
    m.lane_departures = static_cast<double>(departures_.count());
    m.lane_departure_mean_s =
        lane_departure_mean(departures_.count(), departures_.samples_over(), so_.dt_s);
  }

 private:
  const SimulationOptions& so_;
  double s_steer_ = 0, s_lp_ = 0, s_hp_ = 0, s_dl_ = 0, s_dh_ = 0, s_y2_ = 0, s_psi_ = 0, s_y_ = 0;
  double max_abs_y_ = 0;
  std::int64_t out_of_lane_ = 0, samples_ = 0;
  ReversalCounter raw_reversals_;
  SteeringReversals reversals_;
  Eigen::RowVectorXd c_vel_;
  double half_;
  TlcHistogram tlc_{};
  LaneDepartures departures_;
};

// The course's segments and gates over a run (segment_measures.hpp): a snapshot of the window's
// accumulators where each segment begins, the maximum |y| per segment, the sides of each cone
// lane hit.
class CourseTracker {
 public:
  CourseTracker(const ClosedLoop& loop, const RunOptions& ro, std::int64_t k_window,
                std::int64_t total) {
    segments_out_ = ro.segments;
    gates_out_ = ro.gates;
    const auto& course = loop.environment().course;
    if (!course || (!segments_out_ && !gates_out_)) return;
    const SimulationOptions& so = loop.options();
    steps_ =
        course_steps(*course, loop.speed_ft_per_s(), so.dt_s, so.vehicle_width_ft, k_window, total);
    dt_ = so.dt_s;
    if (!segments_out_) steps_.boundary.clear();
    if (!gates_out_) steps_.gates.clear();
    for (std::size_t i = 0; i < steps_.segments(); ++i) segments_out_[i] = SegmentMeasures{};
    if (gates_out_) *gates_out_ = GateMeasures{};
    snapshots_.resize(steps_.boundary.size());
    max_.assign(steps_.segments(), 0.0);
    hits_.assign(2 * steps_.gates.size(), false);
  }
  // Window step k, before its sample is added.
  void before(std::int64_t k, const Window& w) {
    while (next_ < steps_.boundary.size() && steps_.boundary[next_] == k)
      snapshots_[next_++] = w.snapshot();
  }
  // Window step k's lateral position.
  void sample(std::int64_t k, double y) {
    if (next_ > 0 && next_ <= max_.size()) max_[next_ - 1] = std::max(max_[next_ - 1], std::abs(y));
    for (std::size_t g = 0; g < steps_.gates.size(); ++g) {
      const CourseSteps::Gate& gate = steps_.gates[g];
      if (k < gate.begin || k >= gate.end) continue;
      hits_[2 * g] = hits_[2 * g] || y < gate.right_ft;
      hits_[2 * g + 1] = hits_[2 * g + 1] || y > gate.left_ft;
    }
  }
  void finish(const Window& w) {
    while (next_ < steps_.boundary.size()) snapshots_[next_++] = w.snapshot();
    for (std::size_t i = 0; i < steps_.segments(); ++i)
      segments_out_[i] = segment_between(snapshots_[i], snapshots_[i + 1], max_[i], dt_);
    if (gates_out_) {
      const auto hit = static_cast<double>(std::count(hits_.begin(), hits_.end(), true));
      *gates_out_ = {hit, hit == 0.0 ? 1.0 : 0.0};
    }
  }

 private:
  SegmentMeasures* segments_out_ = nullptr;
  GateMeasures* gates_out_ = nullptr;
  CourseSteps steps_;
  double dt_ = 0;
  std::vector<WindowSnapshot> snapshots_;
  std::vector<double> max_;
  std::vector<bool> hits_;
  std::size_t next_ = 0;
};

// The stepper for a state of N entries (N = Eigen::Dynamic: any size up to kMax). Fixed sizes
// let Eigen unroll and vectorise the matrix-vector products of the common loops.
template <int N>
RunMeasures run_impl(const ClosedLoop& loop, const RunKey& key, const RunOptions& ro) {
  constexpr int M = N == Eigen::Dynamic ? kMax : N;
  using Vec = Eigen::Matrix<double, N, 1, 0, M, 1>;
  using Mat = Eigen::Matrix<double, N, N, 0, M, M>;
  using MatU = Eigen::Matrix<double, N, 3, 0, M, 3>;
  using MatL = Eigen::Matrix<double, N, Eigen::Dynamic, 0, M, M>;
  using VecR = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;
  const SimulationOptions& so = loop.options();
  const Driver& d = loop.driver();
  const Eigen::Index n = loop.states();
  const Mat Ad = loop.Ad();
  const MatU Bd = loop.Bd();
  const MatL L = loop.L();
  const Eigen::Index r = L.cols();
  const Eigen::RowVectorXd &c_lat = loop.c_lat(), &c_yaw = loop.c_yaw();
  const Eigen::Index iym = loop.i_y_m(), idl = loop.i_delta_l(), ilp = loop.i_low_pass();
  const Eigen::RowVectorXd& c_gust = loop.c_gust();
  const double beta_dh = loop.c_delta_h()(loop.i_make_work() + 1);
  const Eigen::Index idh = loop.i_make_work() + 1;
  const bool det_gust = loop.environment().gust.kind == GustKind::kStep ||
                        loop.environment().gust.kind == GustKind::kSine;
  const std::vector<double> kappa = path_curvature(loop);  // empty: a straight road
  const bool path = !kappa.empty();
  const std::vector<double> ff = anticipation_per_step(loop);  // empty: none

  Vec x = initial_state<Vec>(loop, key, ro);
  ProcessNormals gauss(key, so.precision);
  VecR xi = VecR::Zero(r);
  Vec xn(n);

  const std::int64_t total = steps_per_run(so);
  const std::int64_t k_window = std::llround(so.warmup_s / so.dt_s);
  if (ro.history) ro.history->reserve(static_cast<std::size_t>(total));
  ReversalPrefilter prefilter(so.reversal_lowpass_hz, so.dt_s);
  Window window(loop);
  CourseTracker course(loop, ro, k_window, total);
  RunMeasures m;

  for (std::int64_t k = 0; k < total; ++k) {
    const double t = static_cast<double>(k) * so.dt_s;
    double y = 0, psi = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      y += c_lat(i) * x(i);
      psi += c_yaw(i) * x(i);
    }
    if (!std::isfinite(y) || !std::isfinite(psi) || std::abs(y) > so.divergence_bound_ft) {
      m.diverged = true;
      m.diverged_at_s = t;
      return m;
    }
    const double e = y - x(iym);
    double u0 = gated_correction(d, e, psi);
    if (!ff.empty()) u0 += ff[static_cast<std::size_t>(k)];
    const double ndet = det_gust ? loop.deterministic_gust(t) : 0.0;
    const double dl = x(idl), dh = beta_dh * x(idh), steer = dl + dh;
    if (ro.history) ro.history->record({t, y, psi, steer, dl, dh, x(iym), c_gust.dot(x) + ndet});
    // The pre-filter runs from the first step (settled by the window), at rest on its input.
    if (k == 0) prefilter.reset(steer);
    const double steer_f = prefilter.step(steer);
    if (k >= k_window) {
      course.before(k, window);
      window.add(y, psi, dl, dh, steer, steer_f, x(ilp), x);
      course.sample(k, y);
    }
    xn.noalias() = Ad * x;
    xn.noalias() += Bd.col(0) * u0;
    if (det_gust) xn.noalias() += Bd.col(1) * ndet;
    if (path) xn.noalias() += Bd.col(2) * kappa[static_cast<std::size_t>(k)];
    if (ro.noise) {
      for (Eigen::Index i = 0; i < r; ++i) xi(i) = gauss();
      xn.noalias() += L * xi;
    }
    x.swap(xn);
  }
  window.finish(m);
  course.finish(window);
  return m;
}

}  // namespace

RunMeasures simulate_run(const ClosedLoop& loop, const RunKey& key, const RunOptions& ro) {
  switch (loop.states()) {
    case 8:
      return run_impl<8>(loop, key, ro);  // double integrator
    case 10:
      return run_impl<10>(loop, key, ro);  // carson, bicycle
    default:
      return run_impl<Eigen::Dynamic>(loop, key, ro);
  }
}

void ScalarKernel::run(const ClosedLoop& loop, std::span<const RunKey> keys,
                       std::span<RunMeasures> out) const {
  if (keys.size() != out.size())
    throw std::invalid_argument("ScalarKernel::run: keys and out differ in size");
  engine::parallel_loop(tbb::blocked_range<std::size_t>(0, keys.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& rg) {
                          for (std::size_t i = rg.begin(); i != rg.end(); ++i)
                            out[i] = simulate_run(loop, keys[i]);
                        });
}

void validate_batch(const RunBatch& batch, std::size_t out_size, const char* who) {
  if (batch.keys.size() != out_size || batch.drivers.size() != out_size)
    throw std::invalid_argument(std::string(who) + ": drivers, keys and out differ in size");
  if (batch.plants.empty()) return;
  if (batch.plant_of.size() != out_size)
    throw std::invalid_argument(std::string(who) + ": plant_of and out differ in size");
  for (std::uint32_t p : batch.plant_of)
    if (p >= batch.plants.size())
      throw std::invalid_argument(std::string(who) + ": plant_of " + std::to_string(p) +
                                  " is not an index into " + std::to_string(batch.plants.size()) +
                                  " plants");
  const Vehicle& first = *batch.plants[0].vehicle;
  for (const Plant& p : batch.plants)
    if (p.vehicle->name() != first.name() || p.vehicle->states() != first.states())
      throw std::invalid_argument(std::string(who) + ": the plants' vehicles violate: one model (" +
                                  first.name() + ", " + std::to_string(first.states()) +
                                  " states) per batch; got " + p.vehicle->name() + ", " +
                                  std::to_string(p.vehicle->states()) + " states");
}

// The segment count of the batch's course (every plant's course, if plants is given); throws
// std::invalid_argument if the plants' courses differ in it (a CourseOutput has one count).
std::size_t course_segment_count(const RunBatch& batch) {
  const auto count = [](const Environment& e) {
    return e.course ? e.course->segments().size() : std::size_t{0};
  };
  if (batch.plants.empty()) return count(batch.environment);
  const std::size_t n = count(*batch.plants[0].environment);
  for (const Plant& p : batch.plants)
    if (count(*p.environment) != n)
      throw std::invalid_argument(
          "Kernel::run: the plants' courses violate: one segment count per batch with a "
          "CourseOutput; got " +
          std::to_string(n) + " and " + std::to_string(count(*p.environment)) + " segments");
  return n;
}

void check_course_output(const RunBatch& batch, std::size_t runs, const CourseOutput& course) {
  if (!course.segments.empty()) {
    const std::size_t n = course_segment_count(batch);
    if (course.segments.size() != runs * n)
      throw std::invalid_argument("Kernel::run: CourseOutput::segments holds " +
                                  std::to_string(course.segments.size()) + " entries, not runs (" +
                                  std::to_string(runs) + ") times segments (" + std::to_string(n) +
                                  ")");
  }
  if (!course.gates.empty() && course.gates.size() != runs)
    throw std::invalid_argument("Kernel::run: CourseOutput::gates holds " +
                                std::to_string(course.gates.size()) + " entries, not one per run");
}

void ScalarKernel::run(const RunBatch& batch, std::span<RunMeasures> out,
                       const CourseOutput& course) const {
  validate_batch(batch, out.size(), "ScalarKernel::run");
  check_course_output(batch, out.size(), course);
  const std::size_t n_seg = course.segments.empty() ? 0 : course_segment_count(batch);
  if (batch.options.precision != Precision::kDouble)
    throw std::invalid_argument(
        "SimulationOptions::precision = float violates: the scalar reference kernel runs "
        "double state only (the batched kernel runs both)");
  engine::parallel_loop(
      tbb::blocked_range<std::size_t>(0, out.size(), 1),
      [&](const tbb::blocked_range<std::size_t>& rg) {
        std::optional<ClosedLoop> loop;
        for (std::size_t i = rg.begin(); i != rg.end(); ++i) {
          // Consecutive replicates of one driver share its loop.
          if (!loop || i == rg.begin() || !same_bits(batch.drivers[i], batch.drivers[i - 1]) ||
              (!batch.plants.empty() && batch.plant_of[i] != batch.plant_of[i - 1]))
            loop.emplace(batch.vehicle_of(i), batch.drivers[i], batch.environment_of(i),
                         batch.options);
          RunOptions ro;
          if (n_seg > 0) ro.segments = &course.segments[i * n_seg];
          if (!course.gates.empty()) ro.gates = &course.gates[i];
          out[i] = simulate_run(*loop, batch.keys[i], ro);
        }
      });
}

namespace {
const BatchedKernel& default_batched() {
  static const BatchedKernel batched(kernel_path_from_environment());
  return batched;
}
}  // namespace

const Kernel& default_kernel() {
  return default_batched();
}

KernelPath default_kernel_path() {
  return default_batched().path();
}

}  // namespace drivepop::engine
