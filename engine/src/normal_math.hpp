#pragma once
// The random-number arithmetic shared by the scalar reference kernel and the batched kernel:
// xoshiro256+ and a Box-Muller transform with our own polynomial log and sin/cos, written once
// as templates over a "real" type F (double, or a GCC vector of doubles) so that a lane of the
// batched kernel executes the same operations as the scalar stream.
//
// Internal header (engine/src only). Everything here has internal linkage (anonymous
// namespace): a translation unit compiled with -mavx2 -mfma includes it too, and its
// instantiations must never be merged with the generic ones by the linker.
//
// Before including, a TU may define DRIVEPOP_LANES (lanes per native vector: 2 for SSE2, 4 for
// AVX2, 8 for AVX-512) to get the vector types VD (doubles), VU (uint64), VI (int64) and their
// traits. Every operation here is one IEEE operation per lane (the engine is compiled with
// -ffp-contract=off: no multiply-add is fused), so a lane's bits do not depend on the width.
//
// Accuracy (tests/engine/rng_test.cpp checks it against libm): the log is the atanh series
// log(m) = 2 (s + s^3/3 + ... + s^21/21), s = (m-1)/(m+1), m in [sqrt(1/2), sqrt(2)]
// (truncation < 1e-18 relative), and sin/cos are Taylor polynomials to degree 17/18 on
// [-pi/4, pi/4] (truncation < 1e-17): a few ulp in all, far below anything a Monte Carlo
// estimate can see.

#include <cstdint>
#include <cstring>
#if defined(DRIVEPOP_LANES) && defined(__SSE2__)
#include <immintrin.h>
#endif

namespace drivepop::engine {
namespace {

template <class F>
struct RealTraits;

template <>
struct RealTraits<double> {
  using U = std::uint64_t;
  static U bits(double x) {
    U u;
    std::memcpy(&u, &x, sizeof u);
    return u;
  }
  static double from(U u) {
    double x;
    std::memcpy(&x, &u, sizeof x);
    return x;
  }
  static double sqrt(double x) { return __builtin_sqrt(x); }
  static double splat(double c) { return c; }
};

#ifdef DRIVEPOP_LANES
typedef double VD __attribute__((vector_size(8 * DRIVEPOP_LANES)));
typedef std::uint64_t VU __attribute__((vector_size(8 * DRIVEPOP_LANES)));
typedef std::int64_t VI __attribute__((vector_size(8 * DRIVEPOP_LANES)));

template <>
struct RealTraits<VD> {
  using U = VU;
  static U bits(VD x) { return (U)x; }
  static VD from(U u) { return (VD)u; }
#if DRIVEPOP_LANES == 8
  static VD sqrt(VD x) {  // maskz with every lane: GCC 12 warns on _mm512_sqrt_pd's undefined
    return (VD)_mm512_maskz_sqrt_pd((__mmask8)0xFF, (__m512d)x);
  }
  static VD splat(double c) {
    return VD{c, c, c, c, c, c, c, c};
  }
#elif DRIVEPOP_LANES == 4
  static VD sqrt(VD x) {
    return (VD)_mm256_sqrt_pd((__m256d)x);
  }
  static VD splat(double c) {
    return VD{c, c, c, c};
  }
#elif DRIVEPOP_LANES == 2 && defined(__SSE2__)
  static VD sqrt(VD x) {
    return (VD)_mm_sqrt_pd((__m128d)x);
  }
  static VD splat(double c) {
    return VD{c, c};
  }
#elif DRIVEPOP_LANES == 2  // not x86: the compiler lowers the vector type itself
  static VD sqrt(VD x) {
    return VD{__builtin_sqrt(x[0]), __builtin_sqrt(x[1])};
  }
  static VD splat(double c) {
    return VD{c, c};
  }
#else
#error "DRIVEPOP_LANES must be 2 (generic), 4 (AVX2) or 8 (AVX-512)"
#endif
};

// Float vectors of twice as many lanes in the same register width (the float-state kernel):
// VF (floats), VU32 (uint32) and VI32 (int32, comparison masks).
typedef float VF __attribute__((vector_size(8 * DRIVEPOP_LANES)));
typedef std::uint32_t VU32 __attribute__((vector_size(8 * DRIVEPOP_LANES)));
typedef std::int32_t VI32 __attribute__((vector_size(8 * DRIVEPOP_LANES)));

template <>
struct RealTraits<VF> {
  using U = VU32;
  using I = VI32;
  static U bits(VF x) { return (U)x; }
  static VF from(U u) { return (VF)u; }
#if DRIVEPOP_LANES == 8
  static VF splat(float c) {
    return VF{c, c, c, c, c, c, c, c, c, c, c, c, c, c, c, c};
  }
#elif DRIVEPOP_LANES == 4
  static VF splat(float c) {
    return VF{c, c, c, c, c, c, c, c};
  }
#else
  static VF splat(float c) {
    return VF{c, c, c, c};
  }
#endif
#if DRIVEPOP_LANES == 8
  static VF sqrt(VF x) {  // maskz with every lane (as for VD)
    return (VF)_mm512_maskz_sqrt_ps((__mmask16)0xFFFF, (__m512)x);
  }
#elif DRIVEPOP_LANES == 4
  static VF sqrt(VF x) {
    return (VF)_mm256_sqrt_ps((__m256)x);
  }
#elif DRIVEPOP_LANES == 2 && defined(__SSE2__)
  static VF sqrt(VF x) {
    return (VF)_mm_sqrt_ps((__m128)x);
  }
#else
  static VF sqrt(VF x) {
    VF r;
    for (int l = 0; l < 2 * DRIVEPOP_LANES; ++l) r[l] = __builtin_sqrtf(x[l]);
    return r;
  }
#endif
};

// The high (hi32) or low (lo32) 32 bits of the 64-bit words of two generator vectors, as one
// vector of 2 * DRIVEPOP_LANES uint32: lane l comes from vector (l >> 1) & 1 (a or b), element
// 2 (l >> 2) + (l & 1) (the order _mm512_shuffle_ps / _mm256_shuffle_ps / _mm_shuffle_ps with
// (3, 1, 3, 1), and with (2, 0, 2, 0), give: they shuffle within each 128-bit block).
inline int hi32_vector(int l) {
  return (l >> 1) & 1;
}
inline int hi32_element(int l) {
  return 2 * (l >> 2) + (l & 1);
}
template <int kImm, int kShift>
inline VU32 half32(VU a, VU b) {
#if DRIVEPOP_LANES == 8
  return (VU32)_mm512_shuffle_ps((__m512)a, (__m512)b, kImm);
#elif DRIVEPOP_LANES == 4
  return (VU32)_mm256_shuffle_ps((__m256)a, (__m256)b, kImm);
#elif DRIVEPOP_LANES == 2 && defined(__SSE2__)
  return (VU32)_mm_shuffle_ps((__m128)a, (__m128)b, kImm);
#else
  VU32 r;
  for (int l = 0; l < 2 * DRIVEPOP_LANES; ++l)
    r[l] = static_cast<std::uint32_t>((hi32_vector(l) ? b : a)[hi32_element(l)] >> kShift);
  return r;
#endif
}
inline VU32 hi32(VU a, VU b) {
  return half32<0xDD, 32>(a, b);
}
inline VU32 lo32(VU a, VU b) {
  return half32<0x88, 0>(a, b);
}
#endif

template <>
struct RealTraits<float> {
  using U = std::uint32_t;
  using I = std::int32_t;
  static U bits(float x) {
    U u;
    std::memcpy(&u, &x, sizeof u);
    return u;
  }
  static float from(U u) {
    float x;
    std::memcpy(&x, &u, sizeof x);
    return x;
  }
  static float sqrt(float x) { return __builtin_sqrtf(x); }
  static float splat(float c) { return c; }
};

// xoshiro256+ (Blackman and Vigna 2018): 256 bits of state, period 2^256 - 1; its top 53 bits
// pass BigCrush and are what we use. U is std::uint64_t or a vector of them.
template <class U>
struct Xoshiro256Plus {
  U s0, s1, s2, s3;
  U next() {
    const U r = s0 + s3;
    const U t = s1 << 17;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = (s3 << 45) | (s3 >> 19);
    return r;
  }
};

// The four state words of a stream seeded with s: SplitMix64 outputs from s (Vigna's
// recommended seeding); an all-zero state cannot follow from a bijective mix of distinct
// inputs in all four words.
inline void xoshiro_seed(std::uint64_t s, std::uint64_t out[4]) {
  for (std::uint64_t i = 0; i < 4; ++i) {
    std::uint64_t z = s + (i + 1) * 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    out[i] = z ^ (z >> 31);
  }
}

// Natural log of x in [2^-52, 1] (a normal, positive number).
template <class F>
inline F poly_log(F x) {
  using T = RealTraits<F>;
  using U = typename T::U;
  // x = 2^(ex - 1023) m0, m0 in [1, 2); m = m0 / 2 and e = ex - 1022 if m0 > sqrt(2) (the
  // double 0x3FF6A09E667F3BCD), else m = m0 and e = ex - 1023, so m is in [sqrt(1/2), sqrt(2)].
  // Adding 2^52 - (fraction of sqrt(2) + 1) to x's bits carries into the exponent exactly when
  // m0 > sqrt(2): the exponent field is then e + 1023 and the fraction, moved back, m's.
  const U b = T::bits(x) + (U{} + 0x00095F619980C432ULL);
  const F m = T::from((b & (U{} + 0x000FFFFFFFFFFFFFULL)) + (U{} + 0x3FE6A09E667F3BCEULL));
  // the exponent as a double, exactly: 2^52 + (e + 1023) has e + 1023 in its low mantissa bits.
  const F e = T::from((b >> 52) | (U{} + 0x4330000000000000ULL)) - T::splat(4503599627371519.0);
  const F f = m - T::splat(1.0);  // exact (Sterbenz)
  const F s = f / (f + T::splat(2.0));
  const F z = s * s;
  F p = T::splat(1.0 / 21.0);
  p = p * z + T::splat(1.0 / 19.0);
  p = p * z + T::splat(1.0 / 17.0);
  p = p * z + T::splat(1.0 / 15.0);
  p = p * z + T::splat(1.0 / 13.0);
  p = p * z + T::splat(1.0 / 11.0);
  p = p * z + T::splat(1.0 / 9.0);
  p = p * z + T::splat(1.0 / 7.0);
  p = p * z + T::splat(1.0 / 5.0);
  p = p * z + T::splat(1.0 / 3.0);
  const F r = (s + s) * (z * p);  // log(m) - 2 s
  const F ln2_hi = T::splat(6.93147180369123816490e-01),
          ln2_lo = T::splat(1.90821492927058770002e-10);
  return e * ln2_hi + ((e * ln2_lo + r) + (s + s));
}

// cos and sin of (pi / 2) t for t in [0, 4) (t = 4 f: 2 pi f).
template <class F>
inline void poly_sincos_quarters(F t, F& c, F& s) {
  using T = RealTraits<F>;
  const F magic = T::splat(6755399441055744.0);        // 1.5 * 2^52: rounds to the nearest integer
  const F q = (t + magic) - magic;                     // 0..4
  const F a = (t - q) * T::splat(1.5707963267948966);  // [-pi/4, pi/4]
  const F a2 = a * a;
  F ps = T::splat(1.0 / 355687428096000.0);  // 1/17!
  ps = ps * a2 - T::splat(1.0 / 1307674368000.0);
  ps = ps * a2 + T::splat(1.0 / 6227020800.0);
  ps = ps * a2 - T::splat(1.0 / 39916800.0);
  ps = ps * a2 + T::splat(1.0 / 362880.0);
  ps = ps * a2 - T::splat(1.0 / 5040.0);
  ps = ps * a2 + T::splat(1.0 / 120.0);
  ps = ps * a2 - T::splat(1.0 / 6.0);
  const F sa = a + a * (a2 * ps);
  F pc = T::splat(1.0 / 6402373705728000.0);  // 1/18!
  pc = pc * a2 - T::splat(1.0 / 20922789888000.0);
  pc = pc * a2 + T::splat(1.0 / 87178291200.0);
  pc = pc * a2 - T::splat(1.0 / 479001600.0);
  pc = pc * a2 + T::splat(1.0 / 3628800.0);
  pc = pc * a2 - T::splat(1.0 / 40320.0);
  pc = pc * a2 + T::splat(1.0 / 720.0);
  pc = pc * a2 - T::splat(1.0 / 24.0);
  pc = pc * a2 + T::splat(0.5);
  const F ca = T::splat(1.0) - a2 * pc;
  // Quadrant q: (cos, sin) of q pi/2 + a.
  const auto q1 = q == T::splat(1.0), q2 = q == T::splat(2.0), q3 = q == T::splat(3.0);
  const auto swap = q1 | q3;
  const F c0 = swap ? sa : ca, s0 = swap ? ca : sa;
  c = (q1 | q2) ? -c0 : c0;
  s = (q2 | q3) ? -s0 : s0;
}

// Two independent standard normals from two 64-bit words (Box-Muller on their top 52 bits).
template <class F>
inline void normal_pair(typename RealTraits<F>::U a, typename RealTraits<F>::U b, F& z0, F& z1) {
  using T = RealTraits<F>;
  using U = typename T::U;
  const U one = U{} + 0x3FF0000000000000ULL;
  const F u1 = T::splat(2.0) - T::from((a >> 12) | one);  // (0, 1]
  // t = 4 u2 in [0, 4), u2 = x - 1 in [0, 1): 4 x - 4 is exact (x in [1, 2) has 52 fraction
  // bits), so one multiply-add gives the bits of (x - 1) * 4.
  const F t = T::from((b >> 12) | one) * T::splat(4.0) - T::splat(4.0);
  const F r = T::sqrt(T::splat(-2.0) * poly_log(u1));
  F c, s;
  poly_sincos_quarters(t, c, s);
  z0 = r * c;
  z1 = r * s;
}

// The float-state kernel's normals: Box-Muller on 23-bit uniforms, both from one 64-bit word
// (normal_pair_f, below), in float: log by a polynomial of degree 10 in m - 1 (below) and sin/cos
// Taylor to degree 9/10 on [-pi/4, pi/4] (< 2e-9), so a float normal is the double Box-Muller of
// the same two uniforms to float rounding (a few 1e-7 relative). u1 keeps 23 bits: the largest
// |z| is sqrt(-2 ln 2^-23) = 5.64 (8.49 in double), a tail probability of 1.7e-8 per normal.
// A float stream is not its double twin's: pair i reads word i, the double pair words 2i, 2i + 1.
template <class F>
inline F poly_log_f(F x) {
  using T = RealTraits<F>;
  using U = typename T::U;
  // As in poly_log: m = m0 / 2, e = ex - 126 if m0 > sqrt(2) (the float 0x3FB504F3), else
  // m = m0, e = ex - 127, by one integer addition that carries into the exponent exactly then.
  const U b = T::bits(x) + (U{} + 0x004AFB0CU);
  const F m = T::from((b & (U{} + 0x007FFFFFU)) + (U{} + 0x3F3504F4U));
  const F e = T::from((b >> 23) | (U{} + 0x4B000000U)) - T::splat(8388735.0f);  // exactly
  const F f = m - T::splat(1.0f);  // [sqrt(1/2) - 1, sqrt(2) - 1]
  // log(1 + f) = f + f^2 q(f), q of degree 8: a Chebyshev fit of degree 9 to log1p(f) / f on
  // this interval, in monomials (max relative error 1.2e-8; 1.7e-7 in float arithmetic). No
  // division: vdivps is not pipelined on Zen 1.
  F q = T::splat(-0.07539792358875275f);
  q = q * f + T::splat(0.12748663127422333f);
  q = q * f + T::splat(-0.13198958337306976f);
  q = q * f + T::splat(0.1420261114835739f);
  q = q * f + T::splat(-0.16616526246070862f);
  q = q * f + T::splat(0.20001155138015747f);
  q = q * f + T::splat(-0.25001269578933716f);
  q = q * f + T::splat(0.3333333432674408f);
  q = q * f + T::splat(-0.49999991059303284f);
  const F ln2_hi = T::splat(6.93145751953125e-01f),  // 15 significant bits: e * ln2_hi exact
      ln2_lo = T::splat(1.4286068202862268e-06f);
  return e * ln2_hi + ((e * ln2_lo + (f * f) * q) + f);
}

// cos and sin of (pi / 2) t, t in [0, 4), for a vector F. The quadrant q = round(t) (0..4) is in
// the low bits of t + 1.5 * 2^23; its bits select and negate as the comparisons q == 1, 2, 3
// would (q = 4 is quadrant 0): swap sin and cos if q is odd, negate cos if q + 1 has bit 1 set
// (q = 1, 2), sin if q has (q = 2, 3).
template <class F>
inline void poly_sincos_quarters_f(F t, F& c, F& s) {
  using T = RealTraits<F>;
  using U = typename T::U;
  using I = typename T::I;
  const F magic = T::splat(12582912.0f);  // 1.5 * 2^23
  const F tm = t + magic;
  const U qb = T::bits(tm);
  const F q = tm - magic;
  const F a = (t - q) * T::splat(1.57079632679f);
  const F a2 = a * a;
  F ps = T::splat(1.0f / 362880.0f);  // 1/9!
  ps = ps * a2 - T::splat(1.0f / 5040.0f);
  ps = ps * a2 + T::splat(1.0f / 120.0f);
  ps = ps * a2 - T::splat(1.0f / 6.0f);
  const F sa = a + a * (a2 * ps);
  F pc = T::splat(1.0f / 3628800.0f);  // 1/10!
  pc = pc * a2 - T::splat(1.0f / 40320.0f);
  pc = pc * a2 + T::splat(1.0f / 720.0f);
  pc = pc * a2 - T::splat(1.0f / 24.0f);
  pc = pc * a2 + T::splat(0.5f);
  const F ca = T::splat(1.0f) - a2 * pc;
  const I swap = (I)(qb << 31);  // sign bit: q odd
  const F c0 = (swap < I{}) ? sa : ca, s0 = (swap < I{}) ? ca : sa;
  const U sign = U{} + 0x80000000U;
  c = T::from(T::bits(c0) ^ (((qb + 1) << 30) & sign));
  s = T::from(T::bits(s0) ^ ((qb << 30) & sign));
}

// Two standard normals from two 32-bit words: u1 from the top 23 bits of a, u2 from those of b.
// The float-state kernel's stream takes both from one 64-bit xoshiro256+ word w (a = w >> 32,
// b = w's low 32 bits: float_normal_pair), so u1 reads bits 41-63 of w and u2 bits 9-31;
// the lowest 9 bits, among them xoshiro256+'s three weak ones (low linear complexity: Blackman
// and Vigna 2018), reach no uniform.
template <class F>
inline void normal_pair_f(typename RealTraits<F>::U a, typename RealTraits<F>::U b, F& z0, F& z1) {
  using T = RealTraits<F>;
  using U = typename T::U;
  const U one = U{} + 0x3F800000U;
  const F u1 = T::splat(2.0f) - T::from((a >> 9) | one);                  // (0, 1]
  const F t = T::from((b >> 9) | one) * T::splat(4.0f) - T::splat(4.0f);  // 4 u2, exactly
  const F r = T::sqrt(T::splat(-2.0f) * poly_log_f(u1));
  F c, s;
  poly_sincos_quarters_f(t, c, s);
  z0 = r * c;
  z1 = r * s;
}

// Normals 2i and 2i + 1 of a float-state lane's stream from the stream's word i (the scalar
// form of the kernel's Generator::pair, for the tests).
inline void float_normal_pair(std::uint64_t w, float& z0, float& z1) {
  normal_pair_f<float>(static_cast<std::uint32_t>(w >> 32), static_cast<std::uint32_t>(w), z0, z1);
}

}  // namespace
}  // namespace drivepop::engine
