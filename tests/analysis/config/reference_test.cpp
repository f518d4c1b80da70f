// The configuration reference's generated part (docs/guide/configuration.md, between the
// markers) is what the key registry renders: a key added to the registry fails this test until
// the page is regenerated.
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "drivepop/analysis/config/config.hpp"

namespace drivepop::analysis {
namespace {

constexpr std::string_view kBegin = "<!-- BEGIN GENERATED: registry_markdown() -->\n";
constexpr std::string_view kEnd = "<!-- END GENERATED -->";

TEST(ConfigReference, TheGuidesTableIsWhatTheRegistryRenders) {
  std::ifstream in(std::string(DRIVEPOP_SOURCE_DIR) + "/docs/guide/configuration.md");
  ASSERT_TRUE(in) << "docs/guide/configuration.md";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string page = ss.str();
  const auto b = page.find(kBegin);
  const auto e = page.find(kEnd);
  ASSERT_NE(b, std::string::npos) << "no begin marker";
  ASSERT_NE(e, std::string::npos) << "no end marker";
  ASSERT_LT(b, e);
  const std::string committed = page.substr(b + kBegin.size(), e - b - kBegin.size());
  const std::string rendered = registry_markdown();
  if (committed != rendered) std::ofstream("registry_markdown.md") << rendered;
  EXPECT_EQ(committed, rendered)
      << "docs/guide/configuration.md's generated part is out of date; replace it with "
         "registry_markdown.md (written to the test's working directory)";
}

TEST(ConfigReference, EveryNumericKeyHasARowWithItsUnits) {
  const std::string md = registry_markdown();
  for (const auto& key : numeric_keys()) {
    const std::string row = "| `" + key + "` | " + std::string(numeric_key_units(key)) + " | `";
    EXPECT_NE(md.find(row), std::string::npos) << key;
  }
  EXPECT_NE(md.find("| `simulation.dt_s` | s | `0.01` |"), std::string::npos);
  EXPECT_NE(md.find("| `seed` |  | `1` |"), std::string::npos);
}

}  // namespace
}  // namespace drivepop::analysis
