#pragma once
// /checkpoint of a sweep's results file (docs/guide/results-format.md, "Checkpoints"): which blocks
// of the sweep plan are on disk, each block's integer summary partials, and what the sweep was
// (seed, software version, configuration, drivers, block size) so that a resume can refuse a
// different sweep, and a checksum per block (written with its counts) that a resume and
// `drivepop check` verify before trusting a finished block. A block is marked done only after a
// flush that follows the write of its cells, so a done flag on disk never points at cells that are
// not.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/engine/driver.hpp"

namespace drivepop::analysis {

// What a resumed sweep must agree on with the file.
struct CheckpointIdentity {
  std::uint64_t seed = 0;
  std::string software_version;
  std::string config_text;         // the full configuration (TOML), compared line by line
  std::uint64_t drivers_hash = 0;  // fnv1a64 of the drivers' parameter bits
  std::uint64_t blocks = 0;
  std::uint64_t block_drivers = 0;
  // The float-state normals' version (engine::kFloatStreamVersion) when the study runs float
  // state, 0 for double; a file written before it was recorded reads 1.
  std::int64_t float_stream = 0;
};

// 64-bit FNV-1a of bytes; of the drivers: every engine::driver_field in column order.
std::uint64_t fnv1a64(std::span<const unsigned char> bytes,
                      std::uint64_t h = 14695981039346656037ull);
std::uint64_t drivers_hash(const std::vector<engine::Driver>& drivers);

// A block's checksum: 64-bit FNV-1a streamed over the little-endian bytes of its elements, in
// the order they are added (the order of /checkpoint/block_fnv1a64's "covers" attribute).
class BlockHash {
 public:
  void add(std::span<const double> values);
  void add(std::span<const std::int64_t> values);
  void add(std::span<const std::uint8_t> values);
  void add_bytes(std::span<const unsigned char> bytes) { h_ = fnv1a64(bytes, h_); }
  std::uint64_t value() const noexcept { return h_; }

 private:
  std::uint64_t h_ = fnv1a64({});
};

// What verify_blocks found in a sweep's file.
struct BlockVerdict {
  enum class Status { intact, damaged, unverifiable };
  Status status = Status::intact;
  std::uint64_t blocks = 0;     // of the plan
  std::uint64_t done = 0;       // marked done (and, when intact, verified)
  std::uint64_t first_bad = 0;  // damaged: the first block that fails
  std::string reason;           // damaged or unverifiable: why, e.g. "block 3 (variant 0, drivers
                                // [96, 128)) does not match its checksum"
};

// Recomputes the checksum of every block marked done from the bytes on disk and compares it
// with /checkpoint/block_fnv1a64 (read only; the block geometry from /runs and /checkpoint).
// unverifiable: no /checkpoint, or one without block checksums (a file of an earlier drivepop).
BlockVerdict verify_blocks(const h5::File& file);

// "" when the sweeps agree, else what differs, e.g. "seed: the file has 5, this sweep 6" or
// "configuration line 4: the file has 'duration_s = 20.0', this sweep 'duration_s = 30.0'".
std::string identity_difference(const CheckpointIdentity& file, const CheckpointIdentity& now);

class Checkpoint {
 public:
  // Creates /checkpoint/{block_done (blocks, uint8, 0), block_counts (blocks x fields, int64,
  // -1), block_fnv1a64 (blocks, uint64, 0)} and its identity attributes. `covers`: the datasets
  // (paths from the root, e.g. "runs/sdlp", "checkpoint/block_counts") a block's checksum is
  // computed over, in order, recorded as block_fnv1a64's attribute "covers".
  static Checkpoint create(h5::File& file, const CheckpointIdentity& id, std::size_t fields,
                           const std::vector<std::string>& covers);
  // Opens the /checkpoint of a file; FormatError when it has none.
  static Checkpoint open(const h5::File& file);
  Checkpoint(Checkpoint&&) = default;
  Checkpoint& operator=(Checkpoint&&) = default;

  const CheckpointIdentity& identity() const noexcept { return id_; }
  std::size_t fields() const noexcept { return fields_; }
  std::vector<std::uint8_t> read_done() const;
  // Rows [begin, end) of block_counts, row-major.
  std::vector<std::int64_t> read_counts(std::size_t begin, std::size_t end) const;

  // Writes the counts row of one block (with its cells, before the flush).
  void write_counts(std::size_t block, std::span<const std::int64_t> counts);
  // Writes the checksum of one block (with its counts, before the flush).
  void write_checksum(std::size_t block, std::uint64_t checksum);
  // A collective write_counts and write_checksum with no row (parallel HDF5,
  // h5::set_collective_writes).
  void write_no_counts();
  // False for a file of an earlier drivepop, written without block checksums.
  bool has_checksums() const noexcept { return sums_.has_value(); }
  // Sets block_done = 1 for the blocks (after the flush that made their cells durable).
  void mark_done(std::span<const std::size_t> blocks);

  h5::Dataset& done_dataset() noexcept { return done_; }
  h5::Dataset& counts_dataset() noexcept { return counts_; }

 private:
  Checkpoint(h5::Dataset done, h5::Dataset counts, std::optional<h5::Dataset> sums,
             CheckpointIdentity id, std::size_t fields)
      : done_(std::move(done)),
        counts_(std::move(counts)),
        sums_(std::move(sums)),
        id_(std::move(id)),
        fields_(fields) {}
  h5::Dataset done_, counts_;
  std::optional<h5::Dataset> sums_;
  CheckpointIdentity id_;
  std::size_t fields_ = 0;
};

}  // namespace drivepop::analysis
