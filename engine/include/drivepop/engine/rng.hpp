#pragma once
// Random streams as a pure function of (seed, variant, driver, replicate, named stream), so any
// run can be replayed alone and results never depend on thread count, batch size or ranks.

#include <cstdint>

#include <boost/random/mersenne_twister.hpp>

namespace drivepop::engine {

// Named streams. New uses of randomness get a new name; an existing name never changes meaning.
enum class Stream : std::uint64_t {
  kInitialState = 1,  // stationary draw of the noise-filter states at t = 0
  kProcess = 2,       // discrete process noise of the closed loop, one vector per step
  kPopulation = 16,   // synthetic-driver sampling (population/), keyed by driver index
  kBootstrap = 17,    // bootstrap resampling in population fitting
  // Bootstrap over drivers of the stability boundaries (analysis/stability), keyed by variant and
  // resample.
  kStabilityBootstrap = 18,
  kSensitivity = 19,  // global sensitivity analysis (analysis/sensitivity): points, bootstrap
};

struct RunKey {
  std::uint64_t seed = 1;
  std::uint64_t variant = 0;
  std::uint64_t driver = 0;
  std::uint64_t replicate = 0;
};

using RandomEngine = boost::random::mt19937_64;

// SplitMix64 finaliser: a bijective 64-bit mix.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// 64-bit seed of one named stream of one run: a hash chain over all five coordinates.
constexpr std::uint64_t stream_seed(const RunKey& k, Stream s) {
  std::uint64_t h = mix64(k.seed);
  h = mix64(h ^ k.variant);
  h = mix64(h ^ k.driver);
  h = mix64(h ^ k.replicate);
  return mix64(h ^ static_cast<std::uint64_t>(s));
}

inline RandomEngine make_engine(const RunKey& k, Stream s) {
  return RandomEngine(stream_seed(k, s));
}

// The version of the float-state kernel's normals (BatchedKernel with Precision::kFloat: which
// stream words make which normal), recorded in a sweep's checkpoint so that a resume never
// joins runs of two versions. 1 (before): normal pair i from the high 32 bits of words 2i and
// 2i + 1 (the words of the double pair i). 2: normal pair i from word i alone, u1 from its bits
// 41-63 and u2 from bits 9-31 (normal_math.hpp, float_normal_pair).
inline constexpr std::int64_t kFloatStreamVersion = 2;

// Standard normals of the closed-loop streams (kInitialState, kProcess): xoshiro256+ seeded by
// SplitMix64 from stream_seed(key, stream), Box-Muller with drivepop's own polynomial log and
// sin/cos. Normal 2j and 2j+1 come from words 2j and 2j+1 of the generator. The batched kernel
// runs the same arithmetic in SIMD lanes, so a double lane reproduces this sequence: the same
// operations in the same order on every CPU path (the engine fuses no multiply-add:
// docs/performance.md, "One arithmetic on every path").
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed);
  NormalStream(const RunKey& k, Stream s) : NormalStream(stream_seed(k, s)) {}
  double operator()();        // the next standard normal
  std::uint64_t next_word();  // the next raw 64-bit word (tests of the generator)

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace drivepop::engine
