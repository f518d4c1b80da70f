// Groups: creating, opening, listing; writing whole datasets, scalars and strings; creating
// the datasets of slab writing (chunked, or fixed storage filled slab by slab).
#include "drivepop/analysis/io/h5.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "h5_internal.hpp"

namespace drivepop::analysis::h5 {

Group Group::create_group(std::string_view name) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  PropListHandle lcpl = link_plist(what);
  GroupHandle g(
      call("H5Gcreate2", what, H5Gcreate2, id(), n.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  return Group(std::move(g), file_name(), path);
}

Group Group::open_group(std::string_view name) const {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  GroupHandle g(call("H5Gopen2", what, H5Gopen2, id(), n.c_str(), H5P_DEFAULT));
  return Group(std::move(g), file_name(), path);
}

void Group::link(std::string_view existing, std::string_view name) {
  const std::string from(existing), n(name), what = file_name() + ":" + child_path(name);
  PropListHandle lcpl = link_plist(what);
  call("H5Lcreate_hard", what, H5Lcreate_hard, id(), from.c_str(), id(), n.c_str(), lcpl.get(),
       H5P_DEFAULT);
}

Group Group::require_group(std::string_view name) {
  return exists(name) ? open_group(name) : create_group(name);
}

Dataset Group::open_dataset(std::string_view name) const {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  DatasetHandle d(call("H5Dopen2", what, H5Dopen2, id(), n.c_str(), H5P_DEFAULT));
  return Dataset(std::move(d), file_name(), path);
}

bool Group::exists(std::string_view name) const {
  std::string prefix;
  if (!name.empty() && name.front() == '/') prefix = "/";
  std::size_t pos = 0;
  bool any = false;
  while (pos <= name.size()) {
    std::size_t end = name.find('/', pos);
    if (end == std::string_view::npos) end = name.size();
    std::string_view part = name.substr(pos, end - pos);
    pos = end + 1;
    if (part.empty() || part == ".") continue;
    if (any) prefix += '/';
    prefix += part;
    any = true;
    const std::string what = file_name() + ":" + child_path(prefix);
    if (call("H5Lexists", what, H5Lexists, id(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  if (!any) return true;  // "" or "/" or "." is this group
  const std::string what = file_name() + ":" + child_path(prefix);
  return call("H5Oexists_by_name", what, H5Oexists_by_name, id(), prefix.c_str(), H5P_DEFAULT) > 0;
}

bool Group::is_group(std::string_view name) const {
  if (!exists(name)) return false;
  const std::string n(name), what = file_name() + ":" + child_path(name);
  hid_t obj = call("H5Oopen", what, H5Oopen, id(), n.c_str(), H5P_DEFAULT);
  H5I_type_t type = H5I_BADID;
  try {
    type = call("H5Iget_type", what, H5Iget_type, obj);
  } catch (...) {
    H5Oclose(obj);
    throw;
  }
  call("H5Oclose", what, H5Oclose, obj);
  return type == H5I_GROUP;
}

std::vector<std::string> Group::children() const {
  std::vector<std::string> names;
#if H5_VERSION_GE(1, 12, 0)
  auto collect = [](hid_t, const char* name, const H5L_info2_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  call("H5Literate2", where(), H5Literate2, id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, +collect,
       static_cast<void*>(&names));
#else
  auto collect = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  call("H5Literate", where(), H5Literate, id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, +collect,
       static_cast<void*>(&names));
#endif
  return names;
}

template <Element T>
Dataset Group::write_impl(std::string_view name, std::span<const T> data, std::vector<hsize_t> dims,
                          std::string_view units) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  cancel_point("writing " + what);
  if (dims.empty()) dims = {data.size()};
  if (element_count(dims) != data.size())
    throw std::invalid_argument("h5: write " + what + ": " + std::to_string(data.size()) +
                                " values for dims " + dims_text(dims));
  Dataspace space = Dataspace::simple(dims);
  PropListHandle lcpl = link_plist(what);
  PropListHandle dcpl;
  if (data.size() >= kChunkThreshold)
    dcpl = chunked_plist(default_chunk(dims, sizeof(T)), true, what);
  DatasetHandle d(call("H5Dcreate2", what, H5Dcreate2, id(), n.c_str(), file_type<T>(), space.id(),
                       lcpl.get(), dcpl ? dcpl.get() : H5P_DEFAULT, H5P_DEFAULT));
  Dataset ds(std::move(d), file_name(), path);
  if (!data.empty())
    call("H5Dwrite", what, H5Dwrite, ds.id(), mem_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
         static_cast<const void*>(data.data()));
  io_hook_point();
  if (!units.empty()) ds.set_attribute("units", units);
  return ds;
}

Dataset Group::write_index_scale(std::string_view name, std::size_t n,
                                 std::string_view description) {
  std::vector<std::int64_t> index(n);
  std::iota(index.begin(), index.end(), std::int64_t{0});
  Dataset ds = write(name, std::span<const std::int64_t>(index));
  ds.make_scale(name);
  ds.set_attribute("description", description);
  return ds;
}

Dataset Group::write(std::string_view name, std::span<const double> data,
                     const std::vector<hsize_t>& dims, std::string_view units) {
  return write_impl(name, data, dims, units);
}
Dataset Group::write(std::string_view name, std::span<const std::int64_t> data,
                     const std::vector<hsize_t>& dims, std::string_view units) {
  return write_impl(name, data, dims, units);
}
Dataset Group::write(std::string_view name, std::span<const std::int32_t> data,
                     const std::vector<hsize_t>& dims, std::string_view units) {
  return write_impl(name, data, dims, units);
}
Dataset Group::write(std::string_view name, std::span<const std::uint8_t> data,
                     const std::vector<hsize_t>& dims, std::string_view units) {
  return write_impl(name, data, dims, units);
}
Dataset Group::write(std::string_view name, std::span<const std::uint64_t> data,
                     const std::vector<hsize_t>& dims, std::string_view units) {
  return write_impl(name, data, dims, units);
}

template <Element T>
Dataset Group::write_scalar(std::string_view name, T value, std::string_view units) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  Dataspace space = Dataspace::scalar();
  PropListHandle lcpl = link_plist(what);
  DatasetHandle d(call("H5Dcreate2", what, H5Dcreate2, id(), n.c_str(), file_type<T>(), space.id(),
                       lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  Dataset ds(std::move(d), file_name(), path);
  call("H5Dwrite", what, H5Dwrite, ds.id(), mem_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
       static_cast<const void*>(&value));
  if (!units.empty()) ds.set_attribute("units", units);
  return ds;
}

Dataset Group::write_strings(std::string_view name, const std::vector<std::string>& values,
                             std::string_view units) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  DatatypeHandle type = vlen_string_type(what);
  Dataspace space = Dataspace::simple({values.size()});
  PropListHandle lcpl = link_plist(what);
  DatasetHandle d(call("H5Dcreate2", what, H5Dcreate2, id(), n.c_str(), type.get(), space.id(),
                       lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  Dataset ds(std::move(d), file_name(), path);
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  if (!ptrs.empty())
    call("H5Dwrite", what, H5Dwrite, ds.id(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
         static_cast<const void*>(ptrs.data()));
  if (!units.empty()) ds.set_attribute("units", units);
  return ds;
}

// Writes `value` into every element of ds (shape dims) in hyperslabs of at most
// kFillSlabElements: along the outermost dimension whose trailing extent fits, every index of
// the dimensions before it in turn. A cancel_point() before each slab.
constexpr hsize_t kFillSlabElements = hsize_t{1} << 20;
template <Element T>
void fill_slabs(Dataset& ds, const std::vector<hsize_t>& dims, T value, const std::string& what) {
  if (element_count(dims) == 0) return;
  std::size_t d = dims.size() - 1;  // the split dimension
  hsize_t trailing = 1;             // elements of one index of dimension d
  while (d > 0 && trailing * dims[d] <= kFillSlabElements) trailing *= dims[d--];
  const hsize_t step = std::max<hsize_t>(1, kFillSlabElements / trailing);
  const std::vector<T> buf(static_cast<std::size_t>(std::min(step, dims[d]) * trailing), value);
  std::vector<hsize_t> off(dims.size(), 0), cnt = dims;
  for (std::size_t k = 0; k < d; ++k) cnt[k] = 1;
  const std::string stop = "filling " + what;  // cancel_point's "what"
  for (;;) {
    for (hsize_t j = 0; j < dims[d]; j += step) {
      cancel_point(stop);
      off[d] = j, cnt[d] = std::min(step, dims[d] - j);
      ds.write_slab(std::span<const T>(buf.data(), static_cast<std::size_t>(cnt[d] * trailing)),
                    off, cnt);
    }
    std::size_t k = d;  // the odometer over the dimensions before d
    while (k > 0 && ++off[k - 1] == dims[k - 1]) off[--k] = 0;
    if (k == 0) return;
  }
}

// The common tail of create_dataset and create_fixed_dataset: the fill value into the creation
// property list `dcpl` (which holds the layout), then the dataset and its units.
template <Element T>
Dataset Group::create_with(const std::string& name, const std::vector<hsize_t>& dims,
                           std::string_view units, std::optional<T> fill,
                           const PropListHandle& dcpl, const std::string& what) {
  cancel_point("creating " + what);
  const T fill_value = fill.value_or(default_fill<T>());
  call("H5Pset_fill_value", what, H5Pset_fill_value, dcpl.get(), mem_type<T>(),
       static_cast<const void*>(&fill_value));
  Dataspace space = Dataspace::simple(dims);
  PropListHandle lcpl = link_plist(what);
  DatasetHandle d(call("H5Dcreate2", what, H5Dcreate2, id(), name.c_str(), file_type<T>(),
                       space.id(), lcpl.get(), dcpl.get(), H5P_DEFAULT));
  Dataset ds(std::move(d), file_name(), child_path(name));
  if (!units.empty()) ds.set_attribute("units", units);
  return ds;
}

template <Element T>
Dataset Group::create_dataset(std::string_view name, const std::vector<hsize_t>& dims,
                              std::string_view units, std::optional<T> fill,
                              const std::vector<hsize_t>& chunk) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  if (dims.empty())
    throw std::invalid_argument("h5: create_dataset " + what + ": needs at least one dimension");
  const hsize_t count = element_count(dims);
  PropListHandle dcpl;
  if (count == 0) {
    dcpl = PropListHandle(call("H5Pcreate", what, H5Pcreate, H5P_DATASET_CREATE));
  } else {
    if (!chunk.empty() && chunk.size() != dims.size())
      throw std::invalid_argument("h5: create_dataset " + what + ": chunk " + dims_text(chunk) +
                                  " must have the rank of dims " + dims_text(dims));
    dcpl = chunked_plist(chunk.empty() ? default_chunk(dims, sizeof(T)) : chunk,
                         count >= kChunkThreshold, what);
  }
  return create_with(n, dims, units, fill, dcpl, what);
}

template <Element T>
Dataset Group::create_fixed_dataset(std::string_view name, const std::vector<hsize_t>& dims,
                                    std::string_view units, std::optional<T> fill) {
  const std::string n(name), path = child_path(name), what = file_name() + ":" + path;
  if (dims.empty())
    throw std::invalid_argument("h5: create_fixed_dataset " + what +
                                ": needs at least one dimension");
  PropListHandle dcpl(call("H5Pcreate", what, H5Pcreate, H5P_DATASET_CREATE));
  call("H5Pset_layout", what, H5Pset_layout, dcpl.get(), H5D_CONTIGUOUS);
  call("H5Pset_alloc_time", what, H5Pset_alloc_time, dcpl.get(), H5D_ALLOC_TIME_EARLY);
  // Filled here, slab by slab (an H5Dcreate that fills gigabytes could not be stopped).
  call("H5Pset_fill_time", what, H5Pset_fill_time, dcpl.get(), H5D_FILL_TIME_NEVER);
  call("H5Pset_obj_track_times", what, H5Pset_obj_track_times, dcpl.get(), hbool_t{0});
  Dataset ds = create_with(n, dims, units, fill, dcpl, what);
  fill_slabs(ds, dims, fill.value_or(default_fill<T>()), what);
  return ds;
}

#define DRIVEPOP_H5_INSTANTIATE(T)                                                               \
  template Dataset Group::write_scalar<T>(std::string_view, T, std::string_view);                \
  template Dataset Group::create_dataset<T>(std::string_view, const std::vector<hsize_t>&,       \
                                            std::string_view, std::optional<T>,                  \
                                            const std::vector<hsize_t>&);                        \
  template Dataset Group::create_fixed_dataset<T>(std::string_view, const std::vector<hsize_t>&, \
                                                  std::string_view, std::optional<T>);
DRIVEPOP_H5_INSTANTIATE(double)
DRIVEPOP_H5_INSTANTIATE(std::int64_t)
DRIVEPOP_H5_INSTANTIATE(std::int32_t)
DRIVEPOP_H5_INSTANTIATE(std::uint8_t)
DRIVEPOP_H5_INSTANTIATE(std::uint64_t)
#undef DRIVEPOP_H5_INSTANTIATE

}  // namespace drivepop::analysis::h5
