#include "drivepop/analysis/io/checkpoint.hpp"

#include <algorithm>
#include <bit>
#include <sstream>
#include <stdexcept>
#include <type_traits>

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

namespace {

template <class T>
void add_le(std::uint64_t& h, std::span<const T> values) {
  for (T v : values) {
    std::uint64_t bits;
    if constexpr (std::is_same_v<T, double>)
      bits = std::bit_cast<std::uint64_t>(v);
    else
      bits = static_cast<std::uint64_t>(v);
    unsigned char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = static_cast<unsigned char>(bits >> (8 * i));
    h = fnv1a64(b, h);
  }
}

constexpr const char* kChecksums = "block_fnv1a64";
constexpr const char* kCounts = "checkpoint/block_counts";

std::vector<std::string> split_covers(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string name; std::getline(is, name, ',');)
    if (!name.empty()) out.push_back(name);
  return out;
}

}  // namespace

void BlockHash::add(std::span<const double> values) {
  add_le(h_, values);
}
void BlockHash::add(std::span<const std::int64_t> values) {
  add_le(h_, values);
}
void BlockHash::add(std::span<const std::uint8_t> values) {
  add_le(h_, values);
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
  if (n.float_stream != 0 && f.float_stream != n.float_stream)
    return "float-state normals: the file's runs drew version " + std::to_string(f.float_stream) +
           ", this drivepop draws version " + std::to_string(n.float_stream) +
           " (its runs would not match the file's)";
  if (f.drivers_hash != n.drivers_hash)
    return "drivers: the file's population differs (hash " + hex(f.drivers_hash) + " vs " +
           hex(n.drivers_hash) + ")";
  if (f.blocks != n.blocks || f.block_drivers != n.block_drivers)
    return "work blocks: the file has " + std::to_string(f.blocks) + " blocks of " +
           std::to_string(f.block_drivers) + " drivers, this sweep " + std::to_string(n.blocks) +
           " of " + std::to_string(n.block_drivers);
  return "";
}

Checkpoint Checkpoint::create(h5::File& file, const CheckpointIdentity& id, std::size_t fields,
                              const std::vector<std::string>& covers) {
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
  g.set_attribute("float_stream", id.float_stream);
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
  h5::Dataset sums =
      g.create_fixed_dataset<std::uint64_t>(kChecksums, {blocks}, {}, std::uint64_t{0});
  std::string list;
  for (const auto& c : covers) list += (list.empty() ? "" : ",") + c;
  sums.set_attribute("covers", list);
  sums.set_attribute(
      "description",
      "per block: 64-bit FNV-1a of the little-endian bytes of the block's elements of each "
      "dataset in 'covers', in that order (/runs and /adaptation: variant v, drivers [d0, d1), "
      "all replicates, row-major; block_counts: row b); valid where block_done = 1");
  return Checkpoint(std::move(done), std::move(counts), std::move(sums), id, fields);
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
  id.float_stream = g.has_attribute("float_stream") ? g.attribute<std::int64_t>("float_stream") : 1;
  id.config_text = root.string_attribute("config");
  h5::Dataset done = g.open_dataset("block_done"), counts = g.open_dataset("block_counts");
  const auto dims = counts.dims();
  if (done.dims() != std::vector<hsize_t>{id.blocks} || dims.size() != 2 || dims[0] != id.blocks)
    throw FormatError("'" + file.path() + "': /checkpoint datasets do not match its blocks");
  std::optional<h5::Dataset> sums;
  if (g.exists(kChecksums)) {
    sums = g.open_dataset(kChecksums);
    if (sums->dims() != std::vector<hsize_t>{id.blocks})
      throw FormatError("'" + file.path() + "': /checkpoint datasets do not match its blocks");
  }
  return Checkpoint(std::move(done), std::move(counts), std::move(sums), std::move(id), dims[1]);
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

void Checkpoint::write_checksum(std::size_t block, std::uint64_t checksum) {
  if (!sums_) throw std::logic_error("Checkpoint::write_checksum: the file has no checksums");
  sums_->write_slab(std::span<const std::uint64_t>(&checksum, 1), {block}, {1});
}

void Checkpoint::write_no_counts() {
  counts_.write_nothing();
  if (sums_) sums_->write_nothing();
}

namespace {

struct BlockGeometry {
  std::uint64_t variants = 0, drivers = 0, block_drivers = 0;
  std::string where(std::uint64_t b) const {
    const std::uint64_t d0 = (b / variants) * block_drivers;
    return "block " + std::to_string(b) + " (variant " + std::to_string(b % variants) +
           ", drivers [" + std::to_string(d0) + ", " +
           std::to_string(std::min(drivers, d0 + block_drivers)) + "))";
  }
};

BlockVerdict verdict(BlockVerdict::Status status, std::string reason, std::uint64_t blocks) {
  BlockVerdict v;
  v.status = status;
  v.reason = std::move(reason);
  v.blocks = blocks;
  return v;
}

// The checksum of block b recomputed from the file: each covered dataset's elements of the block.
std::uint64_t block_checksum(const std::vector<std::string>& covers,
                             const std::vector<h5::Dataset>& sets, const BlockGeometry& g,
                             std::uint64_t b) {
  BlockHash h;
  const std::uint64_t v = b % g.variants, d0 = (b / g.variants) * g.block_drivers;
  const std::uint64_t nd = std::min(g.drivers, d0 + g.block_drivers) - d0;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const h5::Dataset& ds = sets[i];
    const auto dims = ds.dims();
    std::vector<hsize_t> off, cnt;
    if (covers[i] == kCounts)
      off = {b, 0}, cnt = {1, dims.at(1)};
    else {
      off = {v, d0}, cnt = {1, nd};
      for (std::size_t k = 2; k < dims.size(); ++k) off.push_back(0), cnt.push_back(dims[k]);
    }
    h.add_bytes(ds.read_slab_le_bytes(off, cnt));
  }
  return h.value();
}

// The plan's geometry from the first covered dataset over (variant, driver, ...) and the
// block size; nullopt when it does not give the checkpoint's number of blocks.
std::optional<BlockGeometry> geometry_of(const std::vector<std::string>& covers,
                                         const std::vector<h5::Dataset>& sets,
                                         const CheckpointIdentity& id) {
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const auto dims = sets[i].dims();
    if (covers[i] == kCounts || dims.size() < 2) continue;
    const BlockGeometry g{dims[0], dims[1], id.block_drivers};
    if (g.block_drivers == 0 ||
        g.variants * ((g.drivers + g.block_drivers - 1) / g.block_drivers) != id.blocks)
      return std::nullopt;
    return g;
  }
  return std::nullopt;
}

}  // namespace

BlockVerdict verify_blocks(const h5::File& file) {
  using S = BlockVerdict::Status;
  const h5::Group root = file.root();
  if (!root.is_group("checkpoint"))
    return verdict(S::unverifiable, "it has no /checkpoint: it is not a sweep's results file", 0);
  const Checkpoint cp = Checkpoint::open(file);
  const std::uint64_t blocks = cp.identity().blocks;
  if (!cp.has_checksums())
    return verdict(S::unverifiable,
                   "it has no block checksums (/checkpoint/block_fnv1a64): it was written by an "
                   "earlier drivepop",
                   blocks);
  const std::vector<std::string> covers = split_covers(
      root.open_group("checkpoint").open_dataset(kChecksums).string_attribute("covers"));
  std::vector<h5::Dataset> sets;
  for (const auto& c : covers) {
    if (!root.exists(c))
      return verdict(S::damaged, "/" + c + ", which the block checksums cover, is missing", blocks);
    sets.push_back(root.open_dataset(c));
  }
  const std::optional<BlockGeometry> g = geometry_of(covers, sets, cp.identity());
  if (!g)
    return verdict(S::damaged,
                   "its /checkpoint (" + std::to_string(blocks) + " blocks of " +
                       std::to_string(cp.identity().block_drivers) +
                       " drivers) does not match /runs",
                   blocks);
  const std::vector<std::uint8_t> done = cp.read_done();
  const std::vector<std::uint64_t> sums =
      root.open_group("checkpoint").open_dataset(kChecksums).read<std::uint64_t>().data;
  BlockVerdict out = verdict(S::intact, "", blocks);
  for (std::uint64_t b = 0; b < blocks; ++b) {
    if (done[b] > 1) {
      out = verdict(S::damaged, g->where(b) + " has a done flag of " + std::to_string(done[b]),
                    blocks);
      out.first_bad = b;
      return out;
    }
    if (done[b] == 0) continue;
    h5::cancel_point("verifying the checksums of the finished blocks");
    if (block_checksum(covers, sets, *g, b) != sums[b]) {
      out = verdict(S::damaged, g->where(b) + " does not match its checksum", blocks);
      out.first_bad = b;
      return out;
    }
    h5::io_hook_point();
    ++out.done;
  }
  return out;
}

void Checkpoint::mark_done(std::span<const std::size_t> blocks) {
  const std::vector<std::uint8_t> ones(blocks.size(), 1);
  const std::vector<hsize_t> index(blocks.begin(), blocks.end());
  done_.write_elements(ones, index);  // one (collective) call, also with no blocks
}

}  // namespace drivepop::analysis
