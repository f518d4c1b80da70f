// The sweep writer's crash consistency (docs/guide/distributed.md, "Crash consistency"): once a
// sweep's .part exists, a session writes nothing to it but the raw data of the datasets it
// fills (cells, adaptation, checkpoint) and HDF5's superblock, whose only change is the
// "open for writing" flag; a kill while the file is created or finished leaves nothing a resume
// could mistake for progress, and the resume still ends with the uninterrupted run's bits.
#include "drivepop/analysis/sweep/writer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <span>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include "drivepop/analysis/config/config.hpp"
#include "drivepop/analysis/io/checkpoint.hpp"
#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"
#include "drivepop/engine/measure_catalogue.hpp"

namespace fs = std::filesystem;
using namespace drivepop;
namespace h5 = drivepop::analysis::h5;

namespace {

fs::path temp_dir() {
  const fs::path dir =
      fs::temp_directory_path() / ("drivepop_writer_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// 3 speeds x 30 drivers, 2 replicates of 6 s, crossover adaptation (so /adaptation is
// written block by block too).
analysis::Config study() {
  analysis::Config c;
  c.seed = 9;
  c.simulation.warmup_s = 1.0;
  c.simulation.duration_s = 6.0;
  c.replicates = 2;
  c.population.n = 30;
  c.population.adaptation = "crossover";
  c.sweep_axes = {{analysis::resolve_param("vehicle.speed_ft_per_s"), {50.0, 90.0, 130.0}}};
  return c;
}

using Extent = std::pair<std::uint64_t, std::uint64_t>;  // [begin, end) in bytes

// The raw-data byte ranges of the datasets a sweep writes while it runs.
std::vector<Extent> written_extents(const std::string& path) {
  const h5::File f = h5::File::open(path);
  const h5::Group root = f.root();
  std::vector<std::string> names = {"checkpoint/block_done", "checkpoint/block_counts",
                                    "checkpoint/block_fnv1a64", "adaptation/gain_factor",
                                    "adaptation/adapted"};
  for (const auto& n : root.open_group("runs").children())
    if (root.open_dataset("runs/" + n).dims().size() == 3) names.push_back("runs/" + n);
  std::vector<Extent> out;
  for (const auto& n : names) {
    const auto [offset, size] = root.open_dataset(n).raw_extent();
    EXPECT_GT(size, 0u) << n << " is not allocated at creation";
    out.emplace_back(offset, offset + size);
  }
  return out;
}

bool inside(const Extent& w, const std::vector<Extent>& raw) {
  return std::any_of(raw.begin(), raw.end(),
                     [&](const Extent& r) { return w.first >= r.first && w.second <= r.second; });
}

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The file's bytes outside the raw extents (its HDF5 metadata and the raw data of datasets
// written at creation only).
std::string metadata_of(const std::string& path, const std::vector<Extent>& raw) {
  std::string b = bytes_of(path);
  for (const auto& [begin, end] : raw)
    std::fill(b.begin() + static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(begin, b.size())),
              b.begin() + static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(end, b.size())),
              '\0');
  return b;
}

// The test seam h5::set_file_access_hook: every "*.part" opened read-write is opened through
// HDF5's log driver, which writes the address range of every write to "<g_log_prefix><n>.log".
std::string g_log_prefix;
int g_logs_opened = 0;

h5::PropListHandle write_log_fapl(const std::string& path, h5::Access access) {
  if (access != h5::Access::read_write || !path.ends_with(".part")) return {};
  h5::PropListHandle fapl(h5::call("H5Pcreate", path, H5Pcreate, H5P_FILE_ACCESS));
  const std::string log = g_log_prefix + std::to_string(g_logs_opened++) + ".log";
  h5::call("H5Pset_fapl_log", path, H5Pset_fapl_log, fapl.get(), log.c_str(),
           static_cast<unsigned long long>(H5FD_LOG_LOC_WRITE), std::size_t{0});
  return fapl;
}

// The write ranges in HDF5 log-driver files ("<begin>-<end> (<n> bytes) (<type>) Written").
std::vector<Extent> logged_writes(const fs::path& dir, const std::string& prefix, int* logs) {
  std::vector<Extent> out;
  *logs = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || e.path().extension() != ".log") continue;
    ++*logs;
    std::ifstream in(e.path());
    for (std::string line; std::getline(in, line);) {
      if (line.find("Written") == std::string::npos) continue;
      std::istringstream is(line);
      std::uint64_t begin = 0, last = 0;
      char dash = 0;
      is >> begin >> dash >> last;
      EXPECT_EQ(dash, '-') << line;
      out.emplace_back(begin, last + 1);
    }
  }
  return out;
}

void expect_same_results(const std::string& a, const std::string& b) {
  const analysis::ResultsReader ra(a), rb(b);
  ASSERT_TRUE(ra.info().complete);
  const analysis::RunsData x = ra.runs(), y = rb.runs();
  ASSERT_EQ(x.measures.size(), y.measures.size());
  for (std::size_t i = 0; i < x.measures.size(); ++i) {
    ASSERT_TRUE(engine::bitwise_equal(x.measures[i], y.measures[i])) << "cell " << i;
    ASSERT_EQ(std::memcmp(&x.linear[i], &y.linear[i], sizeof x.linear[i]), 0) << "cell " << i;
  }
  EXPECT_EQ(ra.summary().sdlp_p95.value, rb.summary().sdlp_p95.value);
  EXPECT_EQ(ra.summary().stable_fraction.ci_low, rb.summary().stable_fraction.ci_low);
}

class SweepWriterCrash : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cfg_ = new analysis::Config(study());
    drivers_ = new std::vector<engine::Driver>(analysis::study::make_drivers(*cfg_));
    ref_ = new std::string((temp_dir() / "ref.h5").string());
    fs::remove(*ref_);
    analysis::SweepOptions o;
    o.block_drivers = 4;
    ASSERT_TRUE(analysis::run_sweep(*cfg_, *drivers_, *ref_, o).complete);
  }
  static void TearDownTestSuite() {
    fs::remove_all(temp_dir());
    delete cfg_;
    delete drivers_;
    delete ref_;
  }
  // A session of the sweep at `out` that stops after `blocks` checkpoint polls (0: runs on).
  static analysis::SweepReport session(const std::string& out, bool resume, int blocks) {
    analysis::SweepOptions o;
    o.block_drivers = 4;
    o.resume = resume;
    auto polls = std::make_shared<std::atomic<int>>(0);
    if (blocks > 0) o.cancelled = [polls, blocks] { return ++*polls > blocks; };
    return analysis::run_sweep(*cfg_, *drivers_, out, o);
  }
  static analysis::Config* cfg_;
  static std::vector<engine::Driver>* drivers_;
  static std::string* ref_;
};
analysis::Config* SweepWriterCrash::cfg_ = nullptr;
std::vector<engine::Driver>* SweepWriterCrash::drivers_ = nullptr;
std::string* SweepWriterCrash::ref_ = nullptr;

}  // namespace

TEST_F(SweepWriterCrash, ASessionWritesOnlyRawDataAndTheSuperblockFlag) {
  const fs::path dir = temp_dir();
  const std::string out = (dir / "raw.h5").string(), part = analysis::part_path(out);
  const std::string prefix = "raw_session_";
  g_log_prefix = (dir / prefix).string();
  h5::set_file_access_hook(write_log_fapl);
  ASSERT_FALSE(session(out, false, 5).complete);
  const std::vector<Extent> raw = written_extents(part);
  const std::string after_first = metadata_of(part, raw);
  ASSERT_FALSE(session(out, true, 7).complete);
  const std::string after_second = metadata_of(part, raw);
  ASSERT_TRUE(session(out, true, 0).complete);  // the finish reads the .part, writes a copy
  h5::set_file_access_hook(nullptr);
  expect_same_results(out, *ref_);
  // The metadata of the .part after more blocks are the bytes they were (the superblock's
  // open-for-writing flag is cleared again by a clean close).
  EXPECT_TRUE(after_first == after_second) << "HDF5 metadata of the .part changed in a session";
  int logs = 0;
  const std::vector<Extent> writes = logged_writes(dir, prefix, &logs);
  // The read-write opens of the .part: the first session's, the second session's resume check
  // and run, the third's (the finish opens the .part read-only).
  EXPECT_GE(logs, 4);
  std::size_t superblock = 0, in_raw = 0;
  for (const Extent& w : writes) {
    if (w == Extent{0, 96}) {
      ++superblock;
    } else {
      EXPECT_TRUE(inside(w, raw)) << "a write of bytes [" << w.first << ", " << w.second
                                  << ") outside the raw data of the datasets a sweep fills";
      ++in_raw;
    }
  }
  EXPECT_GT(in_raw, 50u);  // the blocks' cells were written (through these logs)
  EXPECT_EQ(superblock, 2u * static_cast<std::size_t>(logs));  // open and close, each open
}

TEST_F(SweepWriterCrash, FixedStorageIsContiguousUnfilteredAndAllocatedAtCreation) {
  const std::string out = (temp_dir() / "fixed.h5").string();
  ASSERT_FALSE(session(out, false, 1).complete);
  const h5::File f = h5::File::open(analysis::part_path(out));
  const h5::Dataset sdlp = f.root().open_dataset("runs/sdlp");
  EXPECT_FALSE(sdlp.is_chunked());
  EXPECT_FALSE(sdlp.has_filter(H5Z_FILTER_DEFLATE));
  EXPECT_EQ(sdlp.raw_extent().second, 3u * 30u * 2u * sizeof(double));
  const auto counts = f.root().open_dataset("checkpoint/block_counts").raw_extent();
  EXPECT_EQ(counts.second, 3u * 8u * analysis::VariantCounts::kFields * sizeof(std::int64_t));
  // Unwritten cells hold the fill values from creation on.
  const auto samples = f.root().read<std::int64_t>("runs/samples");
  EXPECT_EQ(samples.data.back(), -1);
}

TEST_F(SweepWriterCrash, AKillWhileCreatingLeavesNoPartAndTheResumeStartsAfresh) {
  const std::string out = (temp_dir() / "creating.h5").string();
  // What a kill while creating leaves: a .part.new cut short, no .part.
  std::ofstream(analysis::creating_path(out)) << bytes_of(*ref_).substr(0, 700);
  EXPECT_EQ(analysis::check_output(out, analysis::StartMode::resume, false),
            analysis::StartMode::fresh);
  EXPECT_TRUE(fs::exists(analysis::creating_path(out)));  // a check changes nothing
  ASSERT_TRUE(session(out, true, 0).complete);
  EXPECT_FALSE(fs::exists(analysis::creating_path(out)));
  expect_same_results(out, *ref_);
  // Without a .part.new there is nothing to resume.
  EXPECT_THROW((void)analysis::check_output((temp_dir() / "none.h5").string(),
                                            analysis::StartMode::resume, false),
               analysis::SweepFileError);
}

TEST_F(SweepWriterCrash, ALeftoverFinishingCopyIsDiscardedAndTheResumeFinishes) {
  const std::string out = (temp_dir() / "finishing.h5").string();
  const std::string part = analysis::part_path(out), copy = analysis::finishing_path(out);
  ASSERT_FALSE(session(out, false, 3).complete);
  const std::string before = bytes_of(part);
  // What a kill inside a finish leaves beside the .part: its copy, cut short, never renamed.
  std::ofstream(copy) << before.substr(0, before.size() / 2);
  ASSERT_TRUE(session(out, true, 0).complete);
  EXPECT_FALSE(fs::exists(copy));
  EXPECT_FALSE(fs::exists(part));
  expect_same_results(out, *ref_);
}

namespace {

// A .part of the study with some blocks done: a session stopped after three polls.
std::string partial_part(const std::string& name) {
  const std::string out = (temp_dir() / name).string();
  analysis::SweepOptions o;
  o.block_drivers = 4;
  auto polls = std::make_shared<std::atomic<int>>(0);
  o.cancelled = [polls] { return ++*polls > 3; };
  EXPECT_FALSE(
      analysis::run_sweep(study(), analysis::study::make_drivers(study()), out, o).complete);
  return out;
}

// The last block marked done in the file's /checkpoint/block_done.
std::size_t last_done_block(const std::string& path) {
  const h5::File f = h5::File::open(path);
  const auto done = f.root().open_dataset("checkpoint/block_done").read<std::uint8_t>().data;
  std::size_t last = done.size();
  for (std::size_t b = 0; b < done.size(); ++b)
    if (done[b] == 1) last = b;
  EXPECT_LT(last, done.size()) << "no block done";
  return last;
}

// Variant and first driver of block b of the study (3 variants, blocks of 4 drivers).
std::pair<hsize_t, hsize_t> block_origin(std::size_t b) {
  return {b % 3, (b / 3) * 4};
}

void overwrite_sdlp(const std::string& path, std::size_t block, double value) {
  h5::File f = h5::File::open(path, h5::Access::read_write);
  h5::Dataset ds = f.root().open_dataset("runs/sdlp");
  const auto [v, d] = block_origin(block);
  ds.write_slab(std::span<const double>(&value, 1), {v, d + 1, 1}, {1, 1, 1});
  f.close();
}

std::string block_name(std::size_t b) {
  const auto [v, d] = block_origin(b);
  return "block " + std::to_string(b) + " (variant " + std::to_string(v) + ", drivers [" +
         std::to_string(d) + ", " + std::to_string(std::min<hsize_t>(30, d + 4)) + "))";
}

void expect_damaged_at(const std::string& part, std::size_t block) {
  {
    const analysis::BlockVerdict v = analysis::verify_blocks(h5::File::open(part));
    EXPECT_EQ(v.status, analysis::BlockVerdict::Status::damaged) << v.reason;
    EXPECT_EQ(v.first_bad, block) << v.reason;
    EXPECT_NE(v.reason.find(block_name(block)), std::string::npos) << v.reason;
  }
  const std::string out = part.substr(0, part.size() - 5), before = bytes_of(part);
  try {
    analysis::verify_resumable(out);
    ADD_FAILURE() << "a damaged block was not refused";
  } catch (const analysis::DamagedPartError& e) {
    EXPECT_NE(std::string(e.what()).find(block_name(block)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  // The sweep itself refuses before any work and leaves the file as it was.
  analysis::SweepOptions o;
  o.block_drivers = 4;
  o.resume = true;
  EXPECT_THROW((void)analysis::run_sweep(study(), analysis::study::make_drivers(study()), out, o),
               analysis::DamagedPartError);
  EXPECT_EQ(bytes_of(part), before);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

TEST_F(SweepWriterCrash, EveryFinishedBlockOfAPartAndOfACompleteFileMatchesItsChecksum) {
  const std::string part = analysis::part_path(partial_part("intact.h5"));
  const analysis::BlockVerdict v = analysis::verify_blocks(h5::File::open(part));
  EXPECT_EQ(v.status, analysis::BlockVerdict::Status::intact) << v.reason;
  EXPECT_GT(v.done, 0u);
  EXPECT_LT(v.done, v.blocks);
  EXPECT_EQ(v.blocks, 3u * 8u);  // 3 variants x ceil(30 / 4) blocks
  EXPECT_NO_THROW(analysis::verify_resumable(part.substr(0, part.size() - 5)));
  const analysis::BlockVerdict c = analysis::verify_blocks(h5::File::open(*ref_));
  EXPECT_EQ(c.status, analysis::BlockVerdict::Status::intact) << c.reason;
  EXPECT_EQ(c.done, c.blocks);
}

TEST_F(SweepWriterCrash, TheChecksumIsFnv1aOverTheCoveredDatasetsAsStored) {
  // Recomputed here from the definition (docs: "covers" order, little-endian bytes, the
  // block's rows), not through verify_blocks.
  const h5::File f = h5::File::open(*ref_);
  const h5::Group root = f.root();
  const h5::Dataset sums = root.open_dataset("checkpoint/block_fnv1a64");
  std::string covers = sums.string_attribute("covers");
  EXPECT_EQ(covers.rfind("runs/", 0), 0u) << covers;
  EXPECT_NE(covers.find("adaptation/gain_factor,adaptation/adapted,checkpoint/block_counts"),
            std::string::npos)
      << covers;
  const std::size_t b = 7;  // variant 1, drivers [8, 12)
  std::uint64_t h = 14695981039346656037ull;
  auto feed = [&h](const unsigned char* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  std::stringstream names(covers);
  for (std::string n; std::getline(names, n, ',');) {
    const h5::Dataset ds = root.open_dataset(n);
    if (n == "checkpoint/block_counts") {
      const auto row = ds.read_slab<std::int64_t>({b, 0}, {1, 7});
      feed(reinterpret_cast<const unsigned char*>(row.data()), row.size() * 8);
    } else if (n == "adaptation/adapted") {
      const auto x = ds.read_slab<std::uint8_t>({1, 8}, {1, 4});
      feed(x.data(), x.size());
    } else if (n == "runs/diverged") {
      const auto x = ds.read_slab<std::uint8_t>({1, 8, 0}, {1, 4, 2});
      feed(x.data(), x.size());
    } else if (n == "runs/samples") {
      const auto x = ds.read_slab<std::int64_t>({1, 8, 0}, {1, 4, 2});
      feed(reinterpret_cast<const unsigned char*>(x.data()), x.size() * 8);
    } else if (n == "adaptation/gain_factor") {
      const auto x = ds.read_slab<double>({1, 8}, {1, 4});
      feed(reinterpret_cast<const unsigned char*>(x.data()), x.size() * 8);
    } else {
      const auto x = ds.read_slab<double>({1, 8, 0}, {1, 4, 2});
      feed(reinterpret_cast<const unsigned char*>(x.data()), x.size() * 8);
    }
  }
  EXPECT_EQ(sums.read<std::uint64_t>().data.at(b), h);  // little-endian host assumed here
}

TEST_F(SweepWriterCrash, AFiniteValueInAFinishedCellIsDetectedAndTheResumeRefused) {
  const std::string part = analysis::part_path(partial_part("finite.h5"));
  const std::size_t b = last_done_block(part);
  overwrite_sdlp(part, b, 1e6);
  expect_damaged_at(part, b);
}

TEST_F(SweepWriterCrash, ANaNInAFinishedCellIsDetected) {
  const std::string part = analysis::part_path(partial_part("nan.h5"));
  const std::size_t b = last_done_block(part);
  overwrite_sdlp(part, b, std::numeric_limits<double>::quiet_NaN());
  expect_damaged_at(part, b);
}

TEST_F(SweepWriterCrash, RandomBytesInAFinishedCellAreDetected) {
  const std::string part = analysis::part_path(partial_part("bytes.h5"));
  const std::size_t b = last_done_block(part);
  std::uint64_t offset = 0;
  {
    const h5::File f = h5::File::open(part);
    offset = f.root().open_dataset("runs/lin_max_real").raw_extent().first;
  }
  const auto [v, d] = block_origin(b);
  const std::uint64_t cell = (v * 30 + d) * 2;  // (variant, driver d, replicate 0)
  std::fstream io(part, std::ios::in | std::ios::out | std::ios::binary);
  io.seekp(static_cast<std::streamoff>(offset + cell * 8 + 3));
  io.write("\x5a\xa5\x3c", 3);
  io.close();
  expect_damaged_at(part, b);
}

TEST_F(SweepWriterCrash, ADamagedCountsRowIsDetected) {
  const std::string part = analysis::part_path(partial_part("counts.h5"));
  const std::size_t b = last_done_block(part);
  {
    h5::File f = h5::File::open(part, h5::Access::read_write);
    h5::Dataset ds = f.root().open_dataset("checkpoint/block_counts");
    const std::int64_t stable = 0;
    ds.write_slab(std::span<const std::int64_t>(&stable, 1), {b, 2}, {1, 1});
    f.close();
  }
  expect_damaged_at(part, b);
}

TEST_F(SweepWriterCrash, AFileWithoutChecksumsCannotBeVerifiedNorResumed) {
  const std::string out = partial_part("older.h5"), part = analysis::part_path(out);
  {
    h5::File f = h5::File::open(part, h5::Access::read_write);
    ASSERT_GE(H5Ldelete(f.id(), "checkpoint/block_fnv1a64", H5P_DEFAULT), 0);
    f.close();
  }
  const analysis::BlockVerdict v = analysis::verify_blocks(h5::File::open(part));
  EXPECT_EQ(v.status, analysis::BlockVerdict::Status::unverifiable);
  EXPECT_NE(v.reason.find("no block checksums"), std::string::npos) << v.reason;
  try {
    analysis::verify_resumable(out);
    ADD_FAILURE() << "a file without checksums was resumed";
  } catch (const analysis::DamagedPartError& e) {
    ADD_FAILURE() << "not damaged: " << e.what();
  } catch (const analysis::SweepFileError& e) {
    EXPECT_NE(std::string(e.what()).find("earlier drivepop"), std::string::npos) << e.what();
  }
}

TEST_F(SweepWriterCrash, ADoneFlagOtherThanZeroOrOneIsDamage) {
  const std::string part = analysis::part_path(partial_part("flag.h5"));
  std::size_t b = 0;  // the first block not done: a flag set on cells never written
  {
    h5::File f = h5::File::open(part, h5::Access::read_write);
    h5::Dataset done = f.root().open_dataset("checkpoint/block_done");
    const auto flags = done.read<std::uint8_t>().data;
    while (b < flags.size() && flags[b] == 1) ++b;
    ASSERT_LT(b, flags.size());
    const std::uint8_t seven = 7;
    done.write_slab(std::span<const std::uint8_t>(&seven, 1), {b}, {1});
    f.close();
  }
  const analysis::BlockVerdict v = analysis::verify_blocks(h5::File::open(part));
  EXPECT_EQ(v.status, analysis::BlockVerdict::Status::damaged);
  EXPECT_NE(v.reason.find(block_name(b) + " has a done flag of 7"), std::string::npos) << v.reason;
}

TEST_F(SweepWriterCrash, AFlagSetOnAnUnwrittenBlockIsDamage) {
  // A done flag that points at cells never written: their fill values do not match the
  // checksum (0 where nothing was written), so the flag is not trusted.
  const std::string part = analysis::part_path(partial_part("unwritten.h5"));
  std::size_t b = 0;
  {
    h5::File f = h5::File::open(part, h5::Access::read_write);
    h5::Dataset done = f.root().open_dataset("checkpoint/block_done");
    const auto flags = done.read<std::uint8_t>().data;
    b = flags.size() - 1;
    ASSERT_EQ(flags[b], 0);
    const std::uint8_t one = 1;
    done.write_slab(std::span<const std::uint8_t>(&one, 1), {b}, {1});
    f.close();
  }
  expect_damaged_at(part, b);
}
