#pragma once
// The /stability group of two results files compared bit for bit (the command-line tests of
// `drivepop sweep`: a sweep file's /stability is `drivepop stability`'s, serial or on MPI ranks,
// resumed or not): every dataset of the group and of its subgroups, by name, shape and bytes.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "drivepop/analysis/io/h5.hpp"

namespace drivepop::test {

// Returns the number of datasets compared (a group without any would compare nothing).
inline std::size_t expect_same_group_bits(const analysis::h5::Group& a,
                                          const analysis::h5::Group& b) {
  std::size_t compared = 0;
  EXPECT_EQ(a.children(), b.children()) << a.where() << " vs " << b.where();
  for (const std::string& name : a.children()) {
    if (!b.exists(name)) continue;
    if (a.is_group(name)) {
      compared += expect_same_group_bits(a.open_group(name), b.open_group(name));
      continue;
    }
    const analysis::h5::Dataset x = a.open_dataset(name), y = b.open_dataset(name);
    EXPECT_EQ(x.dims(), y.dims()) << x.where();
    const auto u = x.read<double>(), v = y.read<double>();  // int64 counts convert exactly
    if (u.data.size() != v.data.size()) {
      ADD_FAILURE() << x.where() << ": " << u.data.size() << " vs " << v.data.size() << " values";
      continue;
    }
    EXPECT_EQ(std::memcmp(u.data.data(), v.data.data(), u.data.size() * sizeof(double)), 0)
        << x.where() << " differs from " << y.where();
    ++compared;
  }
  return compared;
}

inline void expect_same_stability(const std::string& file_a, const std::string& file_b) {
  const auto fa = analysis::h5::File::open(file_a), fb = analysis::h5::File::open(file_b);
  ASSERT_TRUE(fa.root().is_group("stability")) << file_a << " has no /stability";
  ASSERT_TRUE(fb.root().is_group("stability")) << file_b << " has no /stability";
  EXPECT_GE(
      expect_same_group_bits(fa.root().open_group("stability"), fb.root().open_group("stability")),
      16u);  // 12 (V, N) floats, 2 counts, 2 fractions (and the scales)
}

}  // namespace drivepop::test
