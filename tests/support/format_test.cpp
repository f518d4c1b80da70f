#include "drivepop/support/format.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace drivepop::support {
namespace {

double read(const std::string& s) {
  double v = 0.0;
  std::from_chars(s.data(), s.data() + s.size(), v);
  return v;
}

TEST(Format, ShortestReadsBackExactly) {
  for (double v : {0.1, 1.0 / 3.0, -2.2250738585072014e-308, 5e-324, 1.7976931348623157e308,
                   123456789.125, -0.0}) {
    EXPECT_EQ(read(shortest(v)), v) << shortest(v);
  }
  EXPECT_EQ(shortest(0.1), "0.1");
  EXPECT_EQ(shortest(-2.2250738585072014e-308), "-2.2250738585072014e-308");
}

TEST(Format, DigitsIsPrintfsG) {
  char buf[64];
  for (double v : {0.1, 1.0 / 3.0, 1e21, 123456.5, -7.25e-9}) {
    for (int n : {6, 17}) {
      std::snprintf(buf, sizeof buf, "%.*g", n, v);
      EXPECT_EQ(digits(v, n), buf) << v << " " << n;
    }
  }
  EXPECT_EQ(read(digits(1.0 / 3.0, 17)), 1.0 / 3.0);
  EXPECT_THROW(digits(1.0, 0), std::invalid_argument);
}

TEST(Format, PrintfStringHasNoLengthLimit) {
  const std::string long_word(2000, 'x');
  const std::string s = printf_string("[%s] %.3f", long_word.c_str(), 2.5);
  EXPECT_EQ(s.size(), 2000u + 8u);
  EXPECT_EQ(s.substr(2001), "] 2.500");
  EXPECT_EQ(printf_string("%s", ""), "");
}

}  // namespace
}  // namespace drivepop::support
