// libFuzzer target: the study configuration TOML (analysis::parse_config). Any input either
// parses or is refused with std::invalid_argument; a parsed configuration writes itself back
// (to_toml) as text that parses to the same configuration. Anything else (a crash, a sanitizer
// report, another exception, a failed round trip) is a finding.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

#include "drivepop/analysis/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  drivepop::analysis::Config c;
  try {
    c = drivepop::analysis::parse_config(text, "fuzz.toml");
  } catch (const std::invalid_argument&) {
    return 0;  // refused: the expected outcome for most inputs
  }
  const std::string once = drivepop::analysis::to_toml(c);
  const std::string twice =
      drivepop::analysis::to_toml(drivepop::analysis::parse_config(once, "again.toml"));
  if (once != twice) std::abort();
  return 0;
}
