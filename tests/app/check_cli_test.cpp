// `drivepop check FILE` and the resume's integrity check from the command line: a complete
// sweep file and an interrupted one (every block finished, complete = 0) check intact with exit
// 0; one damaged cell makes `check` exit 1 naming the block and `sweep --resume` refuse it with
// exit 1, leaving the file byte for byte as it was; an output path that is a FIFO is refused
// with --force too, and stays a FIFO.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <string>

#include "drivepop/analysis/io/h5.hpp"
#include "run_binary.hpp"

namespace fs = std::filesystem;
namespace h5 = drivepop::analysis::h5;
using drivepop::test::Result;
using drivepop::test::run;

namespace {

// 3 variants x 10 drivers x 2 replicates, blocks of 4 drivers: 9 blocks, block b is variant
// b mod 3, drivers [(b div 3) 4, ...).
const char* kStudy =
    "seed = 4\n[simulation]\nwarmup_s = 2.0\nduration_s = 10.0\nreplicates = 2\n"
    "[population]\nn = 10\n[[sweep.axis]]\nparameter = \"vehicle.speed_ft_per_s\"\n"
    "values = [50.0, 80.0, 110.0]\n";

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class CheckCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_check_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "c.toml") << kStudy;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& n) const { return (dir_ / n).string(); }
  std::string sweep(const std::string& out, const std::string& extra = "") const {
    return "sweep -q " + path("c.toml") + " --block-drivers 4 --out " + path(out) + " " + extra;
  }
  // A complete sweep file, and the same with complete = 0 under the .part name: an
  // interrupted sweep whose every block is finished.
  void make_files() {
    const Result r = run(sweep("c.h5"));
    ASSERT_EQ(r.status, 0) << r.out;
    fs::copy_file(path("c.h5"), path("p.h5.part"));
    h5::File f = h5::File::open(path("p.h5.part"), h5::Access::read_write);
    f.root().set_attribute("complete", std::int64_t{0});
    f.close();
  }
  static void damage(const std::string& file, std::uint64_t variant, std::uint64_t driver) {
    h5::File f = h5::File::open(file, h5::Access::read_write);
    const double v = 1e6;  // a finite SDLP in ft: plausible to every reader but the checksum
    f.root()
        .open_dataset("runs/sdlp")
        .write_slab(std::span<const double>(&v, 1), {variant, driver, 1}, {1, 1, 1});
    f.close();
  }
  fs::path dir_;
};

}  // namespace

TEST_F(CheckCli, IntactFilesCheckZeroInOneLine) {
  make_files();
  Result r = run("check " + path("c.h5"));
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out, path("c.h5") + ": intact: every block (9) matches its checksum; complete\n");
  r = run("check " + path("p.h5.part"));
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("intact: 9 of 9 blocks finished"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("complete = 0"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
}

TEST_F(CheckCli, ADamagedCellIsNamedByCheckAndRefusedByTheResume) {
  make_files();
  damage(path("c.h5"), 2, 9);       // block 8: variant 2, drivers [8, 10)
  damage(path("p.h5.part"), 1, 5);  // block 4: variant 1, drivers [4, 8)
  Result r = run("check " + path("c.h5"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(r.out, "drivepop: error: check: '" + path("c.h5") +
                       "' is damaged: block 8 (variant 2, drivers [8, 10)) does not match its "
                       "checksum\n");
  r = run("check " + path("p.h5.part"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("block 4 (variant 1, drivers [4, 8))"), std::string::npos) << r.out;
  const std::string before = bytes_of(path("p.h5.part"));
  r = run(sweep("p.h5", "--resume"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_NE(r.out.find("cannot resume '" + path("p.h5.part") +
                       "': damaged: block 4 (variant 1, drivers [4, 8))"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("--force starts again"), std::string::npos) << r.out;
  EXPECT_EQ(bytes_of(path("p.h5.part")), before);
  EXPECT_FALSE(fs::exists(path("p.h5")));
  // --force starts again and the new file checks intact.
  r = run(sweep("p.h5", "--force"));
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(run("check " + path("p.h5")).status, 0);
}

TEST_F(CheckCli, AFifoIsNeverReplaced) {
  ASSERT_EQ(::mkfifo(path("f.h5").c_str(), 0600), 0);
  for (const std::string& cmd :
       {"simulate --force --out " + path("f.h5"), sweep("f.h5", "--force")}) {
    const Result r = run(cmd);
    EXPECT_EQ(r.status, 2) << cmd << ": " << r.out;
    EXPECT_NE(r.out.find("'" + path("f.h5") + "' is a FIFO, not a regular file"), std::string::npos)
        << r.out;
    EXPECT_TRUE(fs::is_fifo(path("f.h5")));
  }
  // A FIFO under the .part name is not opened (an open would wait for a writer).
  ASSERT_EQ(::mkfifo(path("g.h5.part").c_str(), 0600), 0);
  const Result r = run(sweep("g.h5", "--resume"));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("g.h5.part' is a FIFO"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::is_fifo(path("g.h5.part")));
}

TEST_F(CheckCli, AResumeOfAnotherSweepLeavesThePartAsItWas) {
  make_files();
  const std::string before = bytes_of(path("p.h5.part"));
  const Result r = run(sweep("p.h5", "--resume --seed 5"));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("it is another sweep (seed: the file has 4, this sweep 5)"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(bytes_of(path("p.h5.part")), before);
}
