#pragma once
// Numbers as text. shortest(v) is the shortest decimal that reads back to v exactly
// (std::to_chars); digits(v, n) is printf's %.<n>g (n = 17 reads back to v too, with the
// trailing digits of the binary value); printf_string is printf into a std::string of any
// length.
#include <string>

namespace drivepop::support {

std::string shortest(double v);
std::string digits(double v, int significant);

__attribute__((format(printf, 1, 2))) std::string printf_string(const char* format, ...);

}  // namespace drivepop::support
