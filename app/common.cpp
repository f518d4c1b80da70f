#include "common.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace drivepop::app {

std::unique_ptr<tbb::global_control> thread_limit(int n) {
  if (n <= 0) return nullptr;
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                               static_cast<std::size_t>(n));
}

void check_output_path(const std::string& option, const std::string& path) {
  if (path.empty())
    throw std::invalid_argument(option + " = \"\" violates: a file name is required");
  const std::filesystem::path p(path);
  const auto dir = p.parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw std::invalid_argument(option + " = \"" + path + "\" violates: directory '" +
                                dir.string() + "' does not exist");
  if (std::filesystem::is_directory(p))
    throw std::invalid_argument(option + " = \"" + path + "\" violates: is a directory");
}

std::string command_line(const CLI::App* sub) {
  std::string s = "drivepop " + sub->get_name();
  for (const auto& a : sub->remaining(false)) s += " " + a;
  for (const auto* opt : sub->get_options()) {
    if (opt->count() == 0) continue;
    s += " " + opt->get_name();
    for (const auto& r : opt->results()) s += " " + r;
  }
  return s;
}

namespace {

CLI::Validator bound_check(bool strict) {
  const std::string rule = strict ? "> 0" : ">= 0";
  return CLI::Validator(
      [strict, rule](std::string& text) -> std::string {
        double v = 0.0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          return text + " violates: not a number";
        }
        if (used != text.size() || !std::isfinite(v)) return text + " violates: not a number";
        if (strict ? !(v > 0.0) : !(v >= 0.0)) return text + " violates " + rule;
        return {};
      },
      rule, strict ? "POSITIVE" : "NONNEGATIVE");
}

}  // namespace

CLI::Validator positive() {
  return bound_check(true);
}
CLI::Validator non_negative() {
  return bound_check(false);
}

}  // namespace drivepop::app
