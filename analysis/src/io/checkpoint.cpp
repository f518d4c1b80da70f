#include "drivepop/analysis/io/checkpoint.hpp"

#include <bit>
#include <sstream>

#include "drivepop/analysis/io/results.hpp"

namespace drivepop::analysis {
namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string line; std::getline(is, line);) out.push_back(line);
  return out;
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

std::uint64_t fnv1a64(std::span<const unsigned char> bytes, std::uint64_t h) {
  for (unsigned char b : bytes) {
    h ^= b;
    h *= 1099511628211ull;
  }
  return h;
}

std::uint64_t drivers_hash(const std::vector<engine::Driver>& drivers) {
  std::uint64_t h = fnv1a64({});
  for (const auto& d : drivers)
    for (std::size_t c = 0; c < engine::kDriverColumns.size(); ++c) {
      const auto bits = std::bit_cast<std::uint64_t>(engine::driver_field(d, c));
      unsigned char b[8];
      for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(bits >> (8 * i));
      h = fnv1a64(b, h);
    }
  return h;
}

std::string identity_difference(const CheckpointIdentity& f, const CheckpointIdentity& n) {
  if (f.software_version != n.software_version)
    return "software version: the file was written by drivepop " + f.software_version +
           ", this is drivepop " + n.software_version;
  if (f.seed != n.seed)
    return "seed: the file has " + std::to_string(f.seed) + ", this sweep " +
           std::to_string(n.seed);
  if (f.config_text != n.config_text) {
    const auto a = lines_of(f.config_text), b = lines_of(n.config_text);
    for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
      const std::string x = i < a.size() ? a[i] : "", y = i < b.size() ? b[i] : "";
      if (x != y)
        return "configuration line " + std::to_string(i + 1) + ": the file has '" + x +
               "', this sweep '" + y + "'";
    }
    return "configuration text";
  }
  if (f.drivers_hash != n.drivers_hash)
    return "drivers: the file's population differs (hash " + hex(f.drivers_hash) + " vs " +
           hex(n.drivers_hash) + ")";
  if (f.blocks != n.blocks || f.block_drivers != n.block_drivers)
    return "work blocks: the file has " + std::to_string(f.blocks) + " blocks of " +
           std::to_string(f.block_drivers) + " drivers, this sweep " + std::to_string(n.blocks) +
           " of " + std::to_string(n.block_drivers);
  return "";
}

Checkpoint Checkpoint::create(h5::File& file, const CheckpointIdentity& id, std::size_t fields) {
  h5::Group g = file.root().create_group("checkpoint");
  g.set_attribute("description",
                  "sweep progress: block b of the plan (docs/sweeps.md) is on disk when "
                  "block_done[b] = 1; block_counts[b] are its summary partials");
  g.set_attribute("seed", id.seed);
  g.set_attribute("software_version", id.software_version);
  g.set_attribute("config_fnv1a64",
                  fnv1a64({reinterpret_cast<const unsigned char*>(id.config_text.data()),
                           id.config_text.size()}));
  g.set_attribute("drivers_fnv1a64", id.drivers_hash);
  g.set_attribute("blocks", id.blocks);
  g.set_attribute("block_drivers", id.block_drivers);
  const auto blocks = static_cast<hsize_t>(id.blocks);
  h5::Dataset done =
      g.create_fixed_dataset<std::uint8_t>("block_done", {blocks}, {}, std::uint8_t{0});
  done.set_attribute("description", "1: the block's cells and counts are on disk");
  h5::Dataset counts =
      g.create_fixed_dataset<std::int64_t>("block_counts", {blocks, fields}, {}, std::int64_t{-1});
  counts.set_attribute(
      "description",
      "per block: drivers, runs, stable, diverged, sdlp_runs, lane_exceed, unadapted "
      "(-1: not written)");
  return Checkpoint(std::move(done), std::move(counts), id, fields);
}

Checkpoint Checkpoint::open(const h5::File& file) {
  const h5::Group root = file.root();
  if (!root.is_group("checkpoint"))
    throw FormatError("'" + file.path() + "' has no /checkpoint: it is not a resumable sweep");
  const h5::Group g = root.open_group("checkpoint");
  CheckpointIdentity id;
  id.seed = g.attribute<std::uint64_t>("seed");
  id.software_version = g.string_attribute("software_version");
  id.drivers_hash = g.attribute<std::uint64_t>("drivers_fnv1a64");
  id.blocks = g.attribute<std::uint64_t>("blocks");
  id.block_drivers = g.attribute<std::uint64_t>("block_drivers");
  id.config_text = root.string_attribute("config");
  h5::Dataset done = g.open_dataset("block_done"), counts = g.open_dataset("block_counts");
  const auto dims = counts.dims();
  if (done.dims() != std::vector<hsize_t>{id.blocks} || dims.size() != 2 || dims[0] != id.blocks)
    throw FormatError("'" + file.path() + "': /checkpoint datasets do not match its blocks");
  return Checkpoint(std::move(done), std::move(counts), std::move(id), dims[1]);
}

std::vector<std::uint8_t> Checkpoint::read_done() const {
  return done_.read<std::uint8_t>().data;
}

std::vector<std::int64_t> Checkpoint::read_counts(std::size_t begin, std::size_t end) const {
  if (begin >= end) return {};
  return counts_.read_slab<std::int64_t>({begin, 0}, {end - begin, fields_});
}

void Checkpoint::write_counts(std::size_t block, std::span<const std::int64_t> counts) {
  counts_.write_slab(counts, {block, 0}, {1, fields_});
}

void Checkpoint::write_no_counts() {
  counts_.write_nothing();
}

void Checkpoint::mark_done(std::span<const std::size_t> blocks) {
  const std::vector<std::uint8_t> ones(blocks.size(), 1);
  const std::vector<hsize_t> index(blocks.begin(), blocks.end());
  done_.write_elements(ones, index);  // one (collective) call, also with no blocks
}

}  // namespace drivepop::analysis
