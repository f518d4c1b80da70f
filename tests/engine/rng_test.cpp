// The closed-loop normal streams (xoshiro256+ and drivepop's polynomial Box-Muller): accuracy
// against libm, distribution, serial and cross-stream correlation, purity in the key.
#include "drivepop/engine/rng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <vector>

#include "../../engine/src/normal_math.hpp"  // the polynomial log (internal header)

using namespace drivepop::engine;

namespace {

constexpr std::size_t kN = 1 << 20;

std::vector<double> draw(const RunKey& k, Stream s, std::size_t n) {
  NormalStream g(k, s);
  std::vector<double> z(n);
  for (auto& v : z) v = g();
  return z;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b, std::size_t lag) {
  const std::size_t n = std::min(a.size(), b.size()) - lag;
  double sa = 0, sb = 0, sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sa += a[i];
    sb += b[i + lag];
  }
  const double ma = sa / static_cast<double>(n), mb = sb / static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = a[i] - ma, y = b[i + lag] - mb;
    sab += x * y;
    saa += x * x;
    sbb += y * y;
  }
  return sab / std::sqrt(saa * sbb);
}

double normal_tail(double x) {
  return std::erfc(x / std::numbers::sqrt2);
}  // P(|z| > x)

}  // namespace

// The polynomial log and sin/cos agree with libm's Box-Muller on the same words to a few ulp
// (1e-13 absolute over 2^20 normals bounds it well above rounding and far below any bias).
TEST(NormalStream, MatchesLibmBoxMullerOnTheSameWords) {
  NormalStream words(12345), normals(12345);
  double worst = 0;
  for (std::size_t i = 0; i < kN / 2; ++i) {
    const std::uint64_t a = words.next_word(), b = words.next_word();
    const double u1 = 1.0 - static_cast<double>(a >> 12) * 0x1p-52;  // (0, 1]
    const double u2 = static_cast<double>(b >> 12) * 0x1p-52;        // [0, 1)
    const double r = std::sqrt(-2.0 * std::log(u1)), th = 2.0 * std::numbers::pi * u2;
    worst = std::max(worst, std::abs(normals() - r * std::cos(th)));
    worst = std::max(worst, std::abs(normals() - r * std::sin(th)));
  }
  EXPECT_LT(worst, 1e-13);
}

// The logs' range reduction (one integer addition that carries into the exponent when the
// mantissa exceeds sqrt(2)) at its edges: the mantissas next to sqrt(2)'s in every binade of
// (2^-60, 1], double and float, against libm.
TEST(PolyLog, AgreesWithLibmNextToTheRangeReductionsEdge) {
  double worst = 0, worst_f = 0;
  for (int binade = 1; binade <= 60; ++binade)
    for (std::int64_t d = -4; d <= 4; ++d) {
      const std::uint64_t b = (static_cast<std::uint64_t>(1023 - binade) << 52) +
                              0x6A09E667F3BCDULL + static_cast<std::uint64_t>(d);
      double x;
      std::memcpy(&x, &b, sizeof x);
      worst = std::max(worst, std::abs(poly_log(x) - std::log(x)) / std::abs(std::log(x)));
      const std::uint32_t bf = (static_cast<std::uint32_t>(127 - binade) << 23) + 0x3504F3U +
                               static_cast<std::uint32_t>(static_cast<std::int32_t>(d));
      float xf;
      std::memcpy(&xf, &bf, sizeof xf);
      const double ref = std::log(static_cast<double>(xf));
      worst_f =
          std::max(worst_f, std::abs(static_cast<double>(poly_log_f(xf)) - ref) / std::abs(ref));
    }
  EXPECT_LT(worst, 1e-15);
  EXPECT_LT(worst_f, 1.7e-7);
}

// The float log of every u1 the float Box-Muller can draw (2 - x for the 2^23 floats x in [1, 2))
// within the 1.7e-7 relative that normal_math.hpp documents (and exact at u1 = 1).
TEST(PolyLog, FloatLogOfEveryFloatUniformWithinItsDocumentedAccuracy) {
  double worst = 0;
  for (std::uint32_t k = 0; k < (1U << 23); ++k) {
    const std::uint32_t xb = 0x3F800000U | k;
    float x;
    std::memcpy(&x, &xb, sizeof x);
    const float u1 = 2.0F - x;
    const double ref = std::log(static_cast<double>(u1));
    const double got = poly_log_f(u1);
    if (ref == 0.0)
      EXPECT_EQ(got, 0.0);
    else
      worst = std::max(worst, std::abs(got - ref) / std::abs(ref));
  }
  EXPECT_LT(worst, 1.7e-7);
}

TEST(NormalStream, IsAPureFunctionOfKeyAndStream) {
  const RunKey k{3, 1, 4, 1};
  EXPECT_EQ(draw(k, Stream::kProcess, 1000), draw(k, Stream::kProcess, 1000));
  EXPECT_NE(draw(k, Stream::kProcess, 10), draw(k, Stream::kInitialState, 10));
  EXPECT_NE(draw(k, Stream::kProcess, 10), draw({3, 1, 4, 2}, Stream::kProcess, 10));
}

namespace {

// Expects z to look like N(0, 1): its first four moments within 5 standard errors (mean
// 1/sqrt(n), variance sqrt(2/n), skewness sqrt(6/n), excess kurtosis sqrt(24/n)), its tail
// frequencies and its Kolmogorov-Smirnov distance (below).
void expect_standard_normal(const std::vector<double>& z) {
  const double n = static_cast<double>(z.size());
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  for (double v : z) {
    m1 += v;
    m2 += v * v;
    m3 += v * v * v;
    m4 += v * v * v * v;
  }
  m1 /= n, m2 /= n, m3 /= n, m4 /= n;
  EXPECT_LT(std::abs(m1), 5.0 / std::sqrt(n));
  EXPECT_LT(std::abs(m2 - 1.0), 5.0 * std::sqrt(2.0 / n));
  EXPECT_LT(std::abs(m3), 5.0 * std::sqrt(6.0 / n));
  EXPECT_LT(std::abs(m4 - 3.0), 5.0 * std::sqrt(24.0 / n));
  // Tail frequencies P(|z| > x) within 5 binomial standard errors, out to 4.5 sigma.
  for (double x : {1.0, 2.0, 3.0, 4.0, 4.5}) {
    const double p = normal_tail(x);
    const double f = static_cast<double>(std::count_if(z.begin(), z.end(),
                                                       [&](double v) { return std::abs(v) > x; })) /
                     n;
    EXPECT_LT(std::abs(f - p), 5.0 * std::sqrt(p * (1 - p) / n) + 1.0 / n) << "x = " << x;
  }
  // Kolmogorov-Smirnov: sqrt(n) D < 1.95 (p = 0.001).
  std::vector<double> s(z.begin(), z.end());
  std::sort(s.begin(), s.end());
  double d = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double cdf = 0.5 * std::erfc(-s[i] / std::numbers::sqrt2);
    d = std::max({d, std::abs(cdf - static_cast<double>(i) / n),
                  std::abs(cdf - static_cast<double>(i + 1) / n)});
  }
  EXPECT_LT(std::sqrt(n) * d, 1.95);
}

}  // namespace

// Moments of 2^20 normals within 5 standard errors of N(0, 1)'s: mean (se 1/sqrt(n)),
// variance (se sqrt(2/n)), skewness (sqrt(6/n)), excess kurtosis (sqrt(24/n)).
TEST(NormalStream, MomentsAndTails) {
  const auto z = draw({1, 0, 0, 0}, Stream::kProcess, kN);
  expect_standard_normal(z);
}

// Serial correlation at lags 1..12 (a Box-Muller pair is lag 1; the kernel's five normals per
// step make lag 5 matter), of z and of z^2 (pairs share their radius), within 5/sqrt(n).
TEST(NormalStream, NoSerialCorrelation) {
  const auto z = draw({2, 0, 0, 0}, Stream::kProcess, kN);
  std::vector<double> z2(z.size());
  for (std::size_t i = 0; i < z.size(); ++i) z2[i] = z[i] * z[i];
  const double bound = 5.0 / std::sqrt(static_cast<double>(kN));
  for (std::size_t lag = 1; lag <= 12; ++lag) {
    EXPECT_LT(std::abs(correlation(z, z, lag)), bound) << "lag " << lag;
    EXPECT_LT(std::abs(correlation(z2, z2, lag)), bound) << "lag " << lag << " of z^2";
  }
}

// Streams of neighbouring keys (driver, replicate, variant, seed, named stream) are
// uncorrelated, at lag 0 and a few lags either way.
TEST(NormalStream, IndependentAcrossKeysAndStreams) {
  const RunKey base{5, 2, 7, 3};
  const std::size_t n = kN / 4;
  const auto a = draw(base, Stream::kProcess, n);
  const std::vector<std::vector<double>> others = {
      draw({5, 2, 8, 3}, Stream::kProcess, n), draw({5, 2, 7, 4}, Stream::kProcess, n),
      draw({5, 3, 7, 3}, Stream::kProcess, n), draw({6, 2, 7, 3}, Stream::kProcess, n),
      draw(base, Stream::kInitialState, n)};
  const double bound = 5.0 / std::sqrt(static_cast<double>(n));
  for (std::size_t o = 0; o < others.size(); ++o)
    for (std::size_t lag = 0; lag <= 3; ++lag) {
      EXPECT_LT(std::abs(correlation(a, others[o], lag)), bound) << "other " << o << " lag " << lag;
      EXPECT_LT(std::abs(correlation(others[o], a, lag)), bound) << "other " << o << " lag " << lag;
    }
}

// ---- The float-state kernel's stream: normals 2i and 2i + 1 from word i (float_normal_pair).

namespace {

std::vector<double> draw_float(const RunKey& k, std::size_t n) {
  NormalStream g(k, Stream::kProcess);
  std::vector<double> z(n);
  for (std::size_t i = 0; i + 1 < n; i += 2) {
    float z0, z1;
    float_normal_pair(g.next_word(), z0, z1);
    z[i] = z0;
    z[i + 1] = z1;
  }
  return z;
}

}  // namespace

// The uniforms read bits 41-63 (u1) and 9-31 (u2) of the word: xoshiro256+'s weak lowest bits
// (and the 9 below u2's) reach neither, and every other bit moves the pair.
TEST(FloatNormalStream, UniformsReadTheDocumentedBitsOfTheWord) {
  NormalStream g({7, 0, 0, 0}, Stream::kProcess);
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t w = g.next_word();
    float a0, a1, b0, b1;
    float_normal_pair(w, a0, a1);
    float_normal_pair(w ^ 0x1FFULL ^ (0x1FFULL << 32), b0, b1);
    EXPECT_EQ(a0, b0);
    EXPECT_EQ(a1, b1);
    for (int bit : {9, 31, 41, 63}) {
      float_normal_pair(w ^ (1ULL << bit), b0, b1);
      EXPECT_TRUE(a0 != b0 || a1 != b1) << "bit " << bit;
    }
  }
}

// Moments, tails and Kolmogorov-Smirnov of 2^20 float normals, with the double stream's bounds
// (NormalStream.MomentsAndTails): 5 standard errors, and sqrt(n) D < 1.95 (p = 0.001). The KS
// distance also bounds what 23-bit uniforms do to the distribution: the grid of u2 (2^-23) and
// of u1 are far below D's 1.9e-3.
TEST(FloatNormalStream, MomentsTailsAndKolmogorovSmirnov) {
  const auto z = draw_float({1, 0, 0, 0}, kN);
  expect_standard_normal(z);
}

// The two normals of a pair share one word (u1 and u2 from its two halves): their correlation,
// and that of their squares (the shared radius makes z0^2 and z1^2 dependent only through u1,
// which Box-Muller makes independent of the angle), within 5/sqrt(n/2) over 2^19 pairs; and
// successive normals (lags 1-12: the next pair, the kernel's five normals a step) within
// 5/sqrt(n), of z and of z^2.
TEST(FloatNormalStream, NoCorrelationWithinOrBetweenPairs) {
  const auto z = draw_float({2, 0, 0, 0}, kN);
  std::vector<double> z0(kN / 2), z1(kN / 2), q0(kN / 2), q1(kN / 2), z2(kN);
  for (std::size_t i = 0; i < kN / 2; ++i) {
    z0[i] = z[2 * i], z1[i] = z[2 * i + 1];
    q0[i] = z0[i] * z0[i], q1[i] = z1[i] * z1[i];
  }
  for (std::size_t i = 0; i < kN; ++i) z2[i] = z[i] * z[i];
  const double pair_bound = 5.0 / std::sqrt(static_cast<double>(kN / 2));
  EXPECT_LT(std::abs(correlation(z0, z1, 0)), pair_bound);
  EXPECT_LT(std::abs(correlation(q0, q1, 0)), pair_bound);
  const double bound = 5.0 / std::sqrt(static_cast<double>(kN));
  for (std::size_t lag = 1; lag <= 12; ++lag) {
    EXPECT_LT(std::abs(correlation(z, z, lag)), bound) << "lag " << lag;
    EXPECT_LT(std::abs(correlation(z2, z2, lag)), bound) << "lag " << lag << " of z^2";
  }
}

// Neighbouring keys' float streams are uncorrelated, and a float stream is not its double twin
// (pair i reads word i, the double pair words 2i and 2i + 1).
TEST(FloatNormalStream, IndependentAcrossKeysAndOfTheDoubleStream) {
  const RunKey base{5, 2, 7, 3};
  const std::size_t n = kN / 4;
  const auto a = draw_float(base, n);
  const std::vector<std::vector<double>> others = {
      draw_float({5, 2, 8, 3}, n), draw_float({5, 3, 7, 3}, n), draw_float({6, 2, 7, 3}, n),
      draw(base, Stream::kProcess, n)};
  const double bound = 5.0 / std::sqrt(static_cast<double>(n));
  for (std::size_t o = 0; o < others.size(); ++o)
    for (std::size_t lag = 0; lag <= 3; ++lag) {
      EXPECT_LT(std::abs(correlation(a, others[o], lag)), bound) << "other " << o << " lag " << lag;
      EXPECT_LT(std::abs(correlation(others[o], a, lag)), bound) << "other " << o << " lag " << lag;
    }
}
