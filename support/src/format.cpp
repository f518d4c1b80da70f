#include "drivepop/support/format.hpp"

#include <charconv>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>

namespace drivepop::support {

std::string shortest(double v) {
  char buf[32];  // the longest shortest form, "-2.2250738585072014e-308", has 24
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string digits(double v, int significant) {
  if (significant < 1 || significant > 17)
    throw std::invalid_argument("digits: significant = " + std::to_string(significant) +
                                " violates 1 <= significant <= 17");
  char buf[40];  // sign, 17 digits, point, exponent
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, significant);
  return std::string(buf, r.ptr);
}

std::string printf_string(const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  if (n < 0) {
    va_end(again);
    throw std::invalid_argument(std::string("printf_string: bad format \"") + format + "\"");
  }
  std::string out(static_cast<std::size_t>(n) + 1, '\0');
  std::vsnprintf(out.data(), out.size(), format, again);
  va_end(again);
  out.resize(static_cast<std::size_t>(n));
  return out;
}

}  // namespace drivepop::support
