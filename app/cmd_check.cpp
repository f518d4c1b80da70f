// drivepop check: verifies a sweep's results file (complete, or an interrupted OUT.part)
// against the checksum of every finished block (/checkpoint/block_fnv1a64), reading only.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "common.hpp"
#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"

namespace drivepop::app {
namespace {

using analysis::BlockVerdict;
using analysis::FormatError;

// One line on stdout when the file is intact; FormatError (exit 1) naming the first bad block
// when it is damaged, or saying why it cannot be verified.
void check_file(const std::string& path) {
  std::optional<analysis::h5::File> file;
  try {
    file.emplace(analysis::h5::File::open(path));
  } catch (const analysis::h5::Error& e) {
    throw FormatError("check: '" + path + "' is damaged: it cannot be opened as HDF5 (" +
                      e.operation() + " failed)");
  }
  BlockVerdict v;
  bool complete = false;
  try {
    const analysis::h5::Group root = file->root();
    complete = root.has_attribute("complete") && root.attribute<std::int64_t>("complete") == 1;
    v = analysis::verify_blocks(*file);
  } catch (const analysis::h5::Error& e) {
    throw FormatError("check: '" + path + "' is damaged: " + e.brief());
  } catch (const std::exception& e) {
    throw FormatError("check: '" + path + "' is damaged: " + e.what());
  }
  if (v.status == BlockVerdict::Status::unverifiable)
    throw FormatError("check: cannot verify '" + path + "': " + v.reason);
  if (v.status == BlockVerdict::Status::damaged)
    throw FormatError("check: '" + path + "' is damaged: " + v.reason);
  if (complete && v.done != v.blocks)
    throw FormatError("check: '" + path + "' is damaged: complete = 1 but only " +
                      std::to_string(v.done) + " of " + std::to_string(v.blocks) +
                      " blocks are marked done");
  if (complete)
    std::printf("%s: intact: every block (%llu) matches its checksum; complete\n", path.c_str(),
                static_cast<unsigned long long>(v.blocks));
  else
    std::printf(
        "%s: intact: %llu of %llu blocks finished, each matches its checksum; "
        "complete = 0 (an interrupted sweep: --resume continues it)\n",
        path.c_str(), static_cast<unsigned long long>(v.done),
        static_cast<unsigned long long>(v.blocks));
}

}  // namespace

void add_check(CLI::App& root) {
  auto* sub = root.add_subcommand(
      "check",
      "Verify a sweep's results file (or its OUT.part) against the checksum of every finished "
      "block: exit 0 intact, 1 damaged (naming the first bad block) or not verifiable");
  auto file = std::make_shared<std::string>();
  sub->add_option("FILE", *file, "The results file (.h5 or .h5.part) of drivepop sweep")
      ->required()
      ->check(CLI::ExistingFile);
  sub->callback([file] { check_file(*file); });
}

}  // namespace drivepop::app
