#pragma once
// The one thin HDF5 layer of drivepop (HDF5 1.10 C API).
//
// * Every HDF5 C call goes through h5::call() (or h5::check() on a result already in hand): a
//   negative status or identifier becomes an h5::Error whose message names the operation, the
//   object (file:path) and carries HDF5's own error stack, walked with H5Ewalk2. HDF5's
//   automatic printing of errors to stderr is switched off (H5Eset_auto2) in every thread that
//   calls through this layer, so a library failure prints nothing: the exception says it all.
// * RAII: every identifier is owned by a Handle whose destructor calls the matching H5*close.
// * Datasets are written in one call (write) or in two steps for sweeps and, later, parallel
//   HDF5: create_dataset() makes a fixed-shape chunked dataset pre-filled with a fill value
//   (NaN for floating point), and Dataset::write_slab() writes one hyperslab of it.
//
// Storage rule (kChunkThreshold): a dataset of at least 4096 elements is stored chunked with
// the shuffle filter and deflate level 4; a smaller one is stored contiguous. Datasets made by
// create_dataset() are always chunked (so the unwritten parts cost nothing) and compressed from
// the same threshold on. Chunk shapes: see default_chunk().
//
// Strings (dataset elements and attributes) are variable-length, UTF-8, null-terminated: h5py
// reads string attributes as str, MATLAB's h5readatt as char, h5read as a cell array of char.
// Readers accept fixed-length strings as well (as MATLAB and other tools write them).
//
// Dimension scales (H5DS of hdf5_hl; netCDF-4's model, read by h5py, h5netcdf and xarray): a
// 1-D dataset made a scale by Dataset::make_scale() names a dimension and holds its coordinate
// values; Dataset::attach_scale() ties one axis of another dataset to it.
//
// Fixed storage (create_fixed_dataset(), for files that are checkpointed while written, see
// docs/guide/distributed.md "Crash consistency"): contiguous, unfiltered, allocated and filled at
// creation (the fill written slab by slab, so that a stop can be honoured), no object times; a
// later write_slab() of such a dataset writes raw bytes at a fixed file address and changes no HDF5
// metadata.
//
// Test seams, unset in the shipped program (set by tests, and by the test-only drivepop of
// tests/app/testing_seams.cpp): set_io_hook() (a function called at every dataset write, flush
// and verified block: the kill tests slow the write path with it) and set_file_access_hook()
// (the access property list a file is opened with: the crash tests log every write).
//
// Not thread-safe: use one HDF5 object from one thread at a time (a sweep funnels its rows to
// one writer). Libraries throw; only app/ turns errors into exit codes.

#include <hdf5.h>

#include <concepts>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace drivepop::analysis::h5 {

// ---- errors -------------------------------------------------------------------------------

// An HDF5 call failed. what() = "<operation> failed on '<object>': <HDF5 error stack>", one
// line; the parts are also available separately.
class Error : public std::runtime_error {
 public:
  Error(std::string operation, std::string object, std::string stack);
  const std::string& operation() const noexcept { return operation_; }
  const std::string& object() const noexcept { return object_; }
  // HDF5's error stack, innermost cause last: "#000 H5Fopen(): unable to open file (File
  // accessibility: Unable to open file); #001 ...".
  const std::string& stack() const noexcept { return stack_; }
  // "<operation> failed on '<object>'", without the stack: for a one-line message to a user.
  std::string brief() const { return operation_ + " failed on '" + object_ + "'"; }

 private:
  std::string operation_;
  std::string object_;
  std::string stack_;
};

// Switches off HDF5's automatic error printing for the calling thread (idempotent, cheap after
// the first call of a thread). call() does it before every HDF5 call.
void silence_hdf5_errors() noexcept;

// Takes HDF5's current error stack of the calling thread as text and clears it.
std::string take_error_stack();

// Throws h5::Error for a failed operation on object, with the current HDF5 error stack.
[[noreturn]] void throw_error(std::string_view operation, std::string_view object);

// The wrapper for results in hand: a negative herr_t / hid_t / htri_t / hssize_t throws.
template <class T>
T check(T result, std::string_view operation, std::string_view object) {
  if (result < 0) throw_error(operation, object);
  return result;
}

// The wrapper for every HDF5 call: silences HDF5's printing, calls fn(args...), checks it.
//   hid_t f = h5::call("H5Fopen", path, H5Fopen, path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
template <class Fn, class... Args>
auto call(std::string_view operation, std::string_view object, Fn&& fn, Args&&... args) {
  silence_hdf5_errors();
  return check(std::forward<Fn>(fn)(std::forward<Args>(args)...), operation, object);
}

// ---- RAII handles -------------------------------------------------------------------------

// Owns one HDF5 identifier and closes it with Close. Move-only. A failed close in the
// destructor cannot throw: it clears HDF5's error stack and is otherwise ignored; use close()
// where the failure matters (files).
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) noexcept : id_(id) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  ~Handle() { reset(); }

  hid_t get() const noexcept { return id_; }
  bool valid() const noexcept { return id_ >= 0; }
  explicit operator bool() const noexcept { return valid(); }
  hid_t release() noexcept { return std::exchange(id_, H5I_INVALID_HID); }
  void reset() noexcept {
    silence_hdf5_errors();
    if (id_ >= 0 && Close(id_) < 0) H5Eclear2(H5E_DEFAULT);
    id_ = H5I_INVALID_HID;
  }
  // Closes now and throws h5::Error if HDF5 refuses.
  void close(std::string_view object) {
    if (id_ < 0) return;
    hid_t id = std::exchange(id_, H5I_INVALID_HID);
    call(close_name(), object, Close, id);
  }
  static constexpr std::string_view close_name() noexcept {
    if constexpr (std::is_same_v<Handle, Handle<H5Fclose>>) return "H5Fclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Gclose>>) return "H5Gclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Dclose>>) return "H5Dclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Sclose>>) return "H5Sclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Aclose>>) return "H5Aclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Pclose>>) return "H5Pclose";
    if constexpr (std::is_same_v<Handle, Handle<H5Tclose>>) return "H5Tclose";
    return "H5close";
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using FileHandle = Handle<H5Fclose>;
using GroupHandle = Handle<H5Gclose>;
using DatasetHandle = Handle<H5Dclose>;
using DataspaceHandle = Handle<H5Sclose>;
using AttributeHandle = Handle<H5Aclose>;
using PropListHandle = Handle<H5Pclose>;
using DatatypeHandle = Handle<H5Tclose>;

// Parallel HDF5 1.10 refuses independent writes through filters: while collective writes are
// on (set by the one thread that does a rank's I/O), every H5Dwrite of this layer uses
// H5FD_MPIO_COLLECTIVE, and every rank must make the same write calls in the same order
// (Dataset::write_nothing() for a rank without data). Off by default.
void set_collective_writes(bool on) noexcept;
bool collective_writes() noexcept;

// Test seam: hook() is called after every dataset write (whole or slab), before and after
// every flush and after each block verify_blocks has checked (a test that sleeps there makes a
// kill land inside the write path, a signal inside a resume's verification); nullptr, the
// default, calls nothing. io_hook_point() is where it is called.
void set_io_hook(void (*hook)()) noexcept;
void io_hook_point();

// Cancellation of long I/O (the fill of fixed storage at creation, a pass over a file's blocks):
// while a CancelScope lives on a thread, cancel_point() on that thread throws Cancelled once the
// scope's predicate returns true. Without a scope cancel_point() never throws. Cancelled is not
// an h5::Error: nothing failed, the caller asked to stop.
struct Cancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};
class CancelScope {
 public:
  explicit CancelScope(std::function<bool()> cancelled);
  ~CancelScope();
  CancelScope(const CancelScope&) = delete;
  CancelScope& operator=(const CancelScope&) = delete;

 private:
  std::function<bool()> cancelled_;
  const std::function<bool()>* outer_;
};
// Throws Cancelled("<what>") when the innermost CancelScope of this thread says to stop.
void cancel_point(std::string_view what);

// ---- element types ------------------------------------------------------------------------

// Numeric element types of datasets. Stored little-endian: double as IEEE F64LE, integers as
// STD_{I,U}{8,32,64}LE. Bools are stored as uint8 (0/1).
template <class T>
concept Element =
    std::same_as<T, double> || std::same_as<T, std::int64_t> || std::same_as<T, std::int32_t> ||
    std::same_as<T, std::uint8_t> || std::same_as<T, std::uint64_t>;

// Attribute value types (strings as std::string / std::string_view).
template <class T>
concept AttributeValue =
    std::same_as<T, double> || std::same_as<T, std::int64_t> || std::same_as<T, std::uint64_t>;

// A dataset read back: row-major (C order) data and its shape (empty dims = scalar).
template <class T>
struct Array {
  std::vector<T> data;
  std::vector<hsize_t> dims;
};

inline constexpr hsize_t kChunkThreshold = 4096;        // elements: chunk + compress from here
inline constexpr unsigned kDeflateLevel = 4;            // gzip level of compressed datasets
inline constexpr hsize_t kChunkTargetBytes = 1u << 18;  // 256 KiB: chunk size aimed at

// Chunk shape for a dataset of shape dims with elements of elem_size bytes: start from the
// whole dataset and halve its largest dimension (the leading one on ties) until a chunk holds
// at most kChunkTargetBytes. Every chunk dimension is >= 1. dims must not contain a zero.
std::vector<hsize_t> default_chunk(const std::vector<hsize_t>& dims, std::size_t elem_size);

// Number of elements of a shape (1 for a scalar, empty dims).
hsize_t element_count(const std::vector<hsize_t>& dims) noexcept;

// ---- objects ------------------------------------------------------------------------------

class Dataspace {
 public:
  static Dataspace scalar();
  static Dataspace simple(const std::vector<hsize_t>& dims);
  explicit Dataspace(DataspaceHandle handle) : handle_(std::move(handle)) {}
  hid_t id() const noexcept { return handle_.get(); }
  std::vector<hsize_t> dims() const;

 private:
  DataspaceHandle handle_;
};

// Something that carries attributes: the root group, a group or a dataset.
class Object {
 public:
  virtual ~Object() = default;
  virtual hid_t id() const noexcept = 0;
  const std::string& file_name() const noexcept { return file_; }
  const std::string& path() const noexcept { return path_; }  // "/runs/sdlp"
  std::string where() const;                                  // "out.h5:/runs/sdlp"

  bool has_attribute(std::string_view name) const;
  // Creates or replaces a scalar attribute.
  template <AttributeValue T>
  void set_attribute(std::string_view name, T value);
  void set_attribute(std::string_view name, std::string_view value);
  void set_attribute(std::string_view name, const char* value) {
    set_attribute(name, std::string_view(value));
  }
  void set_attribute(std::string_view name, const std::string& value) {
    set_attribute(name, std::string_view(value));
  }
  // Reads a scalar attribute, converting numbers (HDF5 conversion), e.g. an int64 as double.
  template <AttributeValue T>
  T attribute(std::string_view name) const;
  // A 1-D int64 attribute (e.g. a grid shape) and its reading back.
  void set_attribute(std::string_view name, std::span<const std::int64_t> values);
  std::vector<std::int64_t> int_array_attribute(std::string_view name) const;
  std::string string_attribute(std::string_view name) const;
  std::vector<std::string> attribute_names() const;
  // The `units` attribute, or "" when the object has none.
  std::string units() const;

 protected:
  Object(std::string file, std::string path) : file_(std::move(file)), path_(std::move(path)) {}
  Object(Object&&) = default;
  Object& operator=(Object&&) = default;
  std::string child_path(std::string_view name) const;

 private:
  std::string file_;
  std::string path_;
};

class Dataset final : public Object {
 public:
  Dataset(DatasetHandle handle, std::string file, std::string path)
      : Object(std::move(file), std::move(path)), handle_(std::move(handle)) {}
  hid_t id() const noexcept override { return handle_.get(); }

  std::vector<hsize_t> dims() const;
  hsize_t size() const { return element_count(dims()); }
  // The dataset creation property list (layout, chunk, filters), e.g. for H5Pget_layout.
  PropListHandle creation_plist() const;
  bool is_chunked() const;
  bool has_filter(H5Z_filter_t filter) const;  // e.g. H5Z_FILTER_DEFLATE, H5Z_FILTER_SHUFFLE
  bool is_string() const;
  // A contiguous dataset's raw data in the file: byte offset and size (size 0 when it has no
  // storage yet; std::logic_error for a chunked or compact dataset).
  std::pair<haddr_t, hsize_t> raw_extent() const;

  template <Element T>
  Array<T> read() const;
  // Reads the hyperslab [offset, offset + count) (row-major) of the dataset.
  template <Element T>
  std::vector<T> read_slab(const std::vector<hsize_t>& offset,
                           const std::vector<hsize_t>& count) const;
  std::vector<std::string> read_strings() const;
  // The hyperslab's elements as little-endian bytes of the dataset's own type (an integer or
  // floating-point dataset; std::invalid_argument for another class), row-major: what a
  // checksum of the values as stored is computed over, independent of the host's byte order.
  std::vector<unsigned char> read_slab_le_bytes(const std::vector<hsize_t>& offset,
                                                const std::vector<hsize_t>& count) const;

  // ---- dimension scales (H5DS) ----
  // Makes this 1-D dataset the dimension scale (coordinate variable) of dimension `name`.
  void make_scale(std::string_view name);
  bool is_scale() const;
  // Attaches the dimension scale `scale` to axis `axis` of this dataset; the scale's length
  // must equal that axis's extent (std::invalid_argument otherwise). Idempotent.
  void attach_scale(const Dataset& scale, unsigned axis);
  bool is_attached(const Dataset& scale, unsigned axis) const;
  // The name of the scale attached to each axis ("" for an axis without one).
  std::vector<std::string> dimension_names() const;

  // Writes data (row-major, size = product of count) into the hyperslab [offset, offset +
  // count) of the dataset. The second step after Group::create_dataset(); each writer (thread
  // or, later, MPI rank) writes its own slab.
  void write_slab(std::span<const double> data, const std::vector<hsize_t>& offset,
                  const std::vector<hsize_t>& count);
  void write_slab(std::span<const std::int64_t> data, const std::vector<hsize_t>& offset,
                  const std::vector<hsize_t>& count);
  void write_slab(std::span<const std::int32_t> data, const std::vector<hsize_t>& offset,
                  const std::vector<hsize_t>& count);
  void write_slab(std::span<const std::uint8_t> data, const std::vector<hsize_t>& offset,
                  const std::vector<hsize_t>& count);
  void write_slab(std::span<const std::uint64_t> data, const std::vector<hsize_t>& offset,
                  const std::vector<hsize_t>& count);

  // Writes values[i] at the 1-D positions index[i] (one call, e.g. a set of flags).
  void write_elements(std::span<const std::uint8_t> values, std::span<const hsize_t> index);
  // Takes part in a collective write with nothing of its own (parallel HDF5: a rank with no
  // slab for this call); a no-op without collective writes.
  void write_nothing();

  void close() { handle_.close(where()); }

 private:
  template <Element T>
  void write_slab_impl(std::span<const T> data, const std::vector<hsize_t>& offset,
                       const std::vector<hsize_t>& count);
  DatasetHandle handle_;
};

class Group final : public Object {
 public:
  Group(GroupHandle handle, std::string file, std::string path)
      : Object(std::move(file), std::move(path)), handle_(std::move(handle)) {}
  hid_t id() const noexcept override { return handle_.get(); }

  // Names are relative to this group and may be nested ("history/3"); creating a nested
  // object creates the missing intermediate groups.
  Group create_group(std::string_view name);
  Group open_group(std::string_view name) const;
  // A second name `name` for this group's member `existing` (a hard link: one object, stored
  // once, reachable by both names).
  void link(std::string_view existing, std::string_view name);
  Group require_group(std::string_view name);  // open, or create when missing
  Dataset open_dataset(std::string_view name) const;
  bool exists(std::string_view name) const;  // each component of a nested name must exist
  bool is_group(std::string_view name) const;
  // Names of the links in this group, in name order.
  std::vector<std::string> children() const;

  // Writes a whole dataset; dims default to {data.size()}; product(dims) must equal
  // data.size(). Adds a `units` attribute when units is not empty. Throws h5::Error if the
  // name exists already. Storage: see kChunkThreshold.
  Dataset write(std::string_view name, std::span<const double> data,
                const std::vector<hsize_t>& dims = {}, std::string_view units = {});
  Dataset write(std::string_view name, std::span<const std::int64_t> data,
                const std::vector<hsize_t>& dims = {}, std::string_view units = {});
  Dataset write(std::string_view name, std::span<const std::int32_t> data,
                const std::vector<hsize_t>& dims = {}, std::string_view units = {});
  Dataset write(std::string_view name, std::span<const std::uint8_t> data,
                const std::vector<hsize_t>& dims = {}, std::string_view units = {});
  Dataset write(std::string_view name, std::span<const std::uint64_t> data,
                const std::vector<hsize_t>& dims = {}, std::string_view units = {});
  // A scalar (rank 0) dataset.
  template <Element T>
  Dataset write_scalar(std::string_view name, T value, std::string_view units = {});
  // A dimension scale of plain indices: int64 0..n-1 named `name`, made a scale of that name,
  // with a `description` attribute (the coordinate of an axis that has no values of its own).
  Dataset write_index_scale(std::string_view name, std::size_t n, std::string_view description);
  // A 1-D dataset of variable-length UTF-8 strings, shape (values.size()).
  Dataset write_strings(std::string_view name, const std::vector<std::string>& values,
                        std::string_view units = {});

  // Step 1 of slab writing: a fixed-shape chunked dataset filled with fill (default: NaN for
  // double, 0 for integers), compressed from kChunkThreshold elements on. chunk = {} picks
  // default_chunk(). A shape with a zero extent is stored contiguous (nothing to write).
  template <Element T>
  Dataset create_dataset(std::string_view name, const std::vector<hsize_t>& dims,
                         std::string_view units = {}, std::optional<T> fill = std::nullopt,
                         const std::vector<hsize_t>& chunk = {});
  // A dataset of fixed storage (see the top of this header): contiguous, unfiltered, allocated
  // at creation (H5D_ALLOC_TIME_EARLY) and filled with fill (default as above) in slabs of
  // about 8 MiB, a cancel_point() before each, object times not tracked. Its slab writes touch raw
  // data only.
  template <Element T>
  Dataset create_fixed_dataset(std::string_view name, const std::vector<hsize_t>& dims,
                               std::string_view units = {}, std::optional<T> fill = std::nullopt);

  template <Element T>
  Array<T> read(std::string_view name) const {
    return open_dataset(name).read<T>();
  }
  std::vector<std::string> read_strings(std::string_view name) const {
    return open_dataset(name).read_strings();
  }

 private:
  template <Element T>
  Dataset write_impl(std::string_view name, std::span<const T> data, std::vector<hsize_t> dims,
                     std::string_view units);
  template <Element T>
  Dataset create_with(const std::string& name, const std::vector<hsize_t>& dims,
                      std::string_view units, std::optional<T> fill, const PropListHandle& dcpl,
                      const std::string& what);
  GroupHandle handle_;
};

enum class Access { read_only, read_write };

// Test seam: File::open opens path with the file access property list hook(path, access)
// returns (an invalid handle: the default list); nullptr, the default, is no hook.
using FileAccessHook = PropListHandle (*)(const std::string& path, Access access);
void set_file_access_hook(FileAccessHook hook) noexcept;

class File {
 public:
  // Creates path, truncating an existing file.
  static File create(const std::string& path);
  // Opens an existing HDF5 file; a missing or non-HDF5 file throws h5::Error.
  static File open(const std::string& path, Access access = Access::read_only);
  // Parallel HDF5 (a build with DRIVEPOP_MPI and HDF5's MPI-IO driver): opens an existing
  // file read-write on every rank of *mpi_comm (a pointer to an MPI_Comm); collective. Throws
  // std::logic_error in a build without it.
  static File open_parallel(const std::string& path, const void* mpi_comm);

  hid_t id() const noexcept { return handle_.get(); }
  const std::string& path() const noexcept { return path_; }
  Group root() const;
  // Flushes HDF5's buffers of the whole file to disk (H5Fflush, global scope).
  void flush();
  // flush(), then fsync(2) of the file (serial driver; the MPI-IO driver's flush syncs
  // already): what was written before is on the storage device, not only in the page cache.
  void sync();
  // Closes the file now (throws on failure); objects still open keep it alive in HDF5 until
  // they are closed too (default "weak" close degree).
  void close() { handle_.close(path_); }
  bool is_open() const noexcept { return handle_.valid(); }

 private:
  File(FileHandle handle, std::string path) : handle_(std::move(handle)), path_(std::move(path)) {}
  FileHandle handle_;
  std::string path_;
};

}  // namespace drivepop::analysis::h5
