// libFuzzer target: the subject CSV reader (population::parse_csv + subjects_from_table). Any
// input yields at least kMinSubjects subjects or std::invalid_argument; nothing else.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "drivepop/population/model.hpp"
#include "drivepop/population/tables.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto s = drivepop::population::subjects_from_table(
        drivepop::population::parse_csv(text, "fuzz.csv"));
    if (static_cast<std::size_t>(s.values.rows()) < drivepop::population::kMinSubjects)
      std::abort();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
