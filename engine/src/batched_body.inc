// The batched kernel's wide step loop, included by batched_generic.cpp (baseline x86-64),
// batched_avx2.cpp (-mavx2 -mfma), batched_avx512.cpp (-mavx512f/dq/bw/vl) and their float-state
// twins (batched_*_f32.cpp) with
// DRIVEPOP_RUN_LANES naming the entry point, DRIVEPOP_LANES the doubles per native vector and
// DRIVEPOP_FLOAT_STATE (0 or 1) the precision of the state. kLanes runs advance together, one
// per lane of GCC vector types on plain arrays; every lane executes the same instruction
// sequence, so a run's result does not depend on its lane, its lane group or the batch (a lane
// that diverges is frozen at zero; the others never see it). Nor does it depend on the
// instruction set: each vector operation is one IEEE operation per lane, multiply-adds are never
// fused (-ffp-contract=off, engine/CMakeLists.txt) and the sums run in the same order in every
// lane, so the generic, AVX2 and AVX-512 paths give the same bits.
//
// Float state: the state, Ad, Bd, the noise factor, the gains and the normals are float, in
// twice as many lanes per register; the measures' sums are double: each is summed in float over
// at most kBlock steps (the normal buffer's refill period, the same steps in every lane) and
// then added into a double per lane, so a window of any length sums exactly as far as float
// partial sums of 32 terms allow (a few 1e-7 relative), and the counts stay exact integers.
//
// No Eigen, no standard-library templates: see batched_plan.hpp.

#include "batched_plan.hpp"
#include "normal_math.hpp"

namespace drivepop::engine::batched {
namespace {

#if DRIVEPOP_FLOAT_STATE
using Real = float;
using F = VF;
using M = VI32;  // comparison masks of F
using UM = VU32;
constexpr int kLanes = 2 * DRIVEPOP_LANES;
constexpr UM kAbsMask = UM{} + 0x7FFFFFFFU;
constexpr float kFiniteMax = __FLT_MAX__;
#else
using Real = double;
using F = VD;
using M = VI;
using UM = VU;
constexpr int kLanes = DRIVEPOP_LANES;
constexpr UM kAbsMask = UM{} + 0x7FFFFFFFFFFFFFFFULL;
constexpr double kFiniteMax = __DBL_MAX__;
#endif
static_assert(kLanes <= kMaxLanes);
static_assert(sizeof(F) == sizeof(VD));

inline F splat(Real c) {
  return RealTraits<F>::splat(c);
}
inline F splat_d(double c) {  // a double constant in the state's precision
  return splat(static_cast<Real>(c));
}
inline F load(const double* p) {  // kLanes doubles, rounded to the state's precision
  F v;
  for (int l = 0; l < kLanes; ++l) v[l] = static_cast<Real>(p[l]);
  return v;
}
inline VU load_u(const std::uint64_t* p) {
  VU v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline F vabs(F v) {
  return (F)((UM)v & kAbsMask);
}
#if DRIVEPOP_LANES == 8 && DRIVEPOP_FLOAT_STATE
inline bool any(M m) {
  return _mm512_test_epi32_mask((__m512i)m, (__m512i)m) != 0;
}
#elif DRIVEPOP_LANES == 8
inline bool any(M m) {
  return _mm512_test_epi64_mask((__m512i)m, (__m512i)m) != 0;
}
#elif DRIVEPOP_LANES == 4 && DRIVEPOP_FLOAT_STATE
inline bool any(M m) {
  return _mm256_movemask_ps((__m256)m) != 0;
}
#elif DRIVEPOP_LANES == 4
inline bool any(M m) {
  return _mm256_movemask_pd((__m256d)m) != 0;
}
#elif defined(__SSE2__) && DRIVEPOP_FLOAT_STATE
inline bool any(M m) {
  return _mm_movemask_ps((__m128)m) != 0;
}
#elif defined(__SSE2__)
inline bool any(M m) {
  return _mm_movemask_pd((__m128d)m) != 0;
}
#else
inline bool any(M m) {
  bool r = false;
  for (int l = 0; l < kLanes; ++l) r = r || m[l] != 0;
  return r;
}
#endif

// The steps of the loop below, force-inlined so that the loop compiles as one body (the state
// stays in registers, the structure's indices are constants); GCC's own inlining stops short
// of it once a unit holds both forms of the step (Coefficients).
#define DRIVEPOP_STEP inline __attribute__((always_inline))

// One measure's sum over the window, per lane. Double state: the sum itself. Float state: a
// float partial sum, flushed into a double total every block (flush) and at the end.
struct Sum {
  F part;
#if DRIVEPOP_FLOAT_STATE
  double total[kLanes] = {};
  void flush() {
    for (int l = 0; l < kLanes; ++l) total[l] += static_cast<double>(part[l]);
    part = F{};
  }
  void store(double* out) {
    flush();
    for (int l = 0; l < kLanes; ++l) out[l] = total[l];
  }
  // The sum so far without flushing it (so the whole window's rounding is unchanged).
  void peek(double* out) const {
    for (int l = 0; l < kLanes; ++l) out[l] = total[l] + static_cast<double>(part[l]);
  }
#else
  void peek(double* out) const {
    std::memcpy(out, &part, sizeof part);
  }
  void flush() {}
  void store(double* out) {
    std::memcpy(out, &part, sizeof part);
  }
#endif
};

// The streaming reversal counter of stepper.cpp, one per lane, without branches. While the
// direction is unknown (dir 0) it tracks the lowest and highest steer (lo, hi; they are not read
// again once dir is set, so they are updated unconditionally); once dir is +1 or -1 the two
// directions are one case on g = dir (s - ext): s extends the extreme when g > 0 (s > ext going
// up, s < ext going down) and reverses when g <= -gap (ext - s >= gap going up, s - ext >= gap
// going down). Multiplying by +-1 and negating are exact and fl(ext - s) = -fl(s - ext), so
// these are the comparisons of stepper.cpp, bit for bit; gap > 0 (validated) makes them
// exclusive.
struct Reversals {
  F lo, hi, ext, dir;
  Sum count;
  void first(F s) {
    lo = s;
    hi = s;
  }
  DRIVEPOP_STEP void add(F s, F gap, F neg_gap) {
    const F zero = F{};
    const M z = dir == zero;
    lo = (s < lo) ? s : lo;
    hi = (hi < s) ? s : hi;
    const M zu = z & (s - lo >= gap);
    const M zd = z & ~zu & (hi - s >= gap);
    const F g = dir * (s - ext);
    const M extend = g > zero;
    const M reverse = ~z & (g <= neg_gap);
    ext = (zu | zd | extend | reverse) ? s : ext;
    count.part = reverse ? count.part + splat(1) : count.part;
    dir = zu ? splat(1) : (zd ? splat(-1) : (reverse ? -dir : dir));
  }
};

// Markkula & Engstrom's counter of field_measures.hpp (SteeringReversals), one per lane, without
// branches: at each sample the previous one is a stationary point when the first difference
// was zero or changes sign strictly; at a stationary point v an upward reversal is
// v - ref_up > gap (ref_up moves to v, as it does when v <= ref_up), a downward one
// ref_down - v > gap (ref_down moves to v, as it does when v >= ref_down). The same
// comparisons on the same values as the scalar class.
struct TurnReversals {
  F prev, d_prev, ref_up, ref_down;
  Sum count;
  void first(F s) {
    prev = s;
    d_prev = F{};
    ref_up = s;
    ref_down = s;
  }
  DRIVEPOP_STEP void add(F s, F gap) {
    const F zero = F{};
    const F d = s - prev;
    const M stat =
        (d_prev == zero) | ((d_prev > zero) & (d < zero)) | ((d_prev < zero) & (d > zero));
    const F v = prev;
    const M up = stat & (v - ref_up > gap);
    const M down = stat & (ref_down - v > gap);
    ref_up = (up | (stat & (v <= ref_up))) ? v : ref_up;
    ref_down = (down | (stat & (v >= ref_down))) ? v : ref_down;
    count.part = up ? count.part + splat(1) : count.part;
    count.part = down ? count.part + splat(1) : count.part;
    prev = s;
    d_prev = d;
  }
};

// One Butterworth section (engine::Butterworth2, transposed direct form II), per lane.
struct Section {
  F s1, s2;
  void reset(F x, F b0, F b2, F a2) {
    s1 = x - b0 * x;
    s2 = b2 * x - a2 * x;
  }
  DRIVEPOP_STEP F step(F x, F b0, F b1, F b2, F a1, F a2) {
    const F y = b0 * x + s1;
    s1 = b1 * x - a1 * y + s2;
    s2 = b2 * x - a2 * y;
    return y;
  }
};

// Where the loop's coefficients may be non-zero: Ad and the noise factor F in compressed rows,
// the rows of Bd's three columns, the output rows y = c_lat x and psi = c_yaw x, and the states the
// gates and measures read. A superset of the plan's non-zeros computes the same sums: an entry
// not in the plan is 0, and acc + 0 * x = acc for finite x (a lane whose state is not finite is
// flagged and zeroed at the next step).
struct Structure {
  int n = 0;
  int a_start[kMaxN + 1]{}, a_col[kMaxN * kMaxN]{}, f_start[kMaxN + 1]{}, f_col[kMaxN * kNormals]{};
  bool bd0[kMaxN]{}, bd1[kMaxN]{}, bd2[kMaxN]{};
  int lat_n = 0, lat_i[kMaxN]{}, yaw_n = 0, yaw_i[kMaxN]{}, vel_n = 0, vel_i[kMaxN]{};
  int i_y_m = 0, i_delta_l = 0, i_delta_h = 0, i_low_pass = 0;
};

// The plan's own structure (run time: index loads, the state in memory).
inline Structure structure_of(const Plan& p) {
  Structure s;
  s.n = p.n;
  for (int i = 0; i <= p.n; ++i) s.a_start[i] = p.a_start[i], s.f_start[i] = p.f_start[i];
  for (int j = 0; j < p.a_start[p.n]; ++j) s.a_col[j] = p.a_col[j];
  for (int j = 0; j < p.f_start[p.n]; ++j) s.f_col[j] = p.f_col[j];
  for (int i = 0; i < p.n; ++i) s.bd0[i] = s.bd1[i] = s.bd2[i] = true;
  s.lat_n = p.lat_n;
  s.yaw_n = p.yaw_n;
  for (int j = 0; j < p.lat_n; ++j) s.lat_i[j] = p.lat_i[j];
  for (int j = 0; j < p.yaw_n; ++j) s.yaw_i[j] = p.yaw_i[j];
  s.vel_n = p.vel_n;
  for (int j = 0; j < p.vel_n; ++j) s.vel_i[j] = p.vel_i[j];
  s.i_y_m = p.i_y_m;
  s.i_delta_l = p.i_delta_l;
  s.i_delta_h = p.i_delta_h;
  s.i_low_pass = p.i_low_pass;
  return s;
}

// The loop's structure for a vehicle of NV states (compile time, so the step unrolls completely,
// with no index loads and the state in registers). The loop's states are the vehicle's, then
// delta_L (NV), make-work (NV + 1, NV + 2; delta_H = beta x[NV + 2]), y_m (NV + 3), the gust
// (NV + 4) and the steering low-pass (NV + 5) (ClosedLoop's indices). General: Ad's vehicle rows
// may depend on every vehicle state, delta_L, make-work and the gust, y and psi on every vehicle
// state. Carson (kCarson): the thesis vehicle's chain of integrators, A's vehicle block upper
// Hessenberg with A(3, 2) and A(3, 3), so Ad's vehicle row i depends on vehicle states
// max(i, 2)..3 only (5 of 43 entries fewer), y on states 0 and 1, psi on 1 and 2. Either way the
// held input delta_L0 (Bd's column 0) reaches the vehicle, delta_L and the low-pass only, the
// deterministic gust (column 1) and the path's curvature (column 2) the vehicle only: the noise
// filters evolve on their own. (Carson: the path acceleration enters w and w' through the force
// entry, and nothing feeds back from them, so column 2 reaches vehicle states 0 and 1 only.)
// G = 2: a second-order gust spectrum's second state after the low-pass (NV + 6), coupled with
// the first and read by the vehicle rows (a noise gust: no deterministic one), at the steering or
// as a lateral force (a side slip's lateral velocity reads the gust: the plan's own structure).
template <int NV, bool kCarson, int G = 1>
constexpr Structure make_pattern() {
  Structure p{};
  p.n = NV + 5 + G;
  int na = 0, nf = 0;
  for (int i = 0; i < p.n; ++i) {
    p.a_start[i] = na;
    p.f_start[i] = nf;
    const auto a = [&](int col) { p.a_col[na++] = col; };
    const auto f = [&](int col) { p.f_col[nf++] = col; };
    if (i < NV) {
      for (int col = kCarson ? (i < 2 ? i : 2) : 0; col < NV; ++col) a(col);
      a(NV), a(NV + 1), a(NV + 2), a(NV + 4);
      if (G == 2) a(NV + 6);
      f(0), f(1), f(3), f(4);
    } else if (i == NV) {
      a(NV);
    } else if (i <= NV + 2) {
      a(NV + 1), a(NV + 2);
      f(0), f(1);
    } else if (i == NV + 3) {
      a(NV + 3);
      f(2);
    } else if (i == NV + 4 || i == NV + 6) {
      a(NV + 4);
      if (G == 2) a(NV + 6);
      f(3), f(4);
    } else {
      a(NV), a(NV + 1), a(NV + 2), a(NV + 5);
      f(0), f(1);
    }
    p.bd0[i] = i <= NV || i == NV + 5;
    p.bd1[i] = i < NV;
    p.bd2[i] = kCarson ? i < 2 : i < NV;
  }
  p.a_start[p.n] = na;
  p.f_start[p.n] = nf;
  if (kCarson) {
    p.lat_n = 2, p.lat_i[0] = 0, p.lat_i[1] = 1;
    p.yaw_n = 2, p.yaw_i[0] = 1, p.yaw_i[1] = 2;
  } else {
    p.lat_n = p.yaw_n = NV;
    for (int j = 0; j < NV; ++j) p.lat_i[j] = p.yaw_i[j] = j;
  }
  // dy/dt = c_lat A x reads the vehicle states only (no feed-through: lateral_velocity_row).
  p.vel_n = NV;
  for (int j = 0; j < NV; ++j) p.vel_i[j] = j;
  p.i_delta_l = NV;
  p.i_delta_h = NV + 2;
  p.i_y_m = NV + 3;
  p.i_low_pass = NV + 5;
  return p;
}

template <int NV, bool kCarson, int G = 1>
constexpr Structure kPattern = make_pattern<NV, kCarson, G>();

// A coefficient of the step: one Real for every lane (a batch on one loop: the step broadcasts
// it from memory) or one vector, lane l its own loop's number (lanes on different loops).
template <bool kPerLane>
struct CoefficientType {
  using T = F;
};
template <>
struct CoefficientType<false> {
  using T = Real;
};
inline F coef(F v) {
  return v;
}
inline F coef(Real v) {
  return splat(v);
}
// The lanes' values of one entry (kMaxLanes doubles): every lane's, or lane 0's (all lanes the
// same), in the state's precision.
inline void set_coef(F& v, const double* lanes) {
  v = load(lanes);
}
inline void set_coef(Real& v, const double* lanes) {
  v = static_cast<Real>(lanes[0]);
}

// The lanes' values (the plan's layout) placed in a structure's compressed rows (start/col
// arrays of n rows); false if one of the plan's entries has no place in it.
template <class V>
inline bool place(int n, const int* p_start, const int* p_col, const double (*p_val)[kMaxLanes],
                  const int* start, const int* col, V* val) {
  for (int j = 0; j < start[n]; ++j) val[j] = V{};
  for (int i = 0; i < n; ++i)
    for (int k = p_start[i]; k < p_start[i + 1]; ++k) {
      int j = start[i];
      while (j < start[i + 1] && col[j] != p_col[k]) ++j;
      if (j == start[i + 1]) return false;
      set_coef(val[j], p_val[k]);
    }
  return true;
}

// The same for one sparse row (an output row): false if an entry has no place.
template <class V>
inline bool place_row(int p_n, const int* p_i, const double (*p_v)[kMaxLanes], int n,
                      const int* idx, V* val) {
  for (int j = 0; j < n; ++j) val[j] = V{};
  for (int k = 0; k < p_n; ++k) {
    int j = 0;
    while (j < n && idx[j] != p_i[k]) ++j;
    if (j == n) return false;
    set_coef(val[j], p_v[k]);
  }
  return true;
}

// The lanes' coefficients in the state's precision (a copy: rounded once, read every step), in
// the order of the structure the step loop uses; fits is false if the plan does not fit it.
// kPerLane: one vector per entry, lane l holding its own loop's number (lanes on different
// loops share the step); else one number for all lanes (Lanes::per_lane false: they are equal),
// broadcast in the step.
template <bool kPerLane>
struct Coefficients {
  using V = typename CoefficientType<kPerLane>::T;
  V a_val[kMaxN * kMaxN], f_val[kMaxN * kNormals], bd0[kMaxN], bd1[kMaxN], bd2[kMaxN], lat_v[kMaxN],
      yaw_v[kMaxN], vel_v[kMaxN];
  V beta_dh, s_gust;  // delta_H = beta_dh x[i_delta_h]; the noise gust's root mean square
  bool fits = true;
  Coefficients(const Plan& p, const Lanes& in, const Structure& s) {
    set_coef(beta_dh, in.beta_dh);
    set_coef(s_gust, in.s_gust);
    fits = p.n == s.n && p.i_y_m == s.i_y_m && p.i_delta_l == s.i_delta_l &&
           p.i_delta_h == s.i_delta_h && p.i_low_pass == s.i_low_pass &&
           place(p.n, p.a_start, p.a_col, in.a_val, s.a_start, s.a_col, a_val) &&
           place(p.n, p.f_start, p.f_col, in.f_val, s.f_start, s.f_col, f_val) &&
           place_row(p.lat_n, p.lat_i, in.lat_v, s.lat_n, s.lat_i, lat_v) &&
           place_row(p.yaw_n, p.yaw_i, in.yaw_v, s.yaw_n, s.yaw_i, yaw_v) &&
           place_row(p.vel_n, p.vel_i, in.vel_v, s.vel_n, s.vel_i, vel_v);
    for (int i = 0; i < p.n; ++i) {
      set_coef(bd0[i], in.bd0[i]);
      set_coef(bd1[i], in.bd1[i]);
      set_coef(bd2[i], in.bd2[i]);
      for (int l = 0; l < kLanes; ++l)
        fits = fits && (s.bd0[i] || in.bd0[i][l] == 0.0) && (s.bd1[i] || in.bd1[i][l] == 0.0) &&
               (s.bd2[i] || in.bd2[i][l] == 0.0);
    }
  }
};

// Each lane's process stream: xoshiro256+ on 64-bit lanes. Double state: one generator vector,
// a normal pair from two words (as NormalStream). Float state: two (a and b), lane l in vector
// hi32_vector(l), element hi32_element(l), a normal pair from one word (float_normal_pair).
struct Generator {
#if DRIVEPOP_FLOAT_STATE
  Xoshiro256Plus<VU> a, b;
  explicit Generator(const Lanes& in) {
    VU s[2][4] = {};
    for (int l = 0; l < kLanes; ++l)
      for (int w = 0; w < 4; ++w) s[hi32_vector(l)][w][hi32_element(l)] = in.rng[w][l];
    a = {s[0][0], s[0][1], s[0][2], s[0][3]};
    b = {s[1][0], s[1][1], s[1][2], s[1][3]};
  }
  // Normals 2i and 2i + 1 of every lane's stream from its word i: u1 from the word's high 32
  // bits, u2 from its low 32 (float_normal_pair).
  void pair(F& z0, F& z1) {
    const VU wa = a.next(), wb = b.next();
    normal_pair_f<F>(hi32(wa, wb), lo32(wa, wb), z0, z1);
  }
#else
  Xoshiro256Plus<VU> g;
  explicit Generator(const Lanes& in)
      : g{load_u(in.rng[0]), load_u(in.rng[1]), load_u(in.rng[2]), load_u(in.rng[3])} {}
  void pair(F& z0, F& z1) {
    const VU u = g.next();
    const VU v = g.next();
    normal_pair<F>(u, v, z0, z1);
  }
#endif
};

// kDet: the deterministic gust is absent (0), present (1) or looked up at run time (2); kPath
// likewise the path's curvature (absent: not one instruction of it in the step).
template <int NV, bool kCarson, int G>
constexpr const Structure& pick(const Structure& plan_structure) {
  if constexpr (NV > 0)
    return kPattern<NV, kCarson, G>;
  else
    return plan_structure;
}

// The TLC histograms of the kLanes lanes (tlc[l][bin], zeroed before the run), one count per
// sample. The counts are exact integers whatever the representation in between; drain() makes
// tlc hold them (before they are read). AVX-512: each lane's current bin and the length of its
// run of samples in that bin stay in vector registers; a lane whose bin changes appends (its
// lane and old bin, the run's length) to a log, the changed lanes compressed together
// (vpcompressd/q), and drain() adds the log and the open runs into tlc, every block of kBlock
// steps and whenever the histograms are read. A lane's bin changes in about a fifth of the
// samples of `drivepop bench`, so this replaces kLanes scalar increments a sample by a few
// vector operations and about a fifth as many additions. Other paths: one increment per lane.
struct TlcHistogram {
  std::int64_t (*tlc)[kTlcBins];
#if DRIVEPOP_LANES == 8
#if DRIVEPOP_FLOAT_STATE
  using E = std::int32_t;  // an element of M
#else
  using E = std::int64_t;
#endif
  static constexpr int kLog = (kBlock + 1) * kLanes;  // entries between drains, at most
  M cur = M{}, len = M{};                             // bin and run length; len 0: no run yet
  M lane_key = lane_keys();                           // lane l's key: l << 7 (bins < 128)
  int logged = 0;
  E key[kLog + kLanes], count[kLog + kLanes];  // a full vector is stored at key + logged
  static_assert(kTlcBins <= 128);
  static M lane_keys() {
    M m;
    for (int l = 0; l < kLanes; ++l) m[l] = static_cast<E>(l) << 7;
    return m;
  }
  explicit TlcHistogram(std::int64_t (*tlc_)[kTlcBins]) : tlc(tlc_) {}
  DRIVEPOP_STEP void add(M b) {
    const __m512i bi = (__m512i)b, ci = (__m512i)cur, li = (__m512i)len;
#if DRIVEPOP_FLOAT_STATE
    const __mmask16 ch = _mm512_cmpneq_epi32_mask(bi, ci);
    _mm512_storeu_si512(key + logged,
                        _mm512_maskz_compress_epi32(ch, _mm512_add_epi32((__m512i)lane_key, ci)));
    _mm512_storeu_si512(count + logged, _mm512_maskz_compress_epi32(ch, li));
    const __m512i one = _mm512_set1_epi32(1);
    len = (M)_mm512_mask_blend_epi32(ch, _mm512_add_epi32(li, one), one);
    cur = (M)_mm512_mask_blend_epi32(ch, ci, bi);
#else
    const __mmask8 ch = _mm512_cmpneq_epi64_mask(bi, ci);
    _mm512_storeu_si512(key + logged,
                        _mm512_maskz_compress_epi64(ch, _mm512_add_epi64((__m512i)lane_key, ci)));
    _mm512_storeu_si512(count + logged, _mm512_maskz_compress_epi64(ch, li));
    const __m512i one = _mm512_set1_epi64(1);
    len = (M)_mm512_mask_blend_epi64(ch, _mm512_add_epi64(li, one), one);
    cur = (M)_mm512_mask_blend_epi64(ch, ci, bi);
#endif
    logged += __builtin_popcount(static_cast<unsigned>(ch));
  }
  void drain() {
    for (int i = 0; i < logged; ++i) tlc[key[i] >> 7][key[i] & 127] += count[i];
    logged = 0;
    for (int l = 0; l < kLanes; ++l) tlc[l][cur[l]] += len[l];
    len = M{};
  }
#else
  explicit TlcHistogram(std::int64_t (*tlc_)[kTlcBins]) : tlc(tlc_) {}
  DRIVEPOP_STEP void add(M b) {
#if DRIVEPOP_FLOAT_STATE && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    // Two lanes' 32-bit bins per 64-bit word (lane 2i low, 2i + 1 high): half the moves out of
    // the vector registers (measured 1-2 % faster than one lane at a time).
    std::uint64_t two[kLanes / 2];
    std::memcpy(two, &b, sizeof two);
    for (int l = 0; l < kLanes; l += 2) {
      ++tlc[l][static_cast<std::uint32_t>(two[l / 2])];
      ++tlc[l + 1][two[l / 2] >> 32];
    }
#else
#if DRIVEPOP_FLOAT_STATE
    std::int32_t bins[kLanes];
#else
    std::int64_t bins[kLanes];
#endif
    std::memcpy(bins, &b, sizeof bins);
    for (int l = 0; l < kLanes; ++l) ++tlc[l][bins[l]];
#endif
  }
  void drain() {}
#endif
};

// TLC (engine::time_to_line_crossing: 0 on or over an edge, distance over speed to the edge
// the vehicle moves toward, +infinity at zero speed) binned by engine::tlc_bin's rule on the
// state precision's bits (exponent and top three mantissa bits), and the lane departures
// (|y| > half; a departure starts where the previous sample was not over).
template <class S, class C>
DRIVEPOP_STEP void record_lane(const S& s, const C& c, const F* x, F y, F ay, F half,
                               TlcHistogram& tlc, M& was_over, Sum& departures, Sum& over_edge) {
  const F zero = F{};
  F v = zero;
#pragma GCC unroll 12
  for (int j = 0; j < s.vel_n; ++j) v = v + coef(c.vel_v[j]) * x[s.vel_i[j]];
  const F dist = (v > zero) ? half - y : half + y;
  F t = dist / vabs(v);
  t = (ay >= half) ? zero : t;
  // The bin b = clamp(key + 1, 0, kTlcBins - 1) (key < 0: underflow bin 0; key >= kTlcBins - 2:
  // overflow bin) clamped in the vector.
#if DRIVEPOP_FLOAT_STATE
  M b = (M)((UM)t >> 20) - ((127 + kTlcLow) * 8 - 1);
#else
  M b = (M)((UM)t >> 49) - ((1023 + kTlcLow) * 8 - 1);
#endif
  const M none = M{}, top = M{} + (kTlcBins - 1);
  b = (b < none) ? none : b;
  b = (b > top) ? top : b;
  tlc.add(b);
  const M over = ay > half;
  departures.part = (over & ~was_over) ? departures.part + splat(1) : departures.part;
  over_edge.part = over ? over_edge.part + splat(1) : over_edge.part;
  was_over = over;
}

// The output rows: y = c_lat x and psi = c_yaw x.
template <class S, class C>
DRIVEPOP_STEP void outputs(const S& s, const C& c, const F* x, F& y, F& psi) {
  y = F{}, psi = F{};
#pragma GCC unroll 12
  for (int j = 0; j < s.lat_n; ++j) y = y + coef(c.lat_v[j]) * x[s.lat_i[j]];
#pragma GCC unroll 12
  for (int j = 0; j < s.yaw_n; ++j) psi = psi + coef(c.yaw_v[j]) * x[s.yaw_i[j]];
}

// Divergence: non-finite y or psi, or |y| beyond the bound (x - x == 0 iff x is finite;
// |y| <= bound is false for a NaN or infinite y since bound is finite). A lane that diverges
// now is flagged at t and its state zeroed; false when no lane is left.
struct Divergence {
  F bound;
  M alive = M{} - 1;
  double* at;  // kLanes times, NaN for a lane still alive
  Divergence(const Plan& p, double* at_) : at(at_) {
    // The bound (> 0, validated) capped at the largest finite Real: the same test for finite y.
    const Real bound_r = static_cast<Real>(p.bound), finite_max = kFiniteMax;
    bound = splat(bound_r < finite_max ? bound_r : finite_max);
    for (int l = 0; l < kLanes; ++l) at[l] = __builtin_nan("");
  }
  DRIVEPOP_STEP bool check(double t, F* x, F& y, F& psi) {
    const M ok = ((psi - psi) == F{}) & (vabs(y) <= bound);
    const M bad = ~ok & alive;
    if (any(bad)) {
      for (int l = 0; l < kLanes; ++l)
        if (bad[l]) at[l] = t;
      alive = alive & ~bad;
      if (!any(alive)) return false;
#pragma GCC unroll 12
      for (int i = 0; i < kMaxN; ++i) x[i] = (F)((UM)x[i] & (UM)alive);
      y = (F)((UM)y & (UM)alive);
      psi = (F)((UM)psi & (UM)alive);
    }
    return true;
  }
};

// The driver's correction, eq. 5, gates as in gated_correction (a NaN signal switches its term
// on; |e| < y0 is (e < y0 && -e < y0) for every e, NaN included: false).
struct Gates {
  F k_y, k_psi, y0, psi0;
  explicit Gates(const Lanes& in)
      : k_y(load(in.k_y)), k_psi(load(in.k_psi)), y0(load(in.y0)), psi0(load(in.psi0)) {}
  DRIVEPOP_STEP F correction(F e, F psi) const {
    const F zero = F{};
    F u = (vabs(e) < y0) ? zero : zero - k_y * e;
    u = (vabs(psi) < psi0) ? u : u - k_psi * psi;
    return u;
  }
};

// The reversal pre-filter (two Butterworth sections of the same coefficients), per lane.
struct Prefilter {
  F b0, b1, b2, a1, a2;
  Section pre1{F{}, F{}}, pre2{F{}, F{}};
  explicit Prefilter(const Plan& p)
      : b0(splat_d(p.lp_b0)),
        b1(splat_d(p.lp_b1)),
        b2(splat_d(p.lp_b2)),
        a1(splat_d(p.lp_a1)),
        a2(splat_d(p.lp_a2)) {}
  DRIVEPOP_STEP void reset(F steer) {
    pre1.reset(steer, b0, b2, a2);
    pre2.reset(steer, b0, b2, a2);
  }
  DRIVEPOP_STEP F step(F steer) {
    return pre2.step(pre1.step(steer, b0, b1, b2, a1, a2), b0, b1, b2, a1, a2);
  }
};

// Every measure's accumulators over the window, per lane.
struct Window {
  F margin, gap, neg_gap, half;
  Sum steer{}, lp{}, hp{}, dl{}, dh{}, y2{}, psi{}, y{}, out_of_lane{};
  F max_abs_y = F{};
  Reversals rev{F{}, F{}, F{}, F{}, {}};
  TurnReversals turns{F{}, F{}, F{}, F{}, {}};
  Sum departures{}, over_edge{};
  M was_over = M{};
  TlcHistogram tlc;  // kLanes histograms
  std::int64_t samples = 0;
  Window(const Plan& p, std::int64_t (*tlc_)[kTlcBins])
      : margin(splat_d(p.margin)),
        gap(splat_d(p.gap)),
        neg_gap(F{} - gap),
        half(splat_d(p.half)),
        tlc(tlc_) {}

  // Sample k >= k_window (first: k == k_window) of the window.
  template <class S, class C>
  DRIVEPOP_STEP void sample(bool first, const S& s, const C& c, const F* x, F y_, F psi_, F dl_,
                            F dh_, F steer_, F steer_f) {
    const F lp_ = x[s.i_low_pass], hp_ = steer_ - lp_, ay = vabs(y_);
    steer.part += steer_ * steer_;
    lp.part += lp_ * lp_;
    hp.part += hp_ * hp_;
    dl.part += dl_ * dl_;
    dh.part += dh_ * dh_;
    y2.part += y_ * y_;
    psi.part += psi_ * psi_;
    y.part += y_;
    max_abs_y = (max_abs_y < ay) ? ay : max_abs_y;
    out_of_lane.part = (ay > margin) ? out_of_lane.part + splat(1) : out_of_lane.part;
    if (first) {
      rev.first(steer_);
      turns.first(steer_f);
    } else {
      rev.add(steer_, gap, neg_gap);
      turns.add(steer_f, gap);
    }
    record_lane(s, c, x, y_, ay, half, tlc, was_over, departures, over_edge);
    ++samples;
  }

  // The snapshot of boundary j (Sums::snap): before the boundary step's sample.
  void snapshot(int j, Sums& out) {
    tlc.drain();
    double* at = out.snap + j * kSnapFields * kMaxLanes;
    y.peek(at);
    y2.peek(at + kMaxLanes);
    departures.peek(at + 2 * kMaxLanes);
    over_edge.peek(at + 3 * kMaxLanes);
    turns.count.peek(at + 4 * kMaxLanes);
    for (int l = 0; l < kLanes; ++l)
      for (int b = 0; b < kTlcBins; ++b)
        out.snap_tlc[(j * kMaxLanes + l) * kTlcBins + b] = tlc.tlc[l][b];
    out.snap_samples[j] = samples;
  }

  // The float partial sums into their double totals (double state: nothing).
  DRIVEPOP_STEP void flush() {
    steer.flush(), lp.flush(), hp.flush(), dl.flush(), dh.flush();
    y2.flush(), psi.flush(), y.flush(), out_of_lane.flush(), rev.count.flush();
    turns.count.flush(), departures.flush(), over_edge.flush();
    tlc.drain();
  }

  void store(Sums& out, const Divergence& div) {
    steer.store(out.steer);
    lp.store(out.lp);
    hp.store(out.hp);
    dl.store(out.dl);
    dh.store(out.dh);
    y2.store(out.y2);
    psi.store(out.psi2);
    y.store(out.y);
    out_of_lane.store(out.out_of_lane);
    rev.count.store(out.reversals_raw);
    turns.count.store(out.reversals);
    departures.store(out.departures);
    over_edge.store(out.over_edge);
    tlc.drain();
    for (int l = 0; l < kLanes; ++l)
      for (int b = 0; b < kTlcBins; ++b) out.tlc[l][b] = tlc.tlc[l][b];
    for (int l = 0; l < kLanes; ++l) {
      out.max_abs_y[l] = static_cast<double>(max_abs_y[l]);
      out.diverged_at[l] = div.at[l];
    }
    out.samples = samples;
  }
};

// The process noise: kBlock steps of normals generated ahead (normal 5k + j of the lane's
// stream in step k, slot j), each scaled per lane by its source's root mean square.
struct Noise {
  F scale[kNormals];
  Generator gen;
  F* normals;              // kBlock * kNormals
  int next_step = kBlock;  // index into normals, in steps
  Noise(const Lanes& in, F s_gust, F* normals_)
      : scale{load(in.s_dh), load(in.s_dh), load(in.s_ym), s_gust, s_gust},
        gen(in),
        normals(normals_) {}
  DRIVEPOP_STEP bool empty() const { return next_step == kBlock; }
  DRIVEPOP_STEP void refill() {
    for (int i = 0; i < kBlock * kNormals; i += 2) gen.pair(normals[i], normals[i + 1]);
    next_step = 0;
  }
  DRIVEPOP_STEP void next(F* w) {
    for (int j = 0; j < kNormals; ++j) w[j] = scale[j] * normals[next_step * kNormals + j];
    ++next_step;
  }
};

// x <- Ad x + Bd (u, nd, kp) + F w, row by row in the structure's order.
template <class S, class C>
DRIVEPOP_STEP void advance(const S& s, const C& c, F* x, F u, bool det, F nd, bool path, F kp,
                           const F* w) {
  F xn[kMaxN] = {};
#pragma GCC unroll 12
  for (int i = 0; i < s.n; ++i) {
    F acc = F{};
#pragma GCC unroll 12
    for (int j = s.a_start[i]; j < s.a_start[i + 1]; ++j) acc += coef(c.a_val[j]) * x[s.a_col[j]];
    if (s.bd0[i]) acc += coef(c.bd0[i]) * u;
    if (det && s.bd1[i]) acc += coef(c.bd1[i]) * nd;
    if (path && s.bd2[i]) acc += coef(c.bd2[i]) * kp;
#pragma GCC unroll 5
    for (int j = s.f_start[i]; j < s.f_start[i + 1]; ++j) acc += coef(c.f_val[j]) * w[s.f_col[j]];
    xn[i] = acc;
  }
#pragma GCC unroll 12
  for (int i = 0; i < s.n; ++i) x[i] = xn[i];
}

// The course's segments and gates (Plan::seg_bound, Plan::gate_*), per lane: the boundary
// snapshots, each segment's max |y| (restarting at its boundary) and the cone lanes' sides hit.
struct CourseTrack {
  int next = 0;
  F seg_max = F{};
  DRIVEPOP_STEP void before(const Plan& p, std::int64_t k, Window& w, Sums& out) {
    while (next < p.n_bounds && p.seg_bound[next] == k) {
      if (next > 0)
        for (int l = 0; l < kLanes; ++l)
          out.seg_max[(next - 1) * kMaxLanes + l] = static_cast<double>(seg_max[l]);
      seg_max = F{};
      w.snapshot(next++, out);
    }
  }
  DRIVEPOP_STEP void sample(const Plan& p, std::int64_t k, F y, Sums& out) {
    const F ay = vabs(y);
    seg_max = (seg_max < ay) ? ay : seg_max;
    for (int g = 0; g < p.n_gates; ++g) {
      if (k < p.gate_begin[g] || k >= p.gate_end[g]) continue;
      F right, left;
      double* at = out.hits + 2 * g * kMaxLanes;
      std::memcpy(&right, at, sizeof right);
      std::memcpy(&left, at + kMaxLanes, sizeof left);
      right = (y < splat_d(p.gate_right[g])) ? splat(1) : right;
      left = (y > splat_d(p.gate_left[g])) ? splat(1) : left;
      std::memcpy(at, &right, sizeof right);
      std::memcpy(at + kMaxLanes, &left, sizeof left);
    }
  }
  // After the loop: the boundaries at the run's end; the hits in doubles per lane.
  void finish(const Plan& p, Window& w, Sums& out) {
    before(p, p.total, w, out);
    for (int g = 0; g < 2 * p.n_gates; ++g) {
      F h;
      std::memcpy(&h, out.hits + g * kMaxLanes, sizeof h);
      for (int l = 0; l < kLanes; ++l) out.hits[g * kMaxLanes + l] = static_cast<double>(h[l]);
    }
  }
};

// The step loop. NV > 0: the structure kPattern<NV, kCarson, G> (c placed in it), known at
// compile time; NV = 0: the plan's own (ps).
template <int NV, bool kCarson, int kDet, int kPath, int G, class C>
void run_impl(const Plan& p, const Structure& ps, const C& c, const Lanes& in, Sums& out) {
  const Structure& s = pick<NV, kCarson, G>(ps);
  const bool det = kDet == 2 ? p.n_det != nullptr : kDet == 1;
  const bool path = kPath == 2 ? p.path != nullptr : kPath == 1;
  F x[kMaxN];
  for (int i = 0; i < kMaxN; ++i) x[i] = i < s.n ? load(in.x0[i]) : F{};
  const Gates gates(in);
  F normals[kBlock * kNormals];
  Noise noise(in, coef(c.s_gust), normals);
  double diverged_at[kLanes];
  Divergence div(p, diverged_at);
  Prefilter pre(p);
  std::int64_t tlc[kLanes][kTlcBins] = {};
  Window win(p, tlc);
  const F beta_dh = coef(c.beta_dh);
  const bool course = p.n_bounds > 0 || p.n_gates > 0;
  CourseTrack track;
  for (int g = 0; g < 2 * p.n_gates; ++g) {
    const F zero = F{};
    std::memcpy(out.hits + g * kMaxLanes, &zero, sizeof zero);
  }

  for (std::int64_t k = 0; k < p.total; ++k) {
    F y, psi;
    outputs(s, c, x, y, psi);
    if (!div.check(static_cast<double>(k) * p.dt, x, y, psi)) break;
    F u = gates.correction(y - x[s.i_y_m], psi);
    if (p.ff != nullptr) u += splat_d(p.ff[k]);
    const F dl = x[s.i_delta_l], dh = beta_dh * x[s.i_delta_h], steer = dl + dh;
    if (k == 0) pre.reset(steer);
    const F steer_f = pre.step(steer);
    if (k >= p.k_window) {
      if (course) track.before(p, k, win, out);
      win.sample(k == p.k_window, s, c, x, y, psi, dl, dh, steer, steer_f);
      if (course) track.sample(p, k, y, out);
    }
    if (noise.empty()) {
      win.flush();
      noise.refill();
    }
    F w[kNormals];
    noise.next(w);
    advance(s, c, x, u, det, det ? splat_d(p.n_det[k]) : F{}, path, path ? splat_d(p.path[k]) : F{},
            w);
  }
  if (course) track.finish(p, win, out);
  win.store(out, div);
}

template <bool kPerLane, int NV, bool kCarson, int kDet, int kPath, int G = 1>
bool try_pattern(const Plan& p, const Lanes& in, Sums& out) {
  if (p.n != NV + 5 + G || (kDet != 2 && (p.n_det != nullptr) != (kDet == 1)) ||
      (kPath != 2 && (p.path != nullptr) != (kPath == 1)))
    return false;
  const Coefficients<kPerLane> c(p, in, kPattern<NV, kCarson, G>);
  if (!c.fits) return false;
  run_impl<NV, kCarson, kDet, kPath, G>(p, kPattern<NV, kCarson, G>, c, in, out);
  return true;
}

// Four-state vehicles run the unrolled step, the thesis vehicle's (carson) structure first, then
// any four-state vehicle's (bicycle), each with and without a deterministic gust, and on a
// straight road or a curved course (without a deterministic gust); the double integrator (two
// states) its own; the four-state ones again with a second-order noise gust (G = 2), straight or
// curved; anything else (a deterministic gust on a course among them) the plan's compressed rows.
template <bool kPerLane>
void run_any(const Plan& p, const Lanes& in, Sums& out) {
  if (try_pattern<kPerLane, 4, true, 0, 0>(p, in, out) ||
      try_pattern<kPerLane, 4, true, 1, 0>(p, in, out) ||
      try_pattern<kPerLane, 4, true, 0, 1>(p, in, out) ||
      try_pattern<kPerLane, 4, false, 0, 0>(p, in, out) ||
      try_pattern<kPerLane, 4, false, 1, 0>(p, in, out) ||
      try_pattern<kPerLane, 4, false, 0, 1>(p, in, out) ||
      try_pattern<kPerLane, 2, false, 2, 2>(p, in, out) ||
      try_pattern<kPerLane, 4, true, 0, 0, 2>(p, in, out) ||
      try_pattern<kPerLane, 4, true, 0, 1, 2>(p, in, out) ||
      try_pattern<kPerLane, 4, false, 0, 0, 2>(p, in, out) ||
      try_pattern<kPerLane, 4, false, 0, 1, 2>(p, in, out))
    return;
  const Structure s = structure_of(p);
  const Coefficients<kPerLane> c(p, in, s);
  run_impl<0, false, 2, 2, 1>(p, s, c, in, out);
}

}  // namespace

// Lanes on one loop broadcast its numbers from memory, as the step did before lanes could be on
// different loops; lanes on different loops (Lanes::per_lane) read one vector per number (the
// same bits: each lane computes with its own numbers either way). The vector form everywhere
// measured 4 % slower for float state on AVX-512 (a full-width load per operand against the
// broadcast of one number), hence two forms of the step.
void DRIVEPOP_RUN_LANES(const Plan& p, const Lanes& in, Sums& out) {
  if (in.per_lane)
    run_any<true>(p, in, out);
  else
    run_any<false>(p, in, out);
}

#undef DRIVEPOP_STEP

}  // namespace drivepop::engine::batched
