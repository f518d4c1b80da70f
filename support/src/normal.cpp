#include "drivepop/support/normal.hpp"

#include <boost/math/distributions/normal.hpp>

namespace drivepop::support {
namespace {

const boost::math::normal kStandard{};

}  // namespace

double normal_cdf(double z) {
  return boost::math::cdf(kStandard, z);
}

double normal_sf(double z) {
  return boost::math::cdf(boost::math::complement(kStandard, z));
}

double normal_quantile(double p) {
  return boost::math::quantile(kStandard, p);
}

}  // namespace drivepop::support
