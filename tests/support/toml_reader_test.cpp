// Tests of support/src/toml_reader.cpp: every refusal names the file, the line of the value, the
// key, the value and the rule; values of the right type read back as written.
#include "drivepop/support/toml_reader.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace drivepop::support {
namespace {

// The message of the std::invalid_argument fn throws ("" if none).
template <class Fn>
std::string refusal(Fn fn) {
  try {
    fn();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// A document whose line n holds the key of the same name as its value's type.
const char* const kDoc =
    "int = 3\n"                        // 1
    "float = 1.5\n"                    // 2
    "text = \"s\"\n"                   // 3
    "flag = true\n"                    // 4
    "list = [1, 2.5]\n"                // 5
    "nan = nan\n"                      // 6
    "neg = -4\n"                       // 7
    "names = [\"a\", \"b\", \"a\"]\n"  // 8
    "empty = []\n"                     // 9
    "multi = [\n"                      // 10
    "  1,\n"                           // 11
    "  \"x\",\n"                       // 12
    "]\n"                              // 13
    "[tab]\n"                          // 14
    "a = 1\n"                          // 15
    "b = 2\n";                         // 16

class TomlReaderTest : public ::testing::Test {
 protected:
  toml::table doc = parse_toml(kDoc, "x.toml");
  TomlReader r{"x.toml"};
  const toml::node& at(const char* key) { return *doc.get(key); }
};

TEST_F(TomlReaderTest, ReadsEachTypeAsWritten) {
  EXPECT_EQ(r.integer(at("int"), "int"), 3);
  EXPECT_EQ(r.number(at("int"), "int"), 3.0);  // an integer is a number too
  EXPECT_EQ(r.number(at("float"), "float"), 1.5);
  EXPECT_EQ(r.string(at("text"), "text"), "s");
  EXPECT_TRUE(r.boolean(at("flag"), "flag"));
  EXPECT_EQ(r.numbers(at("list"), "list"), (std::vector<double>{1.0, 2.5}));
  EXPECT_TRUE(std::isnan(r.number(at("nan"), "nan")));
  EXPECT_EQ(r.table(at("tab"), "tab").size(), 2u);
  EXPECT_EQ(r.array(at("list"), "list").size(), 2u);
  EXPECT_EQ(r.choice(at("text"), "text", {"r", "s"}), "s");
  EXPECT_EQ(r.origin(at("flag")), "x.toml:4");
}

TEST_F(TomlReaderTest, RefusesOtherTypesWithFileLineKeyAndValue) {
  EXPECT_EQ(refusal([&] { r.number(at("text"), "text"); }),
            "x.toml:3: text = \"s\" violates type number");
  EXPECT_EQ(refusal([&] { r.integer(at("float"), "float"); }),
            "x.toml:2: float = 1.5 violates type integer");
  EXPECT_EQ(refusal([&] { r.boolean(at("int"), "int"); }),
            "x.toml:1: int = 3 violates type boolean");
  EXPECT_EQ(refusal([&] { r.string(at("flag"), "flag"); }),
            "x.toml:4: flag = true violates type string");
  EXPECT_EQ(refusal([&] { r.table(at("list"), "list"); }),
            "x.toml:5: list = (array) violates type table");
  EXPECT_EQ(refusal([&] { r.array(at("tab"), "tab"); }),
            "x.toml:14: tab = (table) violates type array");
  EXPECT_EQ(refusal([&] { r.number(at("list"), "list"); }),
            "x.toml:5: list = (array) violates type number");
}

TEST_F(TomlReaderTest, RefusesValuesOutsideTheirRule) {
  EXPECT_EQ(refusal([&] { r.finite_number(at("nan"), "nan"); }),
            "x.toml:6: nan = nan violates finite value");
  EXPECT_EQ(refusal([&] { r.integer(at("neg"), "neg", 0); }),
            "x.toml:7: neg = -4 violates neg >= 0");
  EXPECT_EQ(r.integer(at("neg"), "neg", -4), -4);
  EXPECT_EQ(refusal([&] {
              r.choice(at("text"), "text", {"a", "b"});
            }),
            "x.toml:3: text = \"s\" violates one of \"a\" \"b\"");
  EXPECT_EQ(refusal([&] { r.violates(at("int"), "int", "int > 5"); }),
            "x.toml:1: int = 3 violates int > 5");
}

TEST_F(TomlReaderTest, AnElementIsRefusedAtItsOwnLine) {
  EXPECT_EQ(refusal([&] { r.numbers(at("multi"), "multi"); }),
            "x.toml:12: multi = \"x\" violates type number");
  EXPECT_EQ(refusal([&] { r.strings(at("multi"), "multi"); }),
            "x.toml:11: multi = 1 violates type string");
}

TEST(TomlReader, ChoicesReadDistinctAllowedNames) {
  const toml::table doc = parse_toml("names = [\"b\", \"a\"]\n", "c.toml");
  EXPECT_EQ(TomlReader("c.toml").choices(*doc.get("names"), "names", {"a", "b", "c"}),
            (std::vector<std::string>{"b", "a"}));
}

TEST_F(TomlReaderTest, ChoicesRefusals) {
  EXPECT_EQ(refusal([&] {
              r.choices(at("names"), "names", {"a", "b"});
            }),
            "x.toml:8: names = \"a\" violates: each name at most once");
  EXPECT_EQ(refusal([&] { r.choices(at("names"), "names", {"a"}); }),
            "x.toml:8: names = \"b\" violates one of \"a\"");
  EXPECT_EQ(refusal([&] { r.choices(at("empty"), "empty", {"a"}); }),
            "x.toml:9: empty = (array) violates non-empty array");
}

TEST_F(TomlReaderTest, KeysOfATable) {
  const toml::table& tab = *doc.get("tab")->as_table();
  EXPECT_EQ(r.integer(r.required(tab, "tab", "a"), "tab.a"), 1);
  EXPECT_EQ(refusal([&] { r.required(tab, "tab", "c"); }), "x.toml:14: tab.c: missing key");
  EXPECT_EQ(refusal([&] { r.only_keys(tab, "tab", {"a"}); }),
            "x.toml:16: tab.b: unknown key (allowed here: a)");
  EXPECT_EQ(refusal([&] { r.only_keys(tab, "tab", {"b"}, "not a key of tab"); }),
            "x.toml:15: tab.a: not a key of tab");
  EXPECT_EQ(refusal([&] { r.only_keys(tab, "tab", {"a", "b"}); }), "");
  EXPECT_EQ(refusal([&] {
              r.unknown_key(at("int"), "int", {"a", "b"});
            }),
            "x.toml:1: int: unknown key (allowed here: a, b)");
}

TEST_F(TomlReaderTest, ATableOfRequiredKeys) {
  const TomlTable root(r, doc, "");
  const TomlTable tab = root.table("tab");
  EXPECT_EQ(tab.key("a"), "tab.a");
  EXPECT_EQ(tab.integer("b"), 2);
  EXPECT_EQ(root.numbers("list", 2), (std::vector<double>{1.0, 2.5}));
  EXPECT_EQ(refusal([&] { root.numbers("list", 3); }),
            "x.toml:5: list: has 2 elements, expected 3");
  EXPECT_EQ(refusal([&] { tab.string("a"); }), "x.toml:15: tab.a = 1 violates type string");
  EXPECT_EQ(refusal([&] { root.table("int"); }), "x.toml:1: int = 3 violates type table");
  EXPECT_EQ(refusal([&] { tab.fail("a", "too small"); }), "x.toml:15: tab.a: too small");
  EXPECT_EQ(refusal([&] { tab.fail("z", "needed"); }), "x.toml:14: tab.z: needed");
  EXPECT_EQ(refusal([&] { tab.fail_table("is wrong"); }), "x.toml:14: tab: is wrong");
  EXPECT_EQ(refusal([&] { root.integer("neg", 0); }), "x.toml:7: neg = -4 violates neg >= 0");
}

TEST(TomlReader, AValueWithoutALineNamesTheFileAlone) {
  const toml::value<std::int64_t> v(7);
  EXPECT_EQ(refusal([&] { TomlReader("mem").string(v, "k"); }), "mem: k = 7 violates type string");
}

TEST(TomlReader, SyntaxErrorsNameLineAndColumn) {
  const std::string e = refusal([] { parse_toml("a = 1\nb = [\n", "y.toml"); });
  EXPECT_EQ(e.rfind("y.toml:", 0), 0u) << e;
  EXPECT_NE(e.find(": TOML syntax error: "), std::string::npos) << e;
  EXPECT_EQ(refusal([] { parse_toml("a = 1\na = 2\n", "y.toml"); }).rfind("y.toml:2:", 0), 0u);
}

}  // namespace
}  // namespace drivepop::support
