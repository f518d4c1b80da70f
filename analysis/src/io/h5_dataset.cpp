// Datasets: reading (whole, slabs, strings, little-endian bytes), slab and element writes
// (collective under parallel HDF5), dimension scales.
#include "drivepop/analysis/io/h5.hpp"

#include <hdf5_hl.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "h5_internal.hpp"

namespace drivepop::analysis::h5 {

std::vector<hsize_t> Dataset::dims() const {
  return Dataspace(DataspaceHandle(call("H5Dget_space", where(), H5Dget_space, id()))).dims();
}

PropListHandle Dataset::creation_plist() const {
  return PropListHandle(call("H5Dget_create_plist", where(), H5Dget_create_plist, id()));
}

bool Dataset::is_chunked() const {
  PropListHandle dcpl = creation_plist();
  return call("H5Pget_layout", where(), H5Pget_layout, dcpl.get()) == H5D_CHUNKED;
}

std::pair<haddr_t, hsize_t> Dataset::raw_extent() const {
  PropListHandle dcpl = creation_plist();
  if (call("H5Pget_layout", where(), H5Pget_layout, dcpl.get()) != H5D_CONTIGUOUS)
    throw std::logic_error("h5: raw_extent of " + where() + ": not a contiguous dataset");
  silence_hdf5_errors();
  const hsize_t size = H5Dget_storage_size(id());
  if (size == 0) return {HADDR_UNDEF, 0};
  const haddr_t offset = H5Dget_offset(id());
  if (offset == HADDR_UNDEF) throw_error("H5Dget_offset", where());
  return {offset, size};
}

bool Dataset::has_filter(H5Z_filter_t filter) const {
  PropListHandle dcpl = creation_plist();
  const int n = call("H5Pget_nfilters", where(), H5Pget_nfilters, dcpl.get());
  for (int i = 0; i < n; ++i) {
    unsigned flags = 0, config = 0;
    std::size_t nelmts = 0;
    const H5Z_filter_t f =
        call("H5Pget_filter2", where(), H5Pget_filter2, dcpl.get(), static_cast<unsigned>(i),
             &flags, &nelmts, nullptr, std::size_t{0}, nullptr, &config);
    if (f == filter) return true;
  }
  return false;
}

bool Dataset::is_string() const {
  DatatypeHandle type(call("H5Dget_type", where(), H5Dget_type, id()));
  return call("H5Tget_class", where(), H5Tget_class, type.get()) == H5T_STRING;
}

template <Element T>
Array<T> Dataset::read() const {
  Array<T> out;
  out.dims = dims();
  out.data.resize(element_count(out.dims));
  if (!out.data.empty())
    call("H5Dread", where(), H5Dread, id(), mem_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
         static_cast<void*>(out.data.data()));
  return out;
}

namespace {

// Selects [offset, offset + count) of a dataset's file space after checking the bounds.
DataspaceHandle select_slab(const Dataset& ds, const std::vector<hsize_t>& offset,
                            const std::vector<hsize_t>& count) {
  const std::vector<hsize_t> dims = ds.dims();
  if (offset.size() != dims.size() || count.size() != dims.size())
    throw std::invalid_argument("h5: slab of " + ds.where() + ": offset " + dims_text(offset) +
                                " and count " + dims_text(count) + " must have the rank of dims " +
                                dims_text(dims));
  for (std::size_t i = 0; i < dims.size(); ++i)
    if (offset[i] > dims[i] || count[i] > dims[i] - offset[i])
      throw std::invalid_argument("h5: slab of " + ds.where() + ": offset " + dims_text(offset) +
                                  " + count " + dims_text(count) + " exceeds dims " +
                                  dims_text(dims));
  DataspaceHandle space(call("H5Dget_space", ds.where(), H5Dget_space, ds.id()));
  if (!dims.empty())
    call("H5Sselect_hyperslab", ds.where(), H5Sselect_hyperslab, space.get(), H5S_SELECT_SET,
         offset.data(), nullptr, count.data(), nullptr);
  return space;
}

}  // namespace

template <Element T>
std::vector<T> Dataset::read_slab(const std::vector<hsize_t>& offset,
                                  const std::vector<hsize_t>& count) const {
  DataspaceHandle file_space = select_slab(*this, offset, count);
  std::vector<T> out(element_count(count));
  if (out.empty()) return out;
  Dataspace mem = Dataspace::simple(count);
  call("H5Dread", where(), H5Dread, id(), mem_type<T>(), mem.id(), file_space.get(), H5P_DEFAULT,
       static_cast<void*>(out.data()));
  return out;
}

std::vector<unsigned char> Dataset::read_slab_le_bytes(const std::vector<hsize_t>& offset,
                                                       const std::vector<hsize_t>& count) const {
  DatatypeHandle file_type(call("H5Dget_type", where(), H5Dget_type, id()));
  const H5T_class_t cls = call("H5Tget_class", where(), H5Tget_class, file_type.get());
  if (cls != H5T_INTEGER && cls != H5T_FLOAT)
    throw std::invalid_argument("h5: " + where() + " is not a numeric dataset");
  DatatypeHandle le(call("H5Tcopy", where(), H5Tcopy, file_type.get()));
  call("H5Tset_order", where(), H5Tset_order, le.get(), H5T_ORDER_LE);
  const std::size_t size = H5Tget_size(le.get());
  if (size == 0) throw std::runtime_error("h5: H5Tget_size failed on " + where());
  DataspaceHandle file_space = select_slab(*this, offset, count);
  std::vector<unsigned char> out(element_count(count) * size);
  if (out.empty()) return out;
  Dataspace mem = Dataspace::simple(count);
  call("H5Dread", where(), H5Dread, id(), le.get(), mem.id(), file_space.get(), H5P_DEFAULT,
       static_cast<void*>(out.data()));
  return out;
}

std::vector<std::string> Dataset::read_strings() const {
  DatatypeHandle type(call("H5Dget_type", where(), H5Dget_type, id()));
  DataspaceHandle space(call("H5Dget_space", where(), H5Dget_space, id()));
  const auto n = static_cast<std::size_t>(
      call("H5Sget_simple_extent_npoints", where(), H5Sget_simple_extent_npoints, space.get()));
  return read_string_elements(type.get(), space.get(), n, where(), [&](hid_t mem, void* buf) {
    call("H5Dread", where(), H5Dread, id(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
  });
}

namespace {

std::atomic<bool> g_collective{false};

// The transfer property list of this layer's writes: default, or collective MPI-IO.
PropListHandle transfer_plist(const std::string& what) {
  PropListHandle dxpl(call("H5Pcreate", what, H5Pcreate, H5P_DATASET_XFER));
#ifdef DRIVEPOP_MPI
  if (g_collective.load())
    call("H5Pset_dxpl_mpio", what, H5Pset_dxpl_mpio, dxpl.get(), H5FD_MPIO_COLLECTIVE);
#endif
  return dxpl;
}

}  // namespace

void set_collective_writes(bool on) noexcept {
  g_collective.store(on);
}

bool collective_writes() noexcept {
  return g_collective.load();
}

void Dataset::make_scale(std::string_view name) {
  const std::string n(name);
  if (dims().size() != 1)
    throw std::invalid_argument("h5: " + where() + " must be 1-D to be the scale of dimension '" +
                                n + "'");
  call("H5DSset_scale", where(), H5DSset_scale, id(), n.c_str());
}

bool Dataset::is_scale() const {
  return call("H5DSis_scale", where(), H5DSis_scale, id()) > 0;
}

bool Dataset::is_attached(const Dataset& scale, unsigned axis) const {
  return call("H5DSis_attached", where(), H5DSis_attached, id(), scale.id(), axis) > 0;
}

void Dataset::attach_scale(const Dataset& scale, unsigned axis) {
  const std::vector<hsize_t> d = dims(), s = scale.dims();
  if (axis >= d.size() || s.size() != 1 || s[0] != d[axis])
    throw std::invalid_argument("h5: cannot attach scale " + scale.where() + " of shape " +
                                dims_text(s) + " to axis " + std::to_string(axis) + " of " +
                                where() + ", shape " + dims_text(d));
  if (is_attached(scale, axis)) return;
  call("H5DSattach_scale", where(), H5DSattach_scale, id(), scale.id(), axis);
}

std::vector<std::string> Dataset::dimension_names() const {
  const std::size_t rank = dims().size();
  std::vector<std::string> names(rank);
  for (unsigned axis = 0; axis < rank; ++axis) {
    if (call("H5DSget_num_scales", where(), H5DSget_num_scales, id(), axis) <= 0) continue;
    auto first_name = [](hid_t, unsigned, hid_t scale, void* data) -> herr_t {
      char buf[256] = {};
      if (H5DSget_scale_name(scale, buf, sizeof buf) < 0) return -1;
      *static_cast<std::string*>(data) = buf;
      return 1;  // the first scale of the axis names it
    };
    int index = 0;
    call("H5DSiterate_scales", where(), H5DSiterate_scales, id(), axis, &index, +first_name,
         static_cast<void*>(&names[axis]));
  }
  return names;
}

template <Element T>
void Dataset::write_slab_impl(std::span<const T> data, const std::vector<hsize_t>& offset,
                              const std::vector<hsize_t>& count) {
  if (data.size() != element_count(count))
    throw std::invalid_argument("h5: slab of " + where() + ": " + std::to_string(data.size()) +
                                " values for count " + dims_text(count));
  DataspaceHandle file_space = select_slab(*this, offset, count);
  if (data.empty()) {
    write_nothing();
    return;
  }
  Dataspace mem = Dataspace::simple(count);
  PropListHandle dxpl = transfer_plist(where());
  call("H5Dwrite", where(), H5Dwrite, id(), mem_type<T>(), mem.id(), file_space.get(), dxpl.get(),
       static_cast<const void*>(data.data()));
  io_hook_point();
}

void Dataset::write_nothing() {
  if (!g_collective.load()) return;
  DataspaceHandle file_space(call("H5Dget_space", where(), H5Dget_space, id()));
  call("H5Sselect_none", where(), H5Sselect_none, file_space.get());
  const hsize_t one = 1;
  DataspaceHandle mem(call("H5Screate_simple", where(), H5Screate_simple, 1, &one, nullptr));
  call("H5Sselect_none", where(), H5Sselect_none, mem.get());
  DatatypeHandle type(call("H5Dget_type", where(), H5Dget_type, id()));
  PropListHandle dxpl = transfer_plist(where());
  const double dummy = 0.0;
  call("H5Dwrite", where(), H5Dwrite, id(), type.get(), mem.get(), file_space.get(), dxpl.get(),
       static_cast<const void*>(&dummy));
}

void Dataset::write_elements(std::span<const std::uint8_t> values, std::span<const hsize_t> index) {
  if (values.size() != index.size())
    throw std::invalid_argument("h5: write_elements of " + where() + ": " +
                                std::to_string(values.size()) + " values for " +
                                std::to_string(index.size()) + " positions");
  if (dims().size() != 1)
    throw std::invalid_argument("h5: write_elements of " + where() + ": needs a 1-D dataset");
  if (values.empty()) {
    write_nothing();
    return;
  }
  DataspaceHandle file_space(call("H5Dget_space", where(), H5Dget_space, id()));
  call("H5Sselect_elements", where(), H5Sselect_elements, file_space.get(), H5S_SELECT_SET,
       index.size(), index.data());
  const hsize_t n = values.size();
  DataspaceHandle mem(call("H5Screate_simple", where(), H5Screate_simple, 1, &n, nullptr));
  PropListHandle dxpl = transfer_plist(where());
  call("H5Dwrite", where(), H5Dwrite, id(), mem_type<std::uint8_t>(), mem.get(), file_space.get(),
       dxpl.get(), static_cast<const void*>(values.data()));
  io_hook_point();
}

void Dataset::write_slab(std::span<const double> data, const std::vector<hsize_t>& offset,
                         const std::vector<hsize_t>& count) {
  write_slab_impl(data, offset, count);
}
void Dataset::write_slab(std::span<const std::int64_t> data, const std::vector<hsize_t>& offset,
                         const std::vector<hsize_t>& count) {
  write_slab_impl(data, offset, count);
}
void Dataset::write_slab(std::span<const std::int32_t> data, const std::vector<hsize_t>& offset,
                         const std::vector<hsize_t>& count) {
  write_slab_impl(data, offset, count);
}
void Dataset::write_slab(std::span<const std::uint8_t> data, const std::vector<hsize_t>& offset,
                         const std::vector<hsize_t>& count) {
  write_slab_impl(data, offset, count);
}
void Dataset::write_slab(std::span<const std::uint64_t> data, const std::vector<hsize_t>& offset,
                         const std::vector<hsize_t>& count) {
  write_slab_impl(data, offset, count);
}

#define DRIVEPOP_H5_INSTANTIATE(T)                                           \
  template Array<T> Dataset::read<T>() const;                                \
  template std::vector<T> Dataset::read_slab<T>(const std::vector<hsize_t>&, \
                                                const std::vector<hsize_t>&) const;
DRIVEPOP_H5_INSTANTIATE(double)
DRIVEPOP_H5_INSTANTIATE(std::int64_t)
DRIVEPOP_H5_INSTANTIATE(std::int32_t)
DRIVEPOP_H5_INSTANTIATE(std::uint8_t)
DRIVEPOP_H5_INSTANTIATE(std::uint64_t)
#undef DRIVEPOP_H5_INSTANTIATE

}  // namespace drivepop::analysis::h5
