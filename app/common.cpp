#include "common.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace drivepop::app {

namespace fs = std::filesystem;

std::unique_ptr<tbb::global_control> thread_limit(int n) {
  if (n <= 0) return nullptr;
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                               static_cast<std::size_t>(n));
}

namespace {

[[noreturn]] void refuse(const std::string& option, const std::string& path,
                         const std::string& why) {
  throw std::invalid_argument(option + " = \"" + path + "\" violates: " + why);
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

}  // namespace

void check_output_path(const std::string& option, const std::string& path,
                       const std::vector<std::string>& inputs, bool replace) {
  if (path.empty()) refuse(option, path, "a file name is required");
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir))
    refuse(option, path, "directory '" + dir.string() + "' does not exist");
  if (fs::is_directory(p)) refuse(option, path, "is a directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    refuse(option, path, "directory '" + dir.string() + "' is not writable");
  for (const auto& in : inputs)
    if (!in.empty() && same_file(p, in))
      refuse(option, path, "is the input file '" + in + "' (an output never overwrites an input)");
  if (!replace && fs::exists(p))
    refuse(option, path, "the file exists (pass --force to replace it)");
}

void check_distinct_outputs(const std::string& option_a, const std::string& a,
                            const std::string& option_b, const std::string& b) {
  if (!a.empty() && !b.empty() && same_file(a, b))
    refuse(option_b, b, "is also " + option_a + " (two outputs need two files)");
}

double physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? static_cast<double>(pages) * static_cast<double>(size) : 0.0;
}

void check_size(const std::string& what, double memory_bytes, double disk_bytes,
                const std::string& out_path) {
  auto gib = [](double b) {
    std::ostringstream os;
    os.precision(3);
    os << b / (1024.0 * 1024.0 * 1024.0) << " GiB";
    return os.str();
  };
  const double mem = physical_memory_bytes();
  if (mem > 0.0 && memory_bytes > mem)
    throw std::invalid_argument(what + " violates the memory pre-flight: needs about " +
                                gib(memory_bytes) + ", the machine has " + gib(mem));
  const fs::path dir =
      fs::path(out_path).parent_path().empty() ? fs::path(".") : fs::path(out_path).parent_path();
  std::error_code ec;
  const fs::space_info s = fs::space(dir, ec);
  if (!ec && disk_bytes > static_cast<double>(s.available))
    throw std::invalid_argument(what + " violates the disk pre-flight: writes about " +
                                gib(disk_bytes) + ", '" + dir.string() + "' has " +
                                gib(static_cast<double>(s.available)) + " free");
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

CLI::Validator seed_value() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const std::string rule = " violates 0 <= seed < 2^63 (decimal digits)";
        if (text.empty() || text.size() > 19 ||
            text.find_first_not_of("0123456789") != std::string::npos)
          return text + rule;
        if (std::stoull(text) > static_cast<unsigned long long>(INT64_MAX)) return text + rule;
        return {};
      },
      "0 <= seed < 2^63", "SEED");
}

}  // namespace drivepop::app
