// The batched kernel's wide step loop, included by batched_generic.cpp (baseline x86-64) and
// batched_avx2.cpp (-mavx2 -mfma) with DRIVEPOP_RUN_LANES naming the entry point. kLanes runs
// advance together, one per lane of GCC vector types on plain arrays; every lane executes the
// same instruction sequence, so a run's result does not depend on its lane, its lane group or
// the batch (a lane that diverges is frozen at zero; the others never see it).
//
// No Eigen, no standard-library templates: see batched_plan.hpp.

#include "batched_plan.hpp"
#include "normal_math.hpp"

namespace drivepop::engine::batched {
namespace {

using F = VD;
constexpr int kLanes = DRIVEPOP_LANES;
static_assert(kLanes <= kMaxLanes);

inline F splat(double c) {
  return RealTraits<F>::splat(c);
}
inline F load(const double* p) {
  F v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(double* p, F v) {
  std::memcpy(p, &v, sizeof v);
}
inline VU load_u(const std::uint64_t* p) {
  VU v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline F vabs(F v) {
  return (F)((VU)v & (VU{} + 0x7FFFFFFFFFFFFFFFULL));
}
#if DRIVEPOP_LANES == 4
inline bool any(VI m) {
  return _mm256_movemask_pd((__m256d)m) != 0;
}
#elif defined(__SSE2__)
inline bool any(VI m) {
  return _mm_movemask_pd((__m128d)m) != 0;
}
#else
inline bool any(VI m) {
  return (m[0] | m[1]) != 0;
}
#endif

// The streaming reversal counter of stepper.cpp, one per lane, without branches.
struct Reversals {
  F lo, hi, ext, dir, count;
  void first(F s) {
    lo = s;
    hi = s;
  }
  void add(F s, F gap) {
    const F zero = splat(0.0);
    const VI z = dir == zero, p = dir > zero, n = dir < zero;
    lo = z ? ((s < lo) ? s : lo) : lo;
    hi = z ? ((hi < s) ? s : hi) : hi;
    const VI zu = z & (s - lo >= gap);
    const VI zd = z & ~zu & (hi - s >= gap);
    const VI pe = p & (s > ext);
    const VI pr = p & ~pe & (ext - s >= gap);
    const VI ne = n & (s < ext);
    const VI nr = n & ~ne & (s - ext >= gap);
    ext = (zu | zd | pe | pr | ne | nr) ? s : ext;
    count = (pr | nr) ? count + splat(1.0) : count;
    dir = (zu | nr) ? splat(1.0) : ((zd | pr) ? splat(-1.0) : dir);
  }
};

}  // namespace

void DRIVEPOP_RUN_LANES(const Plan& p, const Lanes& in, Sums& out) {
  const int n = p.n;
  F x[kMaxN], xn[kMaxN];
  for (int i = 0; i < kMaxN; ++i) x[i] = i < n ? load(in.x0[i]) : splat(0.0);
  const F k_y = load(in.k_y), k_psi = load(in.k_psi), y0 = load(in.y0), psi0 = load(in.psi0);
  const F scale[kNormals] = {load(in.s_dh), load(in.s_dh), load(in.s_ym), splat(p.s_gust),
                             splat(p.s_gust)};
  Xoshiro256Plus<VU> gen{load_u(in.rng[0]), load_u(in.rng[1]), load_u(in.rng[2]),
                         load_u(in.rng[3])};
  F normals[kBlock * kNormals];
  int next_step = kBlock;  // index into normals, in steps

  const F bound = splat(p.bound), margin = splat(p.margin), gap = splat(p.gap),
          beta_dh = splat(p.beta_dh), zero = splat(0.0);
  F s_steer = zero, s_lp = zero, s_hp = zero, s_dl = zero, s_dh = zero, s_y2 = zero, s_psi = zero,
    s_y = zero, max_abs_y = zero, out_of_lane = zero;
  Reversals rev{zero, zero, zero, zero, zero};
  F diverged_at = splat(__builtin_nan(""));
  VI alive = VI{} - 1;
  std::int64_t samples = 0;

  for (std::int64_t k = 0; k < p.total; ++k) {
    const double t = static_cast<double>(k) * p.dt;
    F y = zero, psi = zero;
    for (int j = 0; j < p.lat_n; ++j) y = y + splat(p.lat_v[j]) * x[p.lat_i[j]];
    for (int j = 0; j < p.yaw_n; ++j) psi = psi + splat(p.yaw_v[j]) * x[p.yaw_i[j]];
    // Divergence: non-finite y or psi, or |y| beyond the bound (x - x == 0 iff x is finite).
    const VI ok = ((y - y) == zero) & ((psi - psi) == zero) & (vabs(y) <= bound);
    const VI bad = ~ok & alive;
    if (any(bad)) {
      std::int64_t left = 0;
      for (int l = 0; l < kLanes; ++l) {
        if (bad[l]) {
          diverged_at[l] = t;
          alive[l] = 0;
          for (int i = 0; i < kMaxN; ++i) x[i][l] = 0.0;
        }
        left |= alive[l];
      }
      if (left == 0) break;
      y = (F)((VU)y & (VU)alive);
      psi = (F)((VU)psi & (VU)alive);
    }
    // Eq. 5, gates as in gated_correction (a NaN signal switches its term on).
    const F e = y - x[p.i_y_m];
    F u = ((e < y0) & (-e < y0)) ? zero : zero - k_y * e;
    u = ((psi < psi0) & (-psi < psi0)) ? u : u - k_psi * psi;

    if (k >= p.k_window) {
      const F dl = x[p.i_delta_l], dh = beta_dh * x[p.i_delta_h], steer = dl + dh;
      const F lp = x[p.i_low_pass], hp = steer - lp, ay = vabs(y);
      s_steer += steer * steer;
      s_lp += lp * lp;
      s_hp += hp * hp;
      s_dl += dl * dl;
      s_dh += dh * dh;
      s_y2 += y * y;
      s_psi += psi * psi;
      s_y += y;
      max_abs_y = (max_abs_y < ay) ? ay : max_abs_y;
      out_of_lane = (ay > margin) ? out_of_lane + splat(1.0) : out_of_lane;
      if (k == p.k_window)
        rev.first(steer);
      else
        rev.add(steer, gap);
      ++samples;
    }

    if (next_step == kBlock) {  // refill: normal 5k + j of the lane's stream in step k, slot j
      for (int i = 0; i < kBlock * kNormals; i += 2) {
        const VU a = gen.next();
        const VU b = gen.next();
        normal_pair<F>(a, b, normals[i], normals[i + 1]);
      }
      next_step = 0;
    }
    F w[kNormals];
    for (int j = 0; j < kNormals; ++j) w[j] = scale[j] * normals[next_step * kNormals + j];
    ++next_step;

    const F nd = splat(p.n_det ? p.n_det[k] : 0.0);
    for (int i = 0; i < n; ++i) {
      F acc = zero;
      for (int j = p.a_start[i]; j < p.a_start[i + 1]; ++j)
        acc += splat(p.a_val[j]) * x[p.a_col[j]];
      acc += splat(p.bd0[i]) * u;
      if (p.n_det) acc += splat(p.bd1[i]) * nd;
      for (int j = p.f_start[i]; j < p.f_start[i + 1]; ++j)
        acc += splat(p.f_val[j]) * w[p.f_col[j]];
      xn[i] = acc;
    }
    for (int i = 0; i < n; ++i) x[i] = xn[i];
  }

  store(out.steer, s_steer);
  store(out.lp, s_lp);
  store(out.hp, s_hp);
  store(out.dl, s_dl);
  store(out.dh, s_dh);
  store(out.y2, s_y2);
  store(out.psi2, s_psi);
  store(out.y, s_y);
  store(out.max_abs_y, max_abs_y);
  store(out.out_of_lane, out_of_lane);
  store(out.reversals, rev.count);
  store(out.diverged_at, diverged_at);
  out.samples = samples;
}

}  // namespace drivepop::engine::batched
