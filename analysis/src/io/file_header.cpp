// The root attributes every drivepop file carries (docs/guide/results-format.md, "Root
// attributes"): written by write_root_attributes, read back by read_file_info, the format and
// version checked by require_format. A new provenance attribute: one line in each of the first
// two (and a FileInfo field).
#include <ctime>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/engine/stepper.hpp"

#ifndef DRIVEPOP_VERSION
#define DRIVEPOP_VERSION "unknown"
#endif

namespace drivepop::analysis {

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void write_root_attributes(h5::File& file, std::string_view format, std::int64_t version,
                           const ResultsHeader& header) {
  h5::Group root = file.root();
  root.set_attribute("format", format);
  root.set_attribute("format_version", version);
  root.set_attribute("software_version", software_version());
  root.set_attribute("seed", header.seed);
  root.set_attribute("config", header.config_text);
  root.set_attribute("command", header.command);
  root.set_attribute("created_utc", utc_now());
  // The batched kernel's instruction-set path of the process that created the file (every path
  // gives the same bits: docs/performance.md).
  root.set_attribute("simd_path", engine::to_string(engine::default_kernel_path()));
  root.set_attribute("complete", std::int64_t{0});
}

std::string_view software_version() noexcept {
  return DRIVEPOP_VERSION;
}

FileInfo read_file_info(const h5::File& file) {
  const h5::Group root = file.root();
  if (!root.has_attribute("format"))
    throw FormatError("'" + file.path() +
                      "' is not a drivepop file: its root has no 'format' attribute");
  FileInfo info;
  info.format = root.string_attribute("format");
  if (!root.has_attribute("format_version"))
    throw FormatError("'" + file.path() + "' (" + info.format +
                      ") has no 'format_version' attribute");
  info.format_version = root.attribute<std::int64_t>("format_version");
  auto text = [&](const char* name) {
    return root.has_attribute(name) ? root.string_attribute(name) : std::string();
  };
  info.software_version = text("software_version");
  info.config_text = text("config");
  info.command = text("command");
  info.created_utc = text("created_utc");
  if (root.has_attribute("seed")) info.seed = root.attribute<std::uint64_t>("seed");
  info.complete = root.has_attribute("complete") && root.attribute<std::int64_t>("complete") == 1;
  return info;
}

void require_results_format(const FileInfo& info, const std::string& path) {
  if (info.format == kResultsFormat && info.format_version == 1) return;  // still read
  if (info.format == kResultsFormat && info.format_version != kResultsFormatVersion)
    throw FormatError("'" + path + "': " + info.format + " format_version " +
                      std::to_string(info.format_version) + " is not supported (drivepop " +
                      std::string(software_version()) + " reads versions 1 and " +
                      std::to_string(kResultsFormatVersion) + ")");
  require_format(info, kResultsFormat, kResultsFormatVersion, path);
}

void require_format(const FileInfo& info, std::string_view format, std::int64_t version,
                    const std::string& path) {
  if (info.format != format)
    throw FormatError("'" + path + "' is a '" + info.format + "' file, expected '" +
                      std::string(format) + "'");
  if (info.format_version != version)
    throw FormatError("'" + path + "': " + info.format + " format_version " +
                      std::to_string(info.format_version) + " is not supported (drivepop " +
                      std::string(software_version()) + " reads version " +
                      std::to_string(version) + ")");
}

}  // namespace drivepop::analysis
