// The HDF5 readers (analysis/src/io/results.cpp) against damaged files: a missing or other
// format_version, a dataset of the wrong shape or a missing column is refused with a
// FormatError naming the file and the culprit; a dataset the format does not know is ignored.
// Files are damaged with the HDF5 C API directly, not through drivepop's writer.
#include <hdf5.h>

#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "drivepop/analysis/io/results.hpp"
#include "drivepop/population/tables.hpp"

namespace fs = std::filesystem;
using namespace drivepop::analysis;

namespace {

class ReaderRefusals : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("drivepop_reader_" + std::to_string(::getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "d.h5").string();
    drivers_ = drivepop::population::carson1975_phase2_drivers();
    write_drivers_file(path_, drivers_, 5, "seed = 5\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Opens the file read-write with the C API; the caller closes.
  hid_t open_rw() const { return H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT); }

  void set_version(std::int64_t v) const {
    const hid_t f = open_rw();
    const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    ASSERT_GE(a, 0);
    ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT64, &v), 0);
    H5Aclose(a);
    H5Fclose(f);
  }

  void write_dataset(const char* name, std::vector<hsize_t> dims) const {
    const hid_t f = open_rw();
    hsize_t n = 1;
    for (auto d : dims) n *= d;
    const std::vector<double> zeros(n, 0.5);
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t ds =
        H5Dcreate2(f, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(ds, 0) << name;
    ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data()), 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Fclose(f);
  }

  void unlink(const char* name) const {
    const hid_t f = open_rw();
    ASSERT_GE(H5Ldelete(f, name, H5P_DEFAULT), 0) << name;
    H5Fclose(f);
  }

  // The FormatError message of reading the file, or "" when it reads.
  std::string refusal() const {
    try {
      (void)read_drivers_file(path_);
    } catch (const FormatError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
  std::string path_;
  std::vector<drivepop::engine::Driver> drivers_;
};

}  // namespace

TEST_F(ReaderRefusals, TheUndamagedFileReads) {
  EXPECT_EQ(refusal(), "");
  EXPECT_EQ(read_drivers_file(path_).drivers.size(), drivers_.size());
}

TEST_F(ReaderRefusals, OtherFormatVersionIsRefused) {
  set_version(kDriversFormatVersion + 1);
  const std::string e = refusal();
  EXPECT_NE(e.find(path_), std::string::npos) << e;
  EXPECT_NE(e.find("format_version " + std::to_string(kDriversFormatVersion + 1)),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("not supported"), std::string::npos) << e;
}

TEST_F(ReaderRefusals, MissingFormatVersionIsRefused) {
  const hid_t f = open_rw();
  ASSERT_GE(H5Adelete(f, "format_version"), 0);
  H5Fclose(f);
  const std::string e = refusal();
  EXPECT_NE(e.find(path_), std::string::npos) << e;
  EXPECT_NE(e.find("no 'format_version' attribute"), std::string::npos) << e;
}

TEST_F(ReaderRefusals, MissingColumnIsRefused) {
  unlink("/drivers/k_psi");
  const std::string e = refusal();
  EXPECT_NE(e.find(path_), std::string::npos) << e;
  EXPECT_NE(e.find("/drivers/k_psi is missing"), std::string::npos) << e;
}

TEST_F(ReaderRefusals, WrongShapeIsRefused) {
  unlink("/drivers/tau");
  write_dataset("/drivers/tau", {drivers_.size(), 2});
  std::string e = refusal();
  EXPECT_NE(e.find("/drivers/tau must be 1-D"), std::string::npos) << e;
  // 1-D but the wrong length.
  unlink("/drivers/tau");
  write_dataset("/drivers/tau", {drivers_.size() + 1});
  e = refusal();
  EXPECT_NE(e.find("/drivers/tau has "), std::string::npos) << e;
}

TEST_F(ReaderRefusals, UnknownDatasetsAreIgnored) {
  write_dataset("/extra_from_a_newer_tool", {3});
  write_dataset("/drivers/comment_like", {drivers_.size()});
  ASSERT_EQ(refusal(), "");
  const auto back = read_drivers_file(path_).drivers;
  ASSERT_EQ(back.size(), drivers_.size());
  for (std::size_t i = 0; i < back.size(); ++i) EXPECT_EQ(back[i].k_y, drivers_[i].k_y) << i;
}
