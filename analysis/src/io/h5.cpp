#include "drivepop/analysis/io/h5.hpp"

#include <hdf5_hl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>

namespace drivepop::analysis::h5 {

// ---- errors -------------------------------------------------------------------------------

Error::Error(std::string operation, std::string object, std::string stack)
    : std::runtime_error(operation + " failed on '" + object + "': " + stack),
      operation_(std::move(operation)),
      object_(std::move(object)),
      stack_(std::move(stack)) {}

void silence_hdf5_errors() noexcept {
  // With a thread-safe HDF5 (Debian's is) the automatic printing is a per-thread setting.
  thread_local bool silenced = false;
  if (!silenced) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the one call not wrapped: it is the switch
    silenced = true;
  }
}

namespace {

std::string error_message(hid_t msg_id) {
  char buf[256] = {};
  if (H5Eget_msg(msg_id, nullptr, buf, sizeof buf) < 0) return "?";
  return buf;
}

herr_t walk_error(unsigned n, const H5E_error2_t* err, void* client) {
  auto& text = *static_cast<std::string*>(client);
  char index[16];
  std::snprintf(index, sizeof index, "#%03u ", n);
  if (!text.empty()) text += "; ";
  text += index;
  text += err->func_name ? err->func_name : "?";
  text += "(): ";
  std::string desc = err->desc ? err->desc : "";
  std::erase_if(desc, [](char c) { return c == '\n' || c == '\r'; });  // ctime() in H5F_open
  text += desc;
  text += " (" + error_message(err->maj_num) + ": " + error_message(err->min_num) + ")";
  return 0;
}

}  // namespace

std::string take_error_stack() {
  // Walking the error stack must not itself go through call(): these calls report nothing.
  hid_t stack = H5Eget_current_stack();  // copies and clears the current stack
  if (stack < 0) return "(HDF5 error stack unavailable)";
  std::string text;
  H5Ewalk2(stack, H5E_WALK_DOWNWARD, walk_error, &text);
  H5Eclose_stack(stack);
  return text.empty() ? std::string("(HDF5 reported no error stack)") : text;
}

void throw_error(std::string_view operation, std::string_view object) {
  throw Error(std::string(operation), std::string(object), take_error_stack());
}

// ---- helpers ------------------------------------------------------------------------------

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

namespace {

template <class T>
hid_t mem_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_NATIVE_UINT64;
}

template <class T>
hid_t file_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_IEEE_F64LE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_STD_I64LE;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_STD_I32LE;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_STD_U8LE;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_STD_U64LE;
}

template <class T>
T default_fill() {
  if constexpr (std::is_floating_point_v<T>)
    return std::numeric_limits<T>::quiet_NaN();
  else
    return T{0};
}

// Variable-length UTF-8 string type.
DatatypeHandle vlen_string_type(std::string_view object) {
  DatatypeHandle type(call("H5Tcopy", object, H5Tcopy, H5T_C_S1));
  call("H5Tset_size", object, H5Tset_size, type.get(), H5T_VARIABLE);
  call("H5Tset_cset", object, H5Tset_cset, type.get(), H5T_CSET_UTF8);
  return type;
}

// Link creation: intermediate groups are created, names are UTF-8.
PropListHandle link_plist(std::string_view object) {
  PropListHandle lcpl(call("H5Pcreate", object, H5Pcreate, H5P_LINK_CREATE));
  call("H5Pset_create_intermediate_group", object, H5Pset_create_intermediate_group, lcpl.get(),
       1u);
  call("H5Pset_char_encoding", object, H5Pset_char_encoding, lcpl.get(), H5T_CSET_UTF8);
  return lcpl;
}

bool deflate_available(std::string_view object) {
  return call("H5Zfilter_avail", object, H5Zfilter_avail, H5Z_FILTER_DEFLATE) > 0;
}

// Chunked dataset creation property list; shuffle + deflate when compress.
PropListHandle chunked_plist(const std::vector<hsize_t>& chunk, bool compress,
                             std::string_view object) {
  PropListHandle dcpl(call("H5Pcreate", object, H5Pcreate, H5P_DATASET_CREATE));
  call("H5Pset_chunk", object, H5Pset_chunk, dcpl.get(), static_cast<int>(chunk.size()),
       chunk.data());
  if (compress && deflate_available(object)) {
    call("H5Pset_shuffle", object, H5Pset_shuffle, dcpl.get());
    call("H5Pset_deflate", object, H5Pset_deflate, dcpl.get(), kDeflateLevel);
  } else {
    // Small unfiltered datasets: every chunk allocated at creation, so that a later parallel
    // (MPI-IO) write never has to allocate chunks, which every rank would have to join.
    call("H5Pset_alloc_time", object, H5Pset_alloc_time, dcpl.get(), H5D_ALLOC_TIME_EARLY);
  }
  return dcpl;
}

std::string dims_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(dims[i]);
  }
  return s + ")";
}

// Strips the padding of a fixed-length string.
std::string unpad(const char* data, std::size_t size, H5T_str_t pad) {
  std::string s(data, size);
  if (pad == H5T_STR_SPACEPAD) {
    s.erase(s.find_last_not_of(' ') + 1);
  } else {
    auto nul = s.find('\0');
    if (nul != std::string::npos) s.resize(nul);
  }
  return s;
}

// Reads n strings (variable- or fixed-length) from an attribute or dataset.
template <class ReadFn>
std::vector<std::string> read_string_elements(hid_t file_type_id, hid_t space_id, std::size_t n,
                                              std::string_view object, ReadFn read) {
  std::vector<std::string> out;
  out.reserve(n);
  if (call("H5Tget_class", object, H5Tget_class, file_type_id) != H5T_STRING)
    throw Error("read string", std::string(object), "the object does not hold strings");
  if (n == 0) return out;
  if (call("H5Tis_variable_str", object, H5Tis_variable_str, file_type_id) > 0) {
    DatatypeHandle mem(call("H5Tcopy", object, H5Tcopy, file_type_id));
    std::vector<char*> buf(n, nullptr);
    read(mem.get(), buf.data());
    for (char* p : buf) out.emplace_back(p ? p : "");
    call("H5Dvlen_reclaim", object, H5Dvlen_reclaim, mem.get(), space_id, H5P_DEFAULT,
         static_cast<void*>(buf.data()));
  } else {
    DatatypeHandle mem(call("H5Tcopy", object, H5Tcopy, file_type_id));
    const std::size_t size = call(
        "H5Tget_size", object,
        [](hid_t t) -> long long {
          std::size_t s = H5Tget_size(t);
          return s == 0 ? -1 : static_cast<long long>(s);
        },
        mem.get());
    const H5T_str_t pad = call("H5Tget_strpad", object, H5Tget_strpad, mem.get());
    std::vector<char> buf(n * size);
    read(mem.get(), buf.data());
    for (std::size_t i = 0; i < n; ++i) out.push_back(unpad(buf.data() + i * size, size, pad));
  }
  return out;
}

}  // namespace

// ---- Dataspace ----------------------------------------------------------------------------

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

// ---- Object -------------------------------------------------------------------------------

std::string Object::where() const {
  return file_ + ":" + path_;
}

std::string Object::child_path(std::string_view name) const {
  if (!name.empty() && name.front() == '/') return std::string(name);
  if (path_ == "/") return "/" + std::string(name);
  return path_ + "/" + std::string(name);
}

bool Object::has_attribute(std::string_view name) const {
  const std::string n(name);
  return call("H5Aexists", where() + "@" + n, H5Aexists, id(), n.c_str()) > 0;
}

namespace {

AttributeHandle recreate_attribute(const Object& obj, const std::string& name, hid_t type,
                                   hid_t space, const std::string& what) {
  if (obj.has_attribute(name)) call("H5Adelete", what, H5Adelete, obj.id(), name.c_str());
  return AttributeHandle(call("H5Acreate2", what, H5Acreate2, obj.id(), name.c_str(), type, space,
                              H5P_DEFAULT, H5P_DEFAULT));
}

}  // namespace

template <AttributeValue T>
void Object::set_attribute(std::string_view name, T value) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  Dataspace space = Dataspace::scalar();
  AttributeHandle attr = recreate_attribute(*this, n, file_type<T>(), space.id(), what);
  call("H5Awrite", what, H5Awrite, attr.get(), mem_type<T>(), static_cast<const void*>(&value));
}

void Object::set_attribute(std::string_view name, std::string_view value) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  const std::string v(value);
  DatatypeHandle type = vlen_string_type(what);
  Dataspace space = Dataspace::scalar();
  AttributeHandle attr = recreate_attribute(*this, n, type.get(), space.id(), what);
  const char* p = v.c_str();
  call("H5Awrite", what, H5Awrite, attr.get(), type.get(), static_cast<const void*>(&p));
}

template <AttributeValue T>
T Object::attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  if (call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get()) != 1)
    throw Error("read attribute", what, "the attribute is not a single value");
  T value{};
  call("H5Aread", what, H5Aread, attr.get(), mem_type<T>(), static_cast<void*>(&value));
  return value;
}

std::string Object::string_attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DatatypeHandle type(call("H5Aget_type", what, H5Aget_type, attr.get()));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  const auto npoints =
      call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get());
  if (npoints != 1) throw Error("read attribute", what, "the attribute is not a single string");
  auto values = read_string_elements(type.get(), space.get(), 1, what, [&](hid_t mem, void* buf) {
    call("H5Aread", what, H5Aread, attr.get(), mem, buf);
  });
  return values.front();
}

std::vector<std::string> Object::attribute_names() const {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5A_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  call("H5Aiterate2", where(), H5Aiterate2, id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, +collect,
       static_cast<void*>(&names));
  return names;
}

std::string Object::units() const {
  return has_attribute("units") ? string_attribute("units") : std::string();
}

void Object::set_attribute(std::string_view name, std::span<const std::int64_t> values) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  Dataspace space = Dataspace::simple({values.size()});
  AttributeHandle attr = recreate_attribute(*this, n, file_type<std::int64_t>(), space.id(), what);
  if (!values.empty())
    call("H5Awrite", what, H5Awrite, attr.get(), mem_type<std::int64_t>(),
         static_cast<const void*>(values.data()));
}

std::vector<std::int64_t> Object::int_array_attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  std::vector<std::int64_t> values(static_cast<std::size_t>(
      call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get())));
  if (!values.empty())
    call("H5Aread", what, H5Aread, attr.get(), mem_type<std::int64_t>(),
         static_cast<void*>(values.data()));
  return values;
}

template void Object::set_attribute<double>(std::string_view, double);
template void Object::set_attribute<std::int64_t>(std::string_view, std::int64_t);
template void Object::set_attribute<std::uint64_t>(std::string_view, std::uint64_t);
template double Object::attribute<double>(std::string_view) const;
template std::int64_t Object::attribute<std::int64_t>(std::string_view) const;
template std::uint64_t Object::attribute<std::uint64_t>(std::string_view) const;

// ---- Dataset ------------------------------------------------------------------------------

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

namespace {
std::atomic<void (*)()> g_io_hook{nullptr};
}  // namespace

void set_io_hook(void (*hook)()) noexcept {
  g_io_hook.store(hook);
}

void io_hook_point() {
  if (auto* hook = g_io_hook.load()) hook();
}

namespace {
thread_local const std::function<bool()>* t_cancelled = nullptr;
}  // namespace

CancelScope::CancelScope(std::function<bool()> cancelled)
    : cancelled_(std::move(cancelled)), outer_(t_cancelled) {
  t_cancelled = &cancelled_;
}

CancelScope::~CancelScope() {
  t_cancelled = outer_;
}

void cancel_point(std::string_view what) {
  if (t_cancelled && *t_cancelled && (*t_cancelled)()) throw Cancelled(std::string(what));
}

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

// ---- Group --------------------------------------------------------------------------------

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
  template Array<T> Dataset::read<T>() const;                                                    \
  template std::vector<T> Dataset::read_slab<T>(const std::vector<hsize_t>&,                     \
                                                const std::vector<hsize_t>&) const;              \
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

// ---- File ---------------------------------------------------------------------------------

File File::create(const std::string& path) {
  FileHandle f(
      call("H5Fcreate", path, H5Fcreate, path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  return File(std::move(f), path);
}

namespace {

std::atomic<FileAccessHook> g_file_access_hook{nullptr};

}  // namespace

void set_file_access_hook(FileAccessHook hook) noexcept {
  g_file_access_hook.store(hook);
}

File File::open(const std::string& path, Access access) {
  const unsigned flags = access == Access::read_only ? H5F_ACC_RDONLY : H5F_ACC_RDWR;
  const FileAccessHook hook = g_file_access_hook.load();
  PropListHandle fapl = hook ? hook(path, access) : PropListHandle{};
  FileHandle f(
      call("H5Fopen", path, H5Fopen, path.c_str(), flags, fapl ? fapl.get() : H5P_DEFAULT));
  return File(std::move(f), path);
}

File File::open_parallel(const std::string& path, const void* mpi_comm) {
#ifdef DRIVEPOP_MPI
  PropListHandle fapl(call("H5Pcreate", path, H5Pcreate, H5P_FILE_ACCESS));
  call("H5Pset_fapl_mpio", path, H5Pset_fapl_mpio, fapl.get(),
       *static_cast<const MPI_Comm*>(mpi_comm), MPI_INFO_NULL);
  FileHandle f(call("H5Fopen", path, H5Fopen, path.c_str(), H5F_ACC_RDWR, fapl.get()));
  return File(std::move(f), path);
#else
  (void)mpi_comm;
  throw std::logic_error("h5::File::open_parallel('" + path +
                         "'): this drivepop is built without MPI (-DDRIVEPOP_MPI=ON)");
#endif
}

Group File::root() const {
  GroupHandle g(call("H5Gopen2", path_ + ":/", H5Gopen2, id(), "/", H5P_DEFAULT));
  return Group(std::move(g), path_, "/");
}

void File::flush() {
  io_hook_point();
  call("H5Fflush", path_, H5Fflush, id(), H5F_SCOPE_GLOBAL);
  io_hook_point();
}

void File::sync() {
  flush();
  PropListHandle fapl(call("H5Fget_access_plist", path_, H5Fget_access_plist, id()));
  const hid_t driver = call("H5Pget_driver", path_, H5Pget_driver, fapl.get());
  if (driver != H5FD_SEC2 && driver != H5FD_LOG) return;  // MPI-IO: its flush syncs
  void* handle = nullptr;
  call("H5Fget_vfd_handle", path_, H5Fget_vfd_handle, id(), H5P_DEFAULT, &handle);
  if (::fsync(*static_cast<int*>(handle)) != 0) throw Error("fsync", path_, std::strerror(errno));
}

}  // namespace drivepop::analysis::h5
