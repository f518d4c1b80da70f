// libFuzzer target: the driver CSV reader (population::parse_csv + drivers_from_table). Any input
// yields drivers that pass engine::validate, or std::invalid_argument; nothing else.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "drivepop/engine/driver.hpp"
#include "drivepop/population/tables.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto drivers =
        drivepop::population::drivers_from_table(drivepop::population::parse_csv(text, "fuzz.csv"));
    if (drivers.empty()) std::abort();  // the reader promises at least one row
    for (const auto& d : drivers) drivepop::engine::validate(d);  // must not throw
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
