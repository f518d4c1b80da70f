#pragma once
// printf into a std::string, for the fixed-width rows of the population's text reports
// (model.cpp's fit report, predictive.cpp's leave-one-out table). Rows are short: the result
// is cut at 511 characters.
#include <cstdarg>
#include <cstdio>
#include <string>

namespace drivepop::population::detail {

__attribute__((format(printf, 1, 2))) inline std::string strf(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}

}  // namespace drivepop::population::detail
