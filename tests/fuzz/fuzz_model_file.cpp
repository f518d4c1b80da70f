// libFuzzer target: the population model file (population::parse_model_toml). Any input either
// reads or is refused with std::invalid_argument; a model read writes back (model_to_toml) as
// text that reads to the same text (the format's exact round trip).
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

#include "drivepop/population/model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace dp = drivepop::population;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  dp::PopulationModel m;
  try {
    m = dp::parse_model_toml(text, "fuzz.toml");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const std::string once = dp::model_to_toml(m);
  if (dp::model_to_toml(dp::parse_model_toml(once, "again.toml")) != once) std::abort();
  return 0;
}
