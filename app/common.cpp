#include "common.hpp"

#include "drivepop/analysis/config/config.hpp"

#include <sys/statfs.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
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

// What kind of special file `p` is ("" for a regular file, a missing one or a directory).
std::string special_kind(const fs::path& p) {
  std::error_code ec;
  switch (fs::status(p, ec).type()) {
    case fs::file_type::fifo:
      return "a FIFO";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::socket:
      return "a socket";
    case fs::file_type::unknown:
      return "a special file";
    default:
      return "";
  }
}

// Why files cannot be created in `dir` although access() may allow it (root, or a kernel file
// system such as /proc that refuses new files), or "".
std::string not_creatable(const fs::path& dir) {
  struct statvfs vs {};
  if (::statvfs(dir.c_str(), &vs) == 0 && (vs.f_flag & ST_RDONLY) != 0)
    return "a read-only file system";
  struct statfs fsinfo {};
  if (::statfs(dir.c_str(), &fsinfo) != 0) return "";
  // proc, sysfs, devpts, cgroup, cgroup2, debugfs, tracefs, securityfs, configfs, bpf, pstore
  constexpr long kPseudo[] = {
      0x9fa0,     0x62656572, 0x1cd1,     0x27e0eb,   0x63677270,
      0x64626720, 0x74726163, 0x73636673, 0x62656570, static_cast<long>(0xcafe4a11),
      0x6165676c};
  for (long magic : kPseudo)
    if (static_cast<long>(fsinfo.f_type) == magic) return "a kernel pseudo file system";
  return "";
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

}  // namespace

void check_output_path(const std::string& option, const std::string& path,
                       const std::vector<std::string>& inputs, bool replace,
                       const std::string& replace_flag) {
  if (path.empty()) refuse(option, path, "a file name is required");
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  // The non-throwing forms: a path under a directory that cannot be searched is refused like
  // a missing one, not reported as an I/O failure.
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    refuse(option, path, "directory '" + dir.string() + "' does not exist");
  if (fs::is_directory(p, ec)) refuse(option, path, "is a directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    refuse(option, path, "directory '" + dir.string() + "' is not writable");
  if (const std::string why = not_creatable(dir); !why.empty())
    refuse(option, path, "directory '" + dir.string() + "' is not writable (" + why + ")");
  for (const fs::path& f : {p, fs::path(path + ".part")})
    if (const std::string kind = special_kind(f); !kind.empty())
      refuse(option, path,
             "'" + f.string() + "' is " + kind +
                 ", not a regular file (an output is never written over a special file, "
                 "--force or not)");
  for (const auto& in : inputs)
    if (!in.empty() && same_file(p, in))
      refuse(option, path, "is the input file '" + in + "' (an output never overwrites an input)");
  if (!replace && fs::exists(p, ec))
    refuse(option, path, "the file exists (pass " + replace_flag + " to replace it)");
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

namespace {

// The line of a "<file>:<line>" origin (the largest number for another origin).
std::size_t line_of(const std::string& origin) {
  const auto colon = origin.rfind(':');
  const std::string digits = colon == std::string::npos ? "" : origin.substr(colon + 1);
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
    return std::numeric_limits<std::size_t>::max();
  return std::stoul(digits);
}

// Where a section was given: the first of its keys (or tables) in the file, else the file.
std::string section_origin(const analysis::Config& c, const std::string& section) {
  const std::string prefix = section + ".";
  std::string where;
  const auto consider = [&](const std::string& origin) {
    if (where.empty() || line_of(origin) < line_of(where)) where = origin;
  };
  for (const auto& [key, origin] : c.origin)
    if (key.rfind(prefix, 0) == 0) consider(origin);
  if (section == "sensitivity")
    for (const auto& in : c.sensitivity.inputs) consider(in.origin);
  return where.empty() ? analysis::origin_of(c, "") : where;
}

bool section_given(const analysis::Config& c, const std::string& section) {
  if (section == "sensitivity") return c.sensitivity.given || !c.sensitivity.inputs.empty();
  const std::string prefix = section + ".";
  const auto it = c.origin.lower_bound(prefix);
  return it != c.origin.end() && it->first.rfind(prefix, 0) == 0;
}

}  // namespace

std::vector<std::string> unused_section_warnings(const analysis::Config& c,
                                                 const std::string& command) {
  std::vector<std::string> out;
  const auto warn = [&](const std::string& section, const std::string& why) {
    if (section_given(c, section))
      out.push_back(section_origin(c, section) + ": warning: [" + section +
                    "] does nothing in `drivepop " + command + "` (" + why + ")");
  };
  warn("sensitivity", "it is read by `drivepop sensitivity` alone");
  if (command == "simulate")
    warn("population", "its drivers come from --drivers, or are the ten drivers of Table 4");
  return out;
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

CLI::Validator count_value(bool strict, std::uint64_t max) {
  const std::string rule =
      std::string(strict ? "> 0" : ">= 0") + (max > 0 ? " and <= " + std::to_string(max) : "");
  return CLI::Validator(
      [strict, max, rule](std::string& text) -> std::string {
        if (text.empty() || text.size() > 19 ||
            text.find_first_not_of("0123456789") != std::string::npos)
          return text + " violates " + rule + " (a whole number)";
        const unsigned long long v = std::stoull(text);
        if ((strict && v == 0) || (max > 0 && v > max)) return text + " violates " + rule;
        return {};
      },
      rule, strict ? "COUNT" : "COUNT0");
}

namespace {

std::string num_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

CLI::Validator real_in(double lo, double hi, bool lo_open, bool hi_open, const std::string& name) {
  const std::string rule =
      num_text(lo) + (lo_open ? " < " : " <= ") + name + (hi_open ? " < " : " <= ") + num_text(hi);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double v = 0.0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          return text + " violates " + rule + " (not a number)";
        }
        if (used != text.size() || !std::isfinite(v))
          return text + " violates " + rule + " (not a number)";
        const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
        return ok ? std::string() : text + " violates " + rule;
      },
      rule, "NUMBER");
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
