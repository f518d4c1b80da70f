// Tests of the thin HDF5 layer (analysis/src/h5.cpp): the error wrapper, RAII handles,
// round trips of every element type and shape, attributes, chunking/compression, slabs.

#include "drivepop/analysis/io/h5.hpp"

#include <gtest/gtest.h>
#include <hdf5_hl.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

namespace h5 = drivepop::analysis::h5;
namespace fs = std::filesystem;

namespace {

class H5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("drivepop_h5_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

template <class T>
void expect_round_trip(h5::Group& g, const std::string& name, const std::vector<T>& values,
                       const std::vector<hsize_t>& dims) {
  g.write(name, std::span<const T>(values), dims, "m");
  const h5::Array<T> back = g.read<T>(name);
  EXPECT_EQ(back.dims, dims) << name;
  EXPECT_EQ(back.data, values) << name;
  EXPECT_EQ(g.open_dataset(name).units(), "m") << name;
}

}  // namespace

// ---- the wrapper --------------------------------------------------------------------------

TEST(H5Check, PassesNonNegativeResultsThrough) {
  EXPECT_EQ(h5::check(herr_t{0}, "op", "obj"), 0);
  EXPECT_EQ(h5::check(hid_t{42}, "op", "obj"), 42);
  EXPECT_EQ(h5::check(htri_t{1}, "op", "obj"), 1);
}

TEST(H5Check, NegativeStatusThrowsErrorWithOperationObjectAndStack) {
  // An invalid identifier makes HDF5 push a real error stack.
  try {
    h5::call("H5Gopen2", "nowhere.h5:/g", H5Gopen2, hid_t{-1}, "g", H5P_DEFAULT);
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    EXPECT_EQ(e.operation(), "H5Gopen2");
    EXPECT_EQ(e.object(), "nowhere.h5:/g");
    EXPECT_NE(e.stack().find("H5Gopen2()"), std::string::npos) << e.stack();
    const std::string what = e.what();
    EXPECT_NE(what.find("H5Gopen2 failed on 'nowhere.h5:/g'"), std::string::npos) << what;
    EXPECT_NE(what.find(e.stack()), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
  // check() on a result in hand: an empty stack is said so, not left blank.
  try {
    h5::check(herr_t{-1}, "op", "obj");
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    EXPECT_FALSE(e.stack().empty());
  }
}

TEST(H5Check, ErrorIsARuntimeError) {
  EXPECT_THROW(h5::check(hid_t{-1}, "op", "obj"), std::runtime_error);
}

TEST(H5Check, StackIsTakenAndClearedSoErrorsDoNotAccumulate) {
  std::string first, second;
  try {
    h5::File::open("/definitely/missing/a.h5");
  } catch (const h5::Error& e) {
    first = e.stack();
  }
  try {
    h5::call("H5Gopen2", "x", H5Gopen2, hid_t{-1}, "g", H5P_DEFAULT);
  } catch (const h5::Error& e) {
    second = e.stack();
  }
  EXPECT_NE(first.find("a.h5"), std::string::npos) << first;
  EXPECT_EQ(second.find("a.h5"), std::string::npos) << second;
}

TEST_F(H5Test, OpeningAMissingFileThrowsWithPathAndHdf5Stack) {
  const std::string path = file("missing.h5");
  testing::internal::CaptureStderr();
  try {
    h5::File::open(path);
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("H5Fopen"), std::string::npos) << what;
    EXPECT_NE(what.find("unable to open file"), std::string::npos) << what;  // HDF5's own text
    EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;  // errno
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << "HDF5 must not print";
}

TEST_F(H5Test, NothingIsPrintedFromOtherThreadsEither) {
  // A thread-safe HDF5 keeps the automatic error printing per thread.
  const std::string path = file("missing_in_thread.h5");
  std::string what;
  testing::internal::CaptureStderr();
  std::thread t([&] {
    try {
      h5::File::open(path);
    } catch (const h5::Error& e) {
      what = e.what();
    }
  });
  t.join();
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_NE(what.find("unable to open file"), std::string::npos) << what;
}

TEST_F(H5Test, OpeningANonHdf5FileThrowsSignatureNotFound) {
  const std::string path = file("not.h5");
  std::ofstream(path) << "k_y,k_psi\n1,2\n";
  testing::internal::CaptureStderr();
  try {
    h5::File::open(path);
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("signature"), std::string::npos) << what;
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST_F(H5Test, WritingADatasetTwiceThrowsNamingIt) {
  const std::string path = file("twice.h5");
  h5::File f = h5::File::create(path);
  h5::Group g = f.root().create_group("runs");
  const std::vector<double> v = {1, 2, 3};
  g.write("sdlp", std::span<const double>(v));
  testing::internal::CaptureStderr();
  try {
    g.write("sdlp", std::span<const double>(v));
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path + ":/runs/sdlp"), std::string::npos) << what;
    EXPECT_NE(what.find("H5Dcreate2"), std::string::npos) << what;
    EXPECT_NE(what.find("already exists"), std::string::npos) << what;
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST_F(H5Test, OpeningMissingObjectsAndMismatchedReadsThrow) {
  h5::File f = h5::File::create(file("a.h5"));
  h5::Group root = f.root();
  root.write_strings("names", {"a", "b"});
  EXPECT_THROW(root.open_group("nope"), h5::Error);
  try {
    root.open_dataset("runs/nope");
    FAIL();
  } catch (const h5::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/runs/nope"), std::string::npos) << e.what();
  }
  EXPECT_THROW(root.read<double>("names"), h5::Error);  // strings do not convert to double
  EXPECT_THROW(root.attribute<double>("missing"), h5::Error);
  EXPECT_THROW(root.string_attribute("missing"), h5::Error);
}

TEST_F(H5Test, ReadOnlyFileRefusesWrites) {
  const std::string path = file("ro.h5");
  h5::File::create(path).close();
  {
    h5::File f = h5::File::open(path, h5::Access::read_only);
    EXPECT_THROW(f.root().create_group("g"), h5::Error);
  }
  h5::File rw = h5::File::open(path, h5::Access::read_write);
  EXPECT_NO_THROW(rw.root().create_group("g"));
}

// ---- handles ------------------------------------------------------------------------------

TEST(H5Handle, ClosesOnDestructionAndMovesOwnership) {
  hid_t id = h5::call("H5Screate", "t", H5Screate, H5S_SCALAR);
  EXPECT_GT(H5Iis_valid(id), 0);
  {
    h5::DataspaceHandle a(id);
    h5::DataspaceHandle b(std::move(a));
    EXPECT_FALSE(a.valid());
    EXPECT_EQ(b.get(), id);
    EXPECT_GT(H5Iis_valid(id), 0);
  }
  EXPECT_LE(H5Iis_valid(id), 0) << "the handle must have closed the dataspace";
}

TEST(H5Handle, ExplicitCloseOfABadIdThrows) {
  h5::PropListHandle bad(hid_t{123456789});
  try {
    bad.close("bad plist");
    FAIL() << "no exception";
  } catch (const h5::Error& e) {
    EXPECT_EQ(e.operation(), "H5Pclose");
    EXPECT_EQ(e.object(), "bad plist");
  }
  EXPECT_FALSE(bad.valid());
}

TEST_F(H5Test, FileHandleIsReleasedSoTheFileCanBeReopened) {
  const std::string path = file("reopen.h5");
  {
    h5::File f = h5::File::create(path);
    f.root().write_scalar("x", 1.5, "s");
  }
  EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_FILE), 0) << "a file was left open";
  h5::File f = h5::File::open(path);
  EXPECT_EQ(f.root().read<double>("x").data, std::vector<double>{1.5});
}

// ---- round trips --------------------------------------------------------------------------

TEST_F(H5Test, RoundTripsEveryElementTypeAndShape) {
  const std::string path = file("types.h5");
  {
    h5::File f = h5::File::create(path);
    h5::Group g = f.root();
    expect_round_trip<double>(g, "d1", {1.5, -2.25, 1e300}, {3});
    expect_round_trip<double>(g, "d2", {1, 2, 3, 4, 5, 6}, {2, 3});
    expect_round_trip<double>(g, "d3", std::vector<double>(24, 0.5), {2, 3, 4});
    expect_round_trip<std::int64_t>(g, "i64", {std::numeric_limits<std::int64_t>::min(), 0, 7},
                                    {3});
    expect_round_trip<std::int32_t>(g, "i32", {-1, 2, -3, 4}, {2, 2});
    expect_round_trip<std::uint8_t>(g, "u8", {0, 1, 255}, {3});
    expect_round_trip<std::uint64_t>(g, "u64", {std::numeric_limits<std::uint64_t>::max()}, {1});
    expect_round_trip<double>(g, "empty", {}, {0});
    g.write_scalar("s_double", 2.5, "ft");
    g.write_scalar<std::int64_t>("s_int64", -9);
    g.write_scalar<std::int32_t>("s_int32", 11);
    g.write_scalar<std::uint8_t>("s_uint8", 200);
    g.write_strings("labels", {"speed = 80.67 ft/s", "", "\xc2\xb5 unicode"});
    g.write_strings("no_labels", {});
    // dims default to 1-D of the data's size
    const std::vector<double> v = {1, 2};
    g.write("default_dims", std::span<const double>(v));
    EXPECT_THROW(g.write("bad_dims", std::span<const double>(v), {3}), std::invalid_argument);
  }
  h5::File f = h5::File::open(path);
  h5::Group g = f.root();
  EXPECT_EQ(g.read<double>("s_double").data, std::vector<double>{2.5});
  EXPECT_TRUE(g.read<double>("s_double").dims.empty());
  EXPECT_EQ(g.open_dataset("s_double").units(), "ft");
  EXPECT_EQ(g.read<std::int64_t>("s_int64").data, std::vector<std::int64_t>{-9});
  EXPECT_EQ(g.read<std::int32_t>("s_int32").data, std::vector<std::int32_t>{11});
  EXPECT_EQ(g.read<std::uint8_t>("s_uint8").data, std::vector<std::uint8_t>{200});
  EXPECT_EQ(g.read<double>("i32").data, (std::vector<double>{-1, 2, -3, 4}));  // conversion
  EXPECT_EQ(g.read_strings("labels"),
            (std::vector<std::string>{"speed = 80.67 ft/s", "", "\xc2\xb5 unicode"}));
  EXPECT_TRUE(g.open_dataset("labels").is_string());
  EXPECT_TRUE(g.read_strings("no_labels").empty());
  EXPECT_EQ(g.read<double>("default_dims").dims, std::vector<hsize_t>{2});
  EXPECT_EQ(g.open_dataset("s_int64").units(), "") << "no units given: no attribute";
  EXPECT_FALSE(g.open_dataset("s_int64").has_attribute("units"));
  EXPECT_FALSE(g.exists("bad_dims"));
}

TEST_F(H5Test, AttributesRoundTripOnRootGroupAndDataset) {
  const std::string path = file("attrs.h5");
  {
    h5::File f = h5::File::create(path);
    h5::Group root = f.root();
    root.set_attribute("format", "drivepop.results");
    root.set_attribute("format_version", std::int64_t{1});
    root.set_attribute("seed", std::uint64_t{18446744073709551615ull});
    root.set_attribute("dt_s", 0.01);
    root.set_attribute("config", std::string("seed = 1\n[lane]\nmargin_ft = 3.0\n"));
    root.set_attribute("complete", std::int64_t{0});
    root.set_attribute("complete", std::int64_t{1});  // replaced, not duplicated
    h5::Group g = root.create_group("runs");
    g.set_attribute("dims", "variant, driver");
    const std::vector<double> v = {1};
    h5::Dataset d = g.write("sdlp", std::span<const double>(v), {}, "ft");
    d.set_attribute("description", "standard deviation of lateral position");
  }
  h5::File f = h5::File::open(path);
  h5::Group root = f.root();
  EXPECT_EQ(root.string_attribute("format"), "drivepop.results");
  EXPECT_EQ(root.attribute<std::int64_t>("format_version"), 1);
  EXPECT_EQ(root.attribute<std::uint64_t>("seed"), 18446744073709551615ull);
  EXPECT_EQ(root.attribute<double>("dt_s"), 0.01);
  EXPECT_EQ(root.attribute<double>("format_version"), 1.0);  // HDF5 conversion
  EXPECT_EQ(root.string_attribute("config"), "seed = 1\n[lane]\nmargin_ft = 3.0\n");
  EXPECT_EQ(root.attribute<std::int64_t>("complete"), 1);
  EXPECT_EQ(root.attribute_names(), (std::vector<std::string>{"complete", "config", "dt_s",
                                                              "format", "format_version", "seed"}));
  EXPECT_EQ(root.open_group("runs").string_attribute("dims"), "variant, driver");
  h5::Dataset d = root.open_dataset("runs/sdlp");
  EXPECT_EQ(d.units(), "ft");
  EXPECT_EQ(d.string_attribute("description"), "standard deviation of lateral position");
  EXPECT_THROW(root.string_attribute("seed"), h5::Error);  // not a string
}

TEST_F(H5Test, ReadsFixedLengthStringsAsOtherToolsWriteThem) {
  const std::string path = file("fixed.h5");
  h5::File f = h5::File::create(path);
  h5::Group root = f.root();
  // A fixed-length, space-padded attribute and a null-padded dataset, written with the C API.
  h5::DatatypeHandle t(h5::call("H5Tcopy", "t", H5Tcopy, H5T_C_S1));
  h5::call("H5Tset_size", "t", H5Tset_size, t.get(), std::size_t{8});
  h5::call("H5Tset_strpad", "t", H5Tset_strpad, t.get(), H5T_STR_SPACEPAD);
  h5::Dataspace scalar = h5::Dataspace::scalar();
  h5::AttributeHandle a(h5::call("H5Acreate2", "a", H5Acreate2, root.id(), "units", t.get(),
                                 scalar.id(), H5P_DEFAULT, H5P_DEFAULT));
  const char text[8] = {'f', 't', '^', '2', ' ', ' ', ' ', ' '};
  h5::call("H5Awrite", "a", H5Awrite, a.get(), t.get(), static_cast<const void*>(text));
  EXPECT_EQ(root.string_attribute("units"), "ft^2");
  EXPECT_EQ(root.units(), "ft^2");

  h5::DatatypeHandle t2(h5::call("H5Tcopy", "t2", H5Tcopy, H5T_C_S1));
  h5::call("H5Tset_size", "t2", H5Tset_size, t2.get(), std::size_t{4});
  h5::call("H5Tset_strpad", "t2", H5Tset_strpad, t2.get(), H5T_STR_NULLPAD);
  h5::Dataspace two = h5::Dataspace::simple({2});
  h5::DatasetHandle ds(h5::call("H5Dcreate2", "d", H5Dcreate2, root.id(), "labels", t2.get(),
                                two.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  const char data[8] = {'a', 'b', 0, 0, 'w', 'x', 'y', 'z'};
  h5::call("H5Dwrite", "d", H5Dwrite, ds.get(), t2.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
           static_cast<const void*>(data));
  EXPECT_EQ(root.read_strings("labels"), (std::vector<std::string>{"ab", "wxyz"}));
}

// ---- groups -------------------------------------------------------------------------------

TEST_F(H5Test, NestedGroupsExistAndChildrenAreListedInNameOrder) {
  h5::File f = h5::File::create(file("groups.h5"));
  h5::Group root = f.root();
  h5::Group h = root.create_group("history/3");  // creates history too
  EXPECT_EQ(h.path(), "/history/3");
  EXPECT_TRUE(root.exists("history"));
  EXPECT_TRUE(root.exists("history/3"));
  EXPECT_TRUE(root.exists("/history/3"));
  EXPECT_FALSE(root.exists("history/4"));
  EXPECT_FALSE(root.exists("nope/deeper/still"));
  EXPECT_TRUE(root.is_group("history"));
  const std::vector<double> v = {1, 2};
  h.write("t", std::span<const double>(v), {}, "s");
  root.write("runs/sdlp", std::span<const double>(v), {}, "ft");  // intermediate group created
  EXPECT_TRUE(root.is_group("runs"));
  EXPECT_FALSE(root.is_group("runs/sdlp"));
  EXPECT_EQ(root.open_dataset("runs/sdlp").path(), "/runs/sdlp");
  root.create_group("b");
  root.create_group("a");
  EXPECT_EQ(root.children(), (std::vector<std::string>{"a", "b", "history", "runs"}));
  EXPECT_EQ(root.open_group("history").children(), std::vector<std::string>{"3"});
  EXPECT_EQ(root.require_group("history").path(), "/history");
  EXPECT_EQ(root.require_group("new/one").path(), "/new/one");
  EXPECT_THROW(root.create_group("a"), h5::Error);
}

// ---- storage: chunking and compression ----------------------------------------------------

TEST(H5Chunk, DefaultChunkHalvesTheLargestDimensionToTheTarget) {
  const auto c = h5::default_chunk({100, 1000}, sizeof(double));
  EXPECT_LE(h5::element_count(c) * sizeof(double), h5::kChunkTargetBytes);
  EXPECT_GE(h5::element_count(c) * sizeof(double), h5::kChunkTargetBytes / 2);
  EXPECT_EQ(c.size(), 2u);
  EXPECT_EQ(h5::default_chunk({10}, 8), std::vector<hsize_t>{10});
  const auto big = h5::default_chunk({1, 1, 10'000'000}, 8);
  EXPECT_EQ(big[0], 1u);
  EXPECT_EQ(big[1], 1u);
  EXPECT_LE(big[2] * 8, h5::kChunkTargetBytes);
  EXPECT_THROW(h5::default_chunk({0, 3}, 8), std::invalid_argument);
}

TEST_F(H5Test, LargeDatasetsAreChunkedShuffledAndDeflatedSmallOnesContiguous) {
  const std::string small_path = file("small.h5"), big_path = file("big.h5");
  const std::size_t n = 200'000;  // 1.6 MB of raw doubles
  std::vector<double> values(n);
  for (std::size_t i = 0; i < n; ++i) values[i] = static_cast<double>(i % 100) * 0.25;
  {
    h5::File f = h5::File::create(big_path);
    h5::Dataset d = f.root().write("runs/sdlp", std::span<const double>(values), {2, n / 2}, "ft");
    h5::PropListHandle dcpl = d.creation_plist();
    EXPECT_EQ(H5Pget_layout(dcpl.get()), H5D_CHUNKED);
    ASSERT_EQ(H5Pget_nfilters(dcpl.get()), 2);
    unsigned flags = 0, config = 0, cd[4] = {};
    std::size_t nelmts = 4;
    EXPECT_EQ(H5Pget_filter2(dcpl.get(), 0, &flags, &nelmts, cd, 0, nullptr, &config),
              H5Z_FILTER_SHUFFLE);
    nelmts = 4;
    EXPECT_EQ(H5Pget_filter2(dcpl.get(), 1, &flags, &nelmts, cd, 0, nullptr, &config),
              H5Z_FILTER_DEFLATE);
    ASSERT_EQ(nelmts, 1u);
    EXPECT_EQ(cd[0], h5::kDeflateLevel);
    EXPECT_TRUE(d.is_chunked());
    EXPECT_TRUE(d.has_filter(H5Z_FILTER_DEFLATE));
    EXPECT_TRUE(d.has_filter(H5Z_FILTER_SHUFFLE));

    const std::vector<double> few(h5::kChunkThreshold - 1, 1.0);
    h5::Dataset s = f.root().write("small", std::span<const double>(few));
    h5::PropListHandle scpl = s.creation_plist();
    EXPECT_EQ(H5Pget_layout(scpl.get()), H5D_CONTIGUOUS);
    EXPECT_FALSE(s.has_filter(H5Z_FILTER_DEFLATE));
  }
  const auto big_size = fs::file_size(big_path);
  EXPECT_LT(big_size, n * sizeof(double) / 10) << "compressed file should be far below raw size";
  h5::File f = h5::File::open(big_path);
  EXPECT_EQ(f.root().read<double>("runs/sdlp").data, values);
}

// ---- two-step slab writing ----------------------------------------------------------------

TEST_F(H5Test, CreateDatasetThenWriteSlabsLeavesFillValueElsewhere) {
  const std::string path = file("slab.h5");
  const hsize_t V = 3, N = 5000;
  {
    h5::File f = h5::File::create(path);
    h5::Group runs = f.root().create_group("runs");
    h5::Dataset d = runs.create_dataset<double>("sdlp", {V, N}, "ft");
    h5::Dataset s = runs.create_dataset<std::int64_t>("samples", {V, N}, {}, std::int64_t{-1});
    EXPECT_TRUE(d.is_chunked());
    EXPECT_TRUE(d.has_filter(H5Z_FILTER_DEFLATE));  // V*N >= kChunkThreshold
    std::vector<double> block(100);
    for (std::size_t i = 0; i < block.size(); ++i) block[i] = static_cast<double>(i);
    d.write_slab(std::span<const double>(block), {1, 200}, {1, 100});
    const std::vector<std::int64_t> counts = {7, 8};
    s.write_slab(std::span<const std::int64_t>(counts), {2, N - 2}, {1, 2});
    EXPECT_THROW(d.write_slab(std::span<const double>(block), {1, N - 50}, {1, 100}),
                 std::invalid_argument);
    EXPECT_THROW(d.write_slab(std::span<const double>(block), {1, 0}, {1, 99}),
                 std::invalid_argument);
    EXPECT_THROW(d.write_slab(std::span<const double>(block), {0}, {100}), std::invalid_argument);
    h5::Dataset small = runs.create_dataset<std::uint8_t>("diverged", {2, 2});
    EXPECT_TRUE(small.is_chunked());
    EXPECT_FALSE(small.has_filter(H5Z_FILTER_DEFLATE));
    h5::Dataset none = runs.create_dataset<double>("none", {0, 4});
    EXPECT_EQ(none.dims(), (std::vector<hsize_t>{0, 4}));
  }
  h5::File f = h5::File::open(path);
  h5::Dataset d = f.root().open_dataset("runs/sdlp");
  EXPECT_EQ(d.units(), "ft");
  const h5::Array<double> all = d.read<double>();
  ASSERT_EQ(all.dims, (std::vector<hsize_t>{V, N}));
  for (hsize_t v = 0; v < V; ++v)
    for (hsize_t n = 0; n < N; ++n) {
      const double x = all.data[v * N + n];
      if (v == 1 && n >= 200 && n < 300)
        EXPECT_EQ(x, static_cast<double>(n - 200));
      else
        ASSERT_TRUE(std::isnan(x)) << v << "," << n;
    }
  EXPECT_EQ(d.read_slab<double>({1, 250}, {1, 2}), (std::vector<double>{50, 51}));
  const h5::Array<std::int64_t> s = f.root().read<std::int64_t>("runs/samples");
  EXPECT_EQ(s.data[2 * N + N - 1], 8);
  EXPECT_EQ(s.data[0], -1);
  EXPECT_EQ(f.root().read<std::uint8_t>("runs/diverged").data, std::vector<std::uint8_t>(4, 0));
}

TEST_F(H5Test, FlushMakesDataVisibleToASecondReader) {
  // The second reader must see only what is on disk while the writer still holds the file open:
  // it reads a byte copy of the file taken after flush() and before close(). Without the flush,
  // the metadata (the new dataset and attribute) would still sit in the writer's cache and the
  // copy would not contain them.
  const std::string path = file("flush.h5"), copy = file("flush_copy.h5");
  h5::File f = h5::File::create(path);
  f.root().write_scalar<std::int64_t>("n", 3);
  f.root().set_attribute("complete", std::int64_t{0});
  ASSERT_NO_THROW(f.flush());
  ASSERT_TRUE(f.is_open());
  std::filesystem::copy_file(path, copy, std::filesystem::copy_options::overwrite_existing);
  h5::File g = h5::File::open(copy);
  EXPECT_EQ(g.root().attribute<std::int64_t>("complete"), 0);
  EXPECT_EQ(g.root().read<std::int64_t>("n").data, std::vector<std::int64_t>{3});
  g.close();
  f.close();
}

TEST_F(H5Test, DimensionScalesNameTheAxesTheyAreAttachedTo) {
  const std::string path = file("scales.h5");
  {
    h5::File f = h5::File::create(path);
    h5::Group g = f.root().create_group("g");
    const std::vector<std::int64_t> rows = {0, 1}, cols = {0, 1, 2};
    h5::Dataset r = g.write("row", std::span<const std::int64_t>(rows));
    h5::Dataset c = g.write("col", std::span<const std::int64_t>(cols));
    r.make_scale("row");
    c.make_scale("col");
    const std::vector<double> x(6, 1.0);
    h5::Dataset d = g.write("x", std::span<const double>(x), {2, 3});
    EXPECT_FALSE(d.is_scale());
    EXPECT_EQ(d.dimension_names(), (std::vector<std::string>{"", ""}));
    d.attach_scale(r, 0);
    d.attach_scale(r, 0);  // idempotent
    EXPECT_EQ(d.dimension_names(), (std::vector<std::string>{"row", ""}));
    d.attach_scale(c, 1);
    EXPECT_THROW(d.attach_scale(c, 0), std::invalid_argument);  // 3 values for an axis of 2
    EXPECT_THROW(d.attach_scale(r, 2), std::invalid_argument);  // no axis 2
    EXPECT_THROW(d.make_scale("x"), std::invalid_argument);     // 2-D
    const std::vector<std::int64_t> shape = {2, 3};
    g.set_attribute("shape", std::span<const std::int64_t>(shape));
  }
  const h5::File f = h5::File::open(path);
  const h5::Dataset d = f.root().open_dataset("g/x");
  EXPECT_EQ(d.dimension_names(), (std::vector<std::string>{"row", "col"}));
  EXPECT_TRUE(d.is_attached(f.root().open_dataset("g/row"), 0));
  EXPECT_FALSE(d.is_attached(f.root().open_dataset("g/row"), 1));
  EXPECT_EQ(H5DSget_num_scales(d.id(), 0), 1) << "attached once";
  EXPECT_TRUE(f.root().open_dataset("g/col").is_scale());
  EXPECT_EQ(f.root().open_group("g").int_array_attribute("shape"),
            (std::vector<std::int64_t>{2, 3}));
}
