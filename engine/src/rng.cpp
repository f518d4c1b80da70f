#include "drivepop/engine/rng.hpp"

#include "normal_math.hpp"

namespace drivepop::engine {

NormalStream::NormalStream(std::uint64_t seed) {
  xoshiro_seed(seed, s_);
}

std::uint64_t NormalStream::next_word() {
  Xoshiro256Plus<std::uint64_t> g{s_[0], s_[1], s_[2], s_[3]};
  const std::uint64_t r = g.next();
  s_[0] = g.s0;
  s_[1] = g.s1;
  s_[2] = g.s2;
  s_[3] = g.s3;
  return r;
}

double NormalStream::operator()() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const std::uint64_t a = next_word();
  const std::uint64_t b = next_word();
  double z0, z1;
  normal_pair<double>(a, b, z0, z1);
  spare_ = z1;
  has_spare_ = true;
  return z0;
}

}  // namespace drivepop::engine
