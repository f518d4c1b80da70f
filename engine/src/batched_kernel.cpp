// The batched kernel's set-up: groups a batch by tau, turns each group's loop into a Plan of
// plain arrays, fills lane groups (padding a partial group with copies of its last run, whose
// results are dropped) and calls the wide step loop of the dispatched instruction set.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "batched_plan.hpp"
#include "drivepop/engine/field_measures.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/stepper.hpp"
#include "normal_math.hpp"

namespace drivepop::engine {

namespace {

using batched::kMaxN;
using batched::kNormals;

static_assert(kMaxN == ClosedLoop::kMaxStates && kNormals == ClosedLoop::kNoiseNormals);
static_assert(batched::kTlcBins == kTlcBins && batched::kTlcLow == kTlcLowOctave &&
              kTlcBinsPerOctave == 8);

// Runs on one loop: one plant (vehicle and environment) and one tau. Its loop's noise factor
// (n x 5, the gust's columns 0 without a noise gust) and lateral-velocity row, once.
struct Group {
  ClosedLoop loop;
  Eigen::MatrixXd Fu;
  Eigen::RowVectorXd c_vel;
  std::vector<std::size_t> runs;  // indices into the batch
};

// The per-step arrays of a loop (each empty when absent): the deterministic gust, the path's
// curvature and the anticipation's feed-forward.
struct SharedInputs {
  std::vector<double> n_det, path, ff;
  // The course's segment boundaries and gates as steps (empty unless asked for).
  std::vector<std::int64_t> bound, gate_begin, gate_end;
  std::vector<double> gate_right, gate_left;
};

// The course's boundaries (if segments are asked for) and gates (if gates are) as steps of the
// loop's run: they depend on its plant's course and speed.
void course_inputs(const ClosedLoop& probe, const CourseOutput& out, SharedInputs& in) {
  const auto& course = probe.environment().course;
  if (!course) return;
  const SimulationOptions& so = probe.options();
  const CourseSteps cs = course_steps(*course, probe.speed_ft_per_s(), so.dt_s, so.vehicle_width_ft,
                                      std::llround(so.warmup_s / so.dt_s), steps_per_run(so));
  if (!out.segments.empty()) in.bound = cs.boundary;
  if (out.gates.empty()) return;
  for (const CourseSteps::Gate& g : cs.gates) {
    in.gate_begin.push_back(g.begin);
    in.gate_end.push_back(g.end);
    in.gate_right.push_back(g.right_ft);
    in.gate_left.push_back(g.left_ft);
  }
}

// One lane group's buffers for the course's snapshots and gates (batched::Sums's pointers).
struct CourseBuffers {
  std::vector<double> snap, seg_max, hits;
  std::vector<std::int64_t> snap_tlc, snap_samples;
  CourseBuffers(const batched::Plan& p, batched::Sums& s) {
    const auto nb = static_cast<std::size_t>(p.n_bounds);
    const auto lanes = static_cast<std::size_t>(batched::kMaxLanes);
    snap.resize(nb * batched::kSnapFields * lanes);
    snap_tlc.resize(nb * lanes * batched::kTlcBins);
    snap_samples.resize(nb);
    seg_max.resize((nb > 0 ? nb - 1 : 0) * lanes);
    hits.resize(2 * static_cast<std::size_t>(p.n_gates) * lanes);
    s.snap = snap.data();
    s.snap_tlc = snap_tlc.data();
    s.snap_samples = snap_samples.data();
    s.seg_max = seg_max.data();
    s.hits = hits.data();
  }
};

// Lane l's segments and gates from its group's buffers (NaN if it diverged).
void finish_course(const batched::Plan& p, const batched::Sums& s, int l, double dt,
                   SegmentMeasures* segments, GateMeasures* gates) {
  const bool diverged = !std::isnan(s.diverged_at[l]);
  const auto lane = static_cast<std::size_t>(l);
  if (segments != nullptr)
    for (int j = 0; j + 1 < p.n_bounds; ++j) {
      segments[j] = SegmentMeasures{};
      if (diverged) continue;
      WindowSnapshot w[2];
      for (int e = 0; e < 2; ++e) {
        const auto at =
            static_cast<std::size_t>((j + e) * batched::kSnapFields) * batched::kMaxLanes;
        const double* v = s.snap + at + lane;
        w[e].y = v[0];
        w[e].y2 = v[batched::kMaxLanes];
        w[e].departures = v[2 * batched::kMaxLanes];
        w[e].over_edge = v[3 * batched::kMaxLanes];
        w[e].reversals = v[4 * batched::kMaxLanes];
        w[e].samples = s.snap_samples[j + e];
        const std::int64_t* h =
            s.snap_tlc + (static_cast<std::size_t>(j + e) * batched::kMaxLanes + lane) * kTlcBins;
        std::copy(h, h + kTlcBins, w[e].tlc.begin());
      }
      segments[j] = segment_between(w[0], w[1], s.seg_max[j * batched::kMaxLanes + l], dt);
    }
  if (gates == nullptr) return;
  *gates = GateMeasures{};
  if (diverged) return;
  double hit = 0.0;
  for (int g = 0; g < 2 * p.n_gates; ++g) hit += s.hits[g * batched::kMaxLanes + l];
  *gates = {hit, hit == 0.0 ? 1.0 : 0.0};
}

SharedInputs shared_inputs(const ClosedLoop& loop, const Environment& env,
                           const CourseOutput& out) {
  SharedInputs in;
  if (env.gust.kind == GustKind::kStep || env.gust.kind == GustKind::kSine) {
    in.n_det.resize(static_cast<std::size_t>(steps_per_run(loop.options())));
    for (std::size_t k = 0; k < in.n_det.size(); ++k)
      in.n_det[k] = loop.deterministic_gust(static_cast<double>(k) * loop.options().dt_s);
  }
  in.path = path_curvature(loop);  // empty: a straight road
  in.ff = anticipation_per_step(loop);
  course_inputs(loop, out, in);
  return in;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Plants may share a class only where every per-step input is the same, the course's segment
// boundaries and gates included.
bool same_inputs(const SharedInputs& a, const SharedInputs& b) {
  return same_bits(a.n_det, b.n_det) && same_bits(a.path, b.path) && same_bits(a.ff, b.ff) &&
         same_bits(a.bound, b.bound) && same_bits(a.gate_begin, b.gate_begin) &&
         same_bits(a.gate_end, b.gate_end) && same_bits(a.gate_right, b.gate_right) &&
         same_bits(a.gate_left, b.gate_left);
}

// Groups whose loops share a layout (state count and the indices the step reads) and per-step
// inputs: one Plan over the union of their non-zeros, its lanes filled from any of its runs.
struct Class {
  batched::Plan plan;
  SharedInputs shared;
  std::vector<std::size_t> groups;
  std::vector<std::pair<std::size_t, std::size_t>> runs;  // (group, index into the batch)
};

bool same_layout(const ClosedLoop& a, const ClosedLoop& b) {
  return a.states() == b.states() && a.i_y_m() == b.i_y_m() && a.i_delta_l() == b.i_delta_l() &&
         a.i_low_pass() == b.i_low_pass() && a.i_make_work() == b.i_make_work();
}

// Where some loop of the class has a non-zero (1) in Ad, F and the output and lateral-velocity
// rows.
struct UnionMask {
  Eigen::ArrayXXd a, f;
  Eigen::ArrayXd vel, lat, yaw;
  UnionMask(const std::vector<Group>& groups, const Class& cl) {
    const Eigen::Index n = groups[cl.groups[0]].loop.states();
    a = Eigen::ArrayXXd::Zero(n, n);
    f = Eigen::ArrayXXd::Zero(n, kNormals);
    vel = lat = yaw = Eigen::ArrayXd::Zero(n);
    for (std::size_t g : cl.groups) {
      const Group& gr = groups[g];
      a = a.max((gr.loop.Ad().array() != 0.0).cast<double>());
      f = f.max((gr.Fu.array() != 0.0).cast<double>());
      vel = vel.max((gr.c_vel.transpose().array() != 0.0).cast<double>());
      lat = lat.max((gr.loop.c_lat().transpose().array() != 0.0).cast<double>());
      yaw = yaw.max((gr.loop.c_yaw().transpose().array() != 0.0).cast<double>());
    }
  }
};

void fill_options(const SimulationOptions& so, batched::Plan& p) {
  p.total = steps_per_run(so);
  p.k_window = std::llround(so.warmup_s / so.dt_s);
  p.dt = so.dt_s;
  p.bound = so.divergence_bound_ft;
  p.margin = so.lane_margin_ft;
  p.gap = so.reversal_gap_deg;
  p.half = 0.5 * (so.lane_width_ft - so.vehicle_width_ft);
  const Butterworth2 lp = Butterworth2::design(so.reversal_lowpass_hz, so.dt_s);
  p.lp_b0 = lp.b0;
  p.lp_b1 = lp.b1;
  p.lp_b2 = lp.b2;
  p.lp_a1 = lp.a1;
  p.lp_a2 = lp.a2;
}

// The plan's layout (the union of the class's loops' non-zeros: Ad and F in compressed rows,
// the output and lateral-velocity rows), per-step arrays and options.
void fill_plan(const std::vector<Group>& groups, const Class& cl, batched::Plan& p) {
  std::memset(&p, 0, sizeof p);
  const ClosedLoop& loop = groups[cl.groups[0]].loop;
  const Eigen::Index n = loop.states();
  p.n = static_cast<int>(n);
  const UnionMask m(groups, cl);
  int na = 0, nf = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    p.a_start[i] = na;
    p.f_start[i] = nf;
    for (Eigen::Index j = 0; j < n; ++j)
      if (m.a(i, j) != 0.0) p.a_col[na++] = static_cast<int>(j);
    for (Eigen::Index j = 0; j < kNormals; ++j)
      if (m.f(i, j) != 0.0) p.f_col[nf++] = static_cast<int>(j);
    if (m.vel(i) != 0.0) p.vel_i[p.vel_n++] = static_cast<int>(i);
    if (m.lat(i) != 0.0) p.lat_i[p.lat_n++] = static_cast<int>(i);
    if (m.yaw(i) != 0.0) p.yaw_i[p.yaw_n++] = static_cast<int>(i);
  }
  p.a_start[n] = na;
  p.f_start[n] = nf;
  p.i_y_m = static_cast<int>(loop.i_y_m());
  p.i_delta_l = static_cast<int>(loop.i_delta_l());
  p.i_low_pass = static_cast<int>(loop.i_low_pass());
  p.i_delta_h = static_cast<int>(loop.i_make_work() + 1);
  const auto data_or_null = [](const auto& v) { return v.empty() ? nullptr : v.data(); };
  const SharedInputs& in = cl.shared;
  p.n_det = data_or_null(in.n_det);
  p.path = data_or_null(in.path);
  p.ff = data_or_null(in.ff);
  p.n_bounds = static_cast<int>(in.bound.size());
  p.n_gates = static_cast<int>(in.gate_begin.size());
  p.seg_bound = data_or_null(in.bound);
  p.gate_begin = data_or_null(in.gate_begin);
  p.gate_end = data_or_null(in.gate_end);
  p.gate_right = data_or_null(in.gate_right);
  p.gate_left = data_or_null(in.gate_left);
  fill_options(loop.options(), p);
}

// Lane l's loop numbers in the plan's layout (+0 where its loop has a zero).
void fill_numbers(const batched::Plan& p, const Group& g, int l, batched::Lanes& in) {
  const auto nz = [](double v) { return v != 0.0 ? v : 0.0; };
  const ClosedLoop& loop = g.loop;
  for (int i = 0; i < p.n; ++i) {
    for (int k = p.a_start[i]; k < p.a_start[i + 1]; ++k)
      in.a_val[k][l] = nz(loop.Ad()(i, p.a_col[k]));
    for (int k = p.f_start[i]; k < p.f_start[i + 1]; ++k) in.f_val[k][l] = nz(g.Fu(i, p.f_col[k]));
    in.bd0[i][l] = loop.Bd()(i, 0);
    in.bd1[i][l] = loop.Bd()(i, 1);
    in.bd2[i][l] = loop.Bd()(i, 2);
  }
  for (int k = 0; k < p.vel_n; ++k) in.vel_v[k][l] = nz(g.c_vel(p.vel_i[k]));
  for (int k = 0; k < p.lat_n; ++k) in.lat_v[k][l] = nz(loop.c_lat()(p.lat_i[k]));
  for (int k = 0; k < p.yaw_n; ++k) in.yaw_v[k][l] = nz(loop.c_yaw()(p.yaw_i[k]));
  in.beta_dh[l] = loop.c_delta_h()(loop.i_make_work() + 1);
  in.s_gust[l] = std::sqrt(loop.ms_gust());
}

// Lane l of `in` runs driver d under key k on group g's loop: its numbers, gains, noise scales,
// the stationary initial draw of its noise filters (as simulate_run draws it) and its process
// stream's generator state.
void fill_lane(const batched::Plan& p, const Group& gr, const Driver& d, const RunKey& key, int l,
               batched::Lanes& in) {
  const ClosedLoop& loop = gr.loop;
  fill_numbers(p, gr, l, in);
  in.k_y[l] = d.k_y;
  in.k_psi[l] = d.k_psi;
  in.y0[l] = d.y0;
  in.psi0[l] = d.psi0;
  const double s_dh = std::sqrt(d.ms_delta_h), s_ym = std::sqrt(d.ms_y_m);
  in.s_dh[l] = s_dh;
  in.s_ym[l] = s_ym;
  const Eigen::Index n = loop.states(), imw = loop.i_make_work();
  const Eigen::MatrixXd& g = loop.unit_noise().initial_gust;
  Eigen::MatrixXd L0 = Eigen::MatrixXd::Zero(n, 3 + g.cols());
  L0.block(imw, 0, 2, 2) = s_dh * loop.unit_noise().initial_make_work;
  L0(loop.i_y_m(), 2) = s_ym;
  L0.rightCols(g.cols()) = std::sqrt(loop.ms_gust()) * g;
  NormalStream g0(key, Stream::kInitialState);
  Eigen::VectorXd z(L0.cols());
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = g0();
  const Eigen::VectorXd x0 = L0 * z;
  for (Eigen::Index i = 0; i < kMaxN; ++i) in.x0[i][l] = i < n ? x0(i) : 0.0;
  std::uint64_t s[4];
  xoshiro_seed(stream_seed(key, Stream::kProcess), s);
  for (int w = 0; w < 4; ++w) in.rng[w][l] = s[w];
}

// The batch's runs by loop: by plant, then by tau (by value, bit for bit), in order of first run.
std::vector<Group> make_groups(const RunBatch& batch) {
  std::map<std::pair<std::uint32_t, std::uint64_t>, std::size_t> index;
  std::vector<Group> groups;
  for (std::size_t i = 0; i < batch.drivers.size(); ++i) {
    const std::uint32_t plant = batch.plants.empty() ? 0 : batch.plant_of[i];
    auto [it, fresh] = index.try_emplace(
        {plant, std::bit_cast<std::uint64_t>(batch.drivers[i].tau)}, groups.size());
    if (fresh) {
      ClosedLoop loop(batch.vehicle_of(i), batch.drivers[i], batch.environment_of(i),
                      batch.options);
      const ClosedLoop::NoiseFactors& u = loop.unit_noise();
      Eigen::MatrixXd Fu(loop.states(), kNormals);
      Fu << u.make_work, u.drift, u.gust;
      if (!(loop.ms_gust() > 0.0)) Fu.rightCols(kNormals - 3).setZero();
      Eigen::RowVectorXd c_vel = lateral_velocity_row(loop);
      groups.push_back(Group{std::move(loop), std::move(Fu), std::move(c_vel), {}});
    }
    groups[it->second].runs.push_back(i);
  }
  return groups;
}

// The groups by class (layout and per-step inputs), each class's runs group by group, and its
// plan. The per-step arrays depend on the plant only (not on the driver): once per plant.
std::vector<Class> make_classes(const RunBatch& batch, const CourseOutput& out,
                                const std::vector<Group>& groups) {
  std::vector<Class> classes;
  std::map<std::uint32_t, std::size_t> class_of_plant;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const Group& gr = groups[g];
    const std::uint32_t plant = batch.plants.empty() ? 0 : batch.plant_of[gr.runs[0]];
    auto [it, fresh] = class_of_plant.try_emplace(plant, classes.size());
    if (fresh) {
      SharedInputs in = shared_inputs(gr.loop, batch.environment_of(gr.runs[0]), out);
      std::size_t c = 0;
      while (c < classes.size() && !(same_layout(groups[classes[c].groups[0]].loop, gr.loop) &&
                                     same_inputs(classes[c].shared, in)))
        ++c;
      if (c == classes.size()) {
        classes.emplace_back();
        classes.back().shared = std::move(in);
      }
      it->second = c;
    }
    Class& cl = classes[it->second];
    cl.groups.push_back(g);
    for (std::size_t i : gr.runs) cl.runs.emplace_back(g, i);
  }
  for (Class& cl : classes) fill_plan(groups, cl, cl.plan);
  return classes;
}

RunMeasures finish(const batched::Sums& s, int l, double dt) {
  RunMeasures m;
  if (!std::isnan(s.diverged_at[l])) {
    m.diverged = true;
    m.diverged_at_s = s.diverged_at[l];
    return m;
  }
  m.samples = s.samples;
  if (s.samples > 0) {
    const double count = static_cast<double>(s.samples);
    m.ms_steer = s.steer[l] / count;
    m.ms_steer_lp = s.lp[l] / count;
    m.ms_steer_hp = s.hp[l] / count;
    m.ms_delta_l = s.dl[l] / count;
    m.ms_delta_h = s.dh[l] / count;
    m.ms_lat = s.y2[l] / count;
    m.ms_yaw = s.psi2[l] / count;
    m.mean_lat = s.y[l] / count;
    m.sdlp = std::sqrt(std::max(0.0, m.ms_lat - m.mean_lat * m.mean_lat));
    m.max_abs_lat = s.max_abs_y[l];
    m.lane_exceed_frac = s.out_of_lane[l] / count;
    const double minutes = count * dt / 60.0;
    m.srr = s.reversals[l] / minutes;
    m.srr_unfiltered = s.reversals_raw[l] / minutes;
    TlcHistogram h;
    for (int b = 0; b < kTlcBins; ++b) h[static_cast<std::size_t>(b)] = s.tlc[l][b];
    m.tlc_p50 = tlc_quantile(h, 0.50);
    m.tlc_p05 = tlc_quantile(h, 0.05);
    m.tlc_below_1s_frac = tlc_fraction_below_one_second(h);
    m.lane_departures = s.departures[l];
    m.lane_departure_mean_s = lane_departure_mean(static_cast<std::int64_t>(s.departures[l]),
                                                  static_cast<std::int64_t>(s.over_edge[l]), dt);
  }
  return m;
}

// "generic, avx2, avx512" as far as this build and CPU support them.
std::string available_paths() {
  std::string s = "generic";
  if (BatchedKernel::avx2_available()) s += ", avx2";
  if (BatchedKernel::avx512_available()) s += ", avx512";
  return s;
}

}  // namespace

bool BatchedKernel::avx2_available() {
#if defined(DRIVEPOP_HAVE_AVX2_PATH)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

bool BatchedKernel::avx512_available() {
#if defined(DRIVEPOP_HAVE_AVX512_PATH)
  __builtin_cpu_init();
  return avx2_available() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

bool BatchedKernel::available(KernelPath p) {
  switch (p) {
    case KernelPath::kAvx512:
      return avx512_available();
    case KernelPath::kAvx2:
      return avx2_available();
    default:
      return true;
  }
}

KernelPath BatchedKernel::best_path() {
  return avx512_available() ? KernelPath::kAvx512
         : avx2_available() ? KernelPath::kAvx2
                            : KernelPath::kGeneric;
}

const char* to_string(KernelPath p) {
  switch (p) {
    case KernelPath::kGeneric:
      return "generic";
    case KernelPath::kAvx2:
      return "avx2";
    case KernelPath::kAvx512:
      return "avx512";
    default:
      return "auto";
  }
}

KernelPath kernel_path_from_environment() {
  const char* v = std::getenv(kSimdPathVariable);
  const std::string value = v ? v : "";
  if (value.empty()) return KernelPath::kAuto;
  for (KernelPath p : {KernelPath::kGeneric, KernelPath::kAvx2, KernelPath::kAvx512})
    if (value == to_string(p)) {
      if (BatchedKernel::available(p)) return p;
      throw std::invalid_argument(
          std::string(kSimdPathVariable) + " = \"" + value +
          "\" violates: a path this build and CPU support (" +
          (p == KernelPath::kAvx512 ? "AVX-512 F, DQ, BW and VL" : "AVX2 and FMA") +
          " missing; available: " + available_paths() + ")");
    }
  throw std::invalid_argument(std::string(kSimdPathVariable) + " = \"" + value +
                              "\" violates: one of generic, avx2, avx512 (or unset: the widest "
                              "available; available here: " +
                              available_paths() + ")");
}

BatchedKernel::BatchedKernel(KernelPath path) : path_(path) {
  if (path_ == KernelPath::kAuto) path_ = best_path();
  if (!available(path_))
    throw std::invalid_argument(
        std::string("kernel path ") + to_string(path_) +
        ": not available (this build or CPU lacks " +
        (path_ == KernelPath::kAvx512 ? "AVX-512 F, DQ, BW and VL" : "AVX2 + FMA") + ")");
}

const char* BatchedKernel::name() const {
  switch (path_) {
    case KernelPath::kAvx512:
      return "batched-avx512";
    case KernelPath::kAvx2:
      return "batched-avx2";
    default:
      return "batched-generic";
  }
}

void BatchedKernel::run(const RunBatch& batch, std::span<RunMeasures> out,
                        const CourseOutput& course) const {
  validate_batch(batch, out.size(), "BatchedKernel::run");
  check_course_output(batch, out.size(), course);
  if (out.empty()) return;
  const bool f32 = batch.options.precision == Precision::kFloat;
  batched::RunLanes fn = f32 ? batched::run_lanes_generic_f32 : batched::run_lanes_generic;
  std::size_t lanes = f32 ? batched::kLanesGenericF32 : batched::kLanesGeneric;
#if defined(DRIVEPOP_HAVE_AVX2_PATH)
  if (path_ == KernelPath::kAvx2) {
    fn = f32 ? batched::run_lanes_avx2_f32 : batched::run_lanes_avx2;
    lanes = f32 ? batched::kLanesAvx2F32 : batched::kLanesAvx2;
  }
#endif
#if defined(DRIVEPOP_HAVE_AVX512_PATH)
  if (path_ == KernelPath::kAvx512) {
    fn = f32 ? batched::run_lanes_avx512_f32 : batched::run_lanes_avx512;
    lanes = f32 ? batched::kLanesAvx512F32 : batched::kLanesAvx512;
  }
#endif
  for (const Driver& d : batch.drivers) validate(d);

  const std::size_t n_seg = course.segments.empty() ? 0 : course_segment_count(batch);
  std::vector<Group> groups = make_groups(batch);
  std::vector<Class> classes = make_classes(batch, course, groups);
  struct Task {
    std::size_t cls, first;
  };
  std::vector<Task> tasks;
  for (std::size_t c = 0; c < classes.size(); ++c)
    for (std::size_t f = 0; f < classes[c].runs.size(); f += lanes) tasks.push_back({c, f});

  engine::parallel_loop(std::size_t{0}, tasks.size(), [&](std::size_t t) {
    const Class& cl = classes[tasks[t].cls];
    const std::size_t first = tasks[t].first;
    const std::size_t real = std::min(lanes, cl.runs.size() - first);
    batched::Lanes in;
    in.per_lane = false;
    for (int l = 0; l < static_cast<int>(lanes); ++l) {
      const auto [g, i] =
          cl.runs[first + std::min<std::size_t>(static_cast<std::size_t>(l), real - 1)];
      fill_lane(cl.plan, groups[g], batch.drivers[i], batch.keys[i], l, in);
      in.per_lane = in.per_lane || g != cl.runs[first].first;
    }
    batched::Sums sums;
    std::optional<CourseBuffers> buffers;
    if (cl.plan.n_bounds > 0 || cl.plan.n_gates > 0) buffers.emplace(cl.plan, sums);
    fn(cl.plan, in, sums);
    for (std::size_t l = 0; l < real; ++l) {
      const std::size_t i = cl.runs[first + l].second;
      out[i] = finish(sums, static_cast<int>(l), batch.options.dt_s);
      if (batch.environment_of(i).course && (n_seg > 0 || !course.gates.empty()))
        finish_course(cl.plan, sums, static_cast<int>(l), batch.options.dt_s,
                      n_seg > 0 ? &course.segments[i * n_seg] : nullptr,
                      course.gates.empty() ? nullptr : &course.gates[i]);
    }
  });
}

}  // namespace drivepop::engine
