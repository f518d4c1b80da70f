#pragma once
// Private to analysis/src/io: what the rooms of the HDF5 layer (h5_*.cpp) share: the memory and
// file types of the element types, default fill values, the string type, the link and
// dataset-creation property lists, shape text and the reading of strings.

#include <algorithm>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"

namespace drivepop::analysis::h5 {

template <class T>
inline hid_t mem_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_NATIVE_UINT64;
}

template <class T>
inline hid_t file_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_IEEE_F64LE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_STD_I64LE;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_STD_I32LE;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_STD_U8LE;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_STD_U64LE;
}

template <class T>
inline T default_fill() {
  if constexpr (std::is_floating_point_v<T>)
    return std::numeric_limits<T>::quiet_NaN();
  else
    return T{0};
}

// Variable-length UTF-8 string type.
inline DatatypeHandle vlen_string_type(std::string_view object) {
  DatatypeHandle type(call("H5Tcopy", object, H5Tcopy, H5T_C_S1));
  call("H5Tset_size", object, H5Tset_size, type.get(), H5T_VARIABLE);
  call("H5Tset_cset", object, H5Tset_cset, type.get(), H5T_CSET_UTF8);
  return type;
}

// Link creation: intermediate groups are created, names are UTF-8.
inline PropListHandle link_plist(std::string_view object) {
  PropListHandle lcpl(call("H5Pcreate", object, H5Pcreate, H5P_LINK_CREATE));
  call("H5Pset_create_intermediate_group", object, H5Pset_create_intermediate_group, lcpl.get(),
       1u);
  call("H5Pset_char_encoding", object, H5Pset_char_encoding, lcpl.get(), H5T_CSET_UTF8);
  return lcpl;
}

inline bool deflate_available(std::string_view object) {
  return call("H5Zfilter_avail", object, H5Zfilter_avail, H5Z_FILTER_DEFLATE) > 0;
}

// Chunked dataset creation property list; shuffle + deflate when compress.
inline PropListHandle chunked_plist(const std::vector<hsize_t>& chunk, bool compress,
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

inline std::string dims_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(dims[i]);
  }
  return s + ")";
}

// Strips the padding of a fixed-length string.
inline std::string unpad(const char* data, std::size_t size, H5T_str_t pad) {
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
inline std::vector<std::string> read_string_elements(hid_t file_type_id, hid_t space_id,
                                                     std::size_t n, std::string_view object,
                                                     ReadFn read) {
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

}  // namespace drivepop::analysis::h5
