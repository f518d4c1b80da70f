// Files: creating, opening (serial or MPI-IO), flushing and syncing to the device.
#include "drivepop/analysis/io/h5.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace drivepop::analysis::h5 {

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
