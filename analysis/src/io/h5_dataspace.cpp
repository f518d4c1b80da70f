// Dataspaces, element counts and the chunk shapes of the storage rule (h5.hpp).
#include "drivepop/analysis/io/h5.hpp"

#include <algorithm>
#include <stdexcept>

namespace drivepop::analysis::h5 {

hsize_t element_count(const std::vector<hsize_t>& dims) noexcept {
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  return n;
}

std::vector<hsize_t> default_chunk(const std::vector<hsize_t>& dims, std::size_t elem_size) {
  if (dims.empty()) throw std::invalid_argument("h5::default_chunk: a scalar has no chunks");
  if (std::find(dims.begin(), dims.end(), hsize_t{0}) != dims.end())
    throw std::invalid_argument("h5::default_chunk: dims contain a zero extent");
  std::vector<hsize_t> chunk = dims;
  const hsize_t target =
      std::max<hsize_t>(1, kChunkTargetBytes / std::max<std::size_t>(1, elem_size));
  while (element_count(chunk) > target) {
    auto largest = std::max_element(chunk.begin(), chunk.end());  // first of the largest
    if (*largest <= 1) break;
    *largest = (*largest + 1) / 2;
  }
  return chunk;
}

Dataspace Dataspace::scalar() {
  return Dataspace(DataspaceHandle(call("H5Screate", "dataspace", H5Screate, H5S_SCALAR)));
}

Dataspace Dataspace::simple(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return scalar();
  return Dataspace(DataspaceHandle(call("H5Screate_simple", "dataspace", H5Screate_simple,
                                        static_cast<int>(dims.size()), dims.data(), nullptr)));
}

std::vector<hsize_t> Dataspace::dims() const {
  const int rank =
      call("H5Sget_simple_extent_ndims", "dataspace", H5Sget_simple_extent_ndims, id());
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0)
    call("H5Sget_simple_extent_dims", "dataspace", H5Sget_simple_extent_dims, id(), dims.data(),
         nullptr);
  return dims;
}

}  // namespace drivepop::analysis::h5
