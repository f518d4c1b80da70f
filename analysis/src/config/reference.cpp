// The configuration reference as the key registry renders it: every key with its units and its
// default, the Markdown table docs/guide/configuration.md holds between its generated markers.
#include <string>

#include "drivepop/support/format.hpp"
#include "keys.hpp"

namespace drivepop::analysis {

std::string registry_markdown() {
  Config defaults;
  std::string out = "| key | units | default |\n|---|---|---|\n";
  auto row = [&](std::string_view key, std::string_view units, const std::string& value) {
    out += "| `" + std::string(key) + "` | " + std::string(units) + " | `" + value + "` |\n";
  };
  for (const auto& k : config_detail::settings())
    if (k.key.find('.') == std::string_view::npos) row(k.key, "", k.write(defaults));
  for (const auto& k : config_detail::registry())
    row(k.key, k.units, support::shortest(k.ref(defaults)));
  for (const auto& k : config_detail::settings())
    if (k.key.find('.') != std::string_view::npos) row(k.key, "", k.write(defaults));
  return out;
}

}  // namespace drivepop::analysis
