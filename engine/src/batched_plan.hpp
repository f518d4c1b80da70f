#pragma once
// Plain-array interface between the batched kernel's set-up (batched_kernel.cpp: Eigen, oneTBB)
// and its wide step loop (batched_body.inc, compiled once per instruction set). Plain structs
// only: the wide translation units must not instantiate any template the generic ones also
// instantiate (one definition rule; an AVX2 copy could be picked for a generic caller).

#include <cstdint>

namespace drivepop::engine::batched {

inline constexpr int kMaxLanes = 16;     // capacity of the per-lane arrays
inline constexpr int kLanesGeneric = 2;  // runs per lane group: one SSE2 vector of doubles
inline constexpr int kLanesAvx2 = 4;     // one AVX2 vector
inline constexpr int kLanesAvx512 = 8;   // one AVX-512 vector
// Float state: twice the lanes in the same registers.
inline constexpr int kLanesGenericF32 = 4;
inline constexpr int kLanesAvx2F32 = 8;
inline constexpr int kLanesAvx512F32 = 16;
inline constexpr int kMaxN = 12;      // ClosedLoop::kMaxStates
inline constexpr int kNormals = 5;    // ClosedLoop::kNoiseNormals
inline constexpr int kBlock = 32;     // steps of normals generated ahead of the step loop
inline constexpr int kTlcBins = 114;  // engine::kTlcBins (field_measures.hpp)
inline constexpr int kTlcLow = -7;    // engine::kTlcLowOctave

// What all lanes share: one layout of the loop (its non-zeros: the union over the lanes' loops),
// one environment's per-step arrays (deterministic gust, path curvature, feed-forward) and the
// options. The loop's numbers are per lane (Lanes), in this layout's order.
struct Plan {
  int n;
  // Ad in compressed rows (exact zeros dropped); noise factor F (n x 5, unit mean square per
  // source) likewise, its column j scaled per lane by the source's root mean square.
  int a_start[kMaxN + 1];
  int a_col[kMaxN * kMaxN];
  int f_start[kMaxN + 1];
  int f_col[kMaxN * kNormals];
  int lat_n, yaw_n;  // output rows y = c_lat x, psi = c_yaw x (non-zeros)
  int lat_i[kMaxN], yaw_i[kMaxN];
  int vel_n;  // lateral velocity dy/dt = c_vel x (non-zeros)
  int vel_i[kMaxN];
  int i_y_m, i_delta_l, i_low_pass, i_delta_h;
  const double* n_det;  // deterministic gust per step, or nullptr
  const double* path;   // the path's curvature per step (1/ft), or nullptr: a straight road
  const double* ff;     // the anticipation's feed-forward per step (deg), added to delta_L0, or
                        // nullptr: none
  // The course's segments and cone gates as window steps (engine::course_steps), shared by every
  // lane: n_bounds = segments + 1 boundaries (0: none), n_gates cone lanes (0: none), each
  // gate's steps [gate_begin, gate_end) and its edges moved in by half the vehicle width.
  int n_bounds, n_gates;
  const std::int64_t* seg_bound;
  const std::int64_t *gate_begin, *gate_end;
  const double *gate_right, *gate_left;
  std::int64_t total, k_window;
  double dt, bound, margin, gap;
  double half;                 // (lane width - vehicle width) / 2: TLC and departures
  double lp_b0, lp_b1, lp_b2;  // the reversal pre-filter's section (engine::Butterworth2),
  double lp_a1, lp_a2;         // applied twice
  bool noise;
};

// Per-lane inputs: the driver, its loop's numbers in the Plan's layout (a lane's loop may be on
// its own vehicle; an entry of the layout its loop lacks is 0), the initial state and stream.
struct Lanes {
  double k_y[kMaxLanes], k_psi[kMaxLanes], y0[kMaxLanes], psi0[kMaxLanes];
  double s_dh[kMaxLanes], s_ym[kMaxLanes];  // root mean squares of make-work and drift
  double s_gust[kMaxLanes];                 // root mean square of the noise gust (0 if none)
  double a_val[kMaxN * kMaxN][kMaxLanes];   // Ad at Plan::a_col
  double f_val[kMaxN * kNormals][kMaxLanes];
  // Held inputs: delta_L0, the deterministic gust and the path's curvature (ClosedLoop::Bd).
  double bd0[kMaxN][kMaxLanes], bd1[kMaxN][kMaxLanes], bd2[kMaxN][kMaxLanes];
  double lat_v[kMaxN][kMaxLanes], yaw_v[kMaxN][kMaxLanes], vel_v[kMaxN][kMaxLanes];
  double beta_dh[kMaxLanes];  // delta_H = beta_dh * x[i_delta_h]
  double x0[kMaxN][kMaxLanes];
  std::uint64_t rng[4][kMaxLanes];  // xoshiro256+ state of each lane's process stream
  bool per_lane;  // the lanes' loops differ (else every lane has lane 0's numbers)
};

// Per-lane raw results over the window (diverged_at is NaN unless the lane diverged): sums,
// counts (reversals: filtered, J2944; reversals_raw: the earlier counter; departures and
// samples over an edge) and the TLC histogram.
struct Sums {
  double steer[kMaxLanes], lp[kMaxLanes], hp[kMaxLanes], dl[kMaxLanes], dh[kMaxLanes],
      y2[kMaxLanes], psi2[kMaxLanes], y[kMaxLanes], max_abs_y[kMaxLanes], out_of_lane[kMaxLanes],
      reversals[kMaxLanes], reversals_raw[kMaxLanes], departures[kMaxLanes], over_edge[kMaxLanes];
  std::int64_t tlc[kMaxLanes][kTlcBins];  // TLC histogram (engine::tlc_bin)
  double diverged_at[kMaxLanes];
  std::int64_t samples;
  // The course's per-segment snapshots and gates (a buffer of the caller's, when the plan has
  // boundaries or gates): at boundary j (before its step's sample) the window's sums of y, y^2,
  // departures, samples over an edge and filtered reversals, lane l of field f in
  // snap[(j * kSnapFields + f) * kMaxLanes + l], its TLC histograms in
  // snap_tlc[(j * kMaxLanes + l) * kTlcBins + b] and its sample count in snap_samples[j];
  // segment j's max |y| in seg_max[j * kMaxLanes + l]; cone lane g's right and left side hit
  // (0 or 1) in hits[(2 g + side) * kMaxLanes + l].
  double* snap;
  std::int64_t* snap_tlc;
  std::int64_t* snap_samples;
  double* seg_max;
  double* hits;
};
inline constexpr int kSnapFields = 5;

// Entry points of the wide step loop, per instruction set and state precision (_f32: float
// state with double sums; batched_body.inc).
using RunLanes = void (*)(const Plan&, const Lanes&, Sums&);
void run_lanes_generic(const Plan& p, const Lanes& in, Sums& out);
void run_lanes_generic_f32(const Plan& p, const Lanes& in, Sums& out);
#if defined(DRIVEPOP_HAVE_AVX2_PATH)
void run_lanes_avx2(const Plan& p, const Lanes& in, Sums& out);
void run_lanes_avx2_f32(const Plan& p, const Lanes& in, Sums& out);
#endif
#if defined(DRIVEPOP_HAVE_AVX512_PATH)
void run_lanes_avx512(const Plan& p, const Lanes& in, Sums& out);
void run_lanes_avx512_f32(const Plan& p, const Lanes& in, Sums& out);
#endif

}  // namespace drivepop::engine::batched
