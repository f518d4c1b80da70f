// The block checksum of a sweep's file (analysis/io/checkpoint.hpp): 64-bit FNV-1a over
// little-endian element bytes (published test vectors), the bytes read back from a dataset
// in its own type, and verify_blocks on files that are not sweeps' or whose done flags are
// damaged.
#include "drivepop/analysis/io/checkpoint.hpp"

#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"

namespace fs = std::filesystem;
using namespace drivepop::analysis;

namespace {

fs::path temp_file(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_checkpoint_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

// FNV-1a 64 of the bytes, written out here from the published definition.
std::uint64_t reference_fnv(const std::vector<unsigned char>& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char b : bytes) h = (h ^ b) * 0x100000001b3ull;
  return h;
}

}  // namespace

TEST(BlockHash, IsFnv1a64OfTheElementsLittleEndianBytes) {
  BlockHash a;
  const std::vector<std::uint8_t> letter = {'a'};
  a.add(std::span<const std::uint8_t>(letter));
  EXPECT_EQ(a.value(), 0xaf63dc4c8601ec8cull);            // FNV-1a 64 of "a" (Fowler, Noll, Vo)
  EXPECT_EQ(BlockHash().value(), 0xcbf29ce484222325ull);  // of nothing: the offset basis
  BlockHash d;
  const std::vector<double> one = {1.0};  // 0x3ff0000000000000
  d.add(std::span<const double>(one));
  EXPECT_EQ(d.value(), reference_fnv({0, 0, 0, 0, 0, 0, 0xf0, 0x3f}));
  BlockHash i;
  const std::vector<std::int64_t> minus = {-2};
  i.add(std::span<const std::int64_t>(minus));
  EXPECT_EQ(i.value(), reference_fnv({0xfe, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff}));
}

TEST(BlockHash, SlabBytesAreTheValuesLittleEndian) {
  const std::string p = temp_file("bytes.h5").string();
  {
    h5::File f = h5::File::create(p);
    const std::vector<double> x = {1.0, -2.5, 3.0, 4.0};
    (void)f.root().write("x", std::span<const double>(x), {2, 2});
    f.close();
  }
  const h5::File f = h5::File::open(p);
  const auto bytes = f.root().open_dataset("x").read_slab_le_bytes({1, 0}, {1, 2});
  BlockHash h;
  const std::vector<double> row = {3.0, 4.0};
  h.add(std::span<const double>(row));
  EXPECT_EQ(reference_fnv(bytes), h.value());
  ASSERT_EQ(bytes.size(), 16u);
  EXPECT_EQ(bytes[7], 0x40);  // 3.0 = 0x4008000000000000, most significant byte last
  EXPECT_EQ(bytes[6], 0x08);
}

TEST(VerifyBlocks, AFileWithoutCheckpointCannotBeVerified) {
  const std::string p = temp_file("plain.h5").string();
  {
    h5::File f = h5::File::create(p);
    f.root().set_attribute("complete", std::int64_t{1});
    f.close();
  }
  const BlockVerdict v = verify_blocks(h5::File::open(p));
  EXPECT_EQ(v.status, BlockVerdict::Status::unverifiable);
  EXPECT_NE(v.reason.find("no /checkpoint"), std::string::npos) << v.reason;
}
