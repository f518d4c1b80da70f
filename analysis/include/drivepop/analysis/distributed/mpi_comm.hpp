#pragma once
// MPI_COMM_WORLD as a Comm (built only with -DDRIVEPOP_MPI=ON). MpiSession initialises MPI
// with MPI_THREAD_SERIALIZED (the sweep's serial writer stage may run on any oneTBB thread,
// one at a time) and finalises it; constructed once, in main, before any HDF5 call.

#include <memory>

#include "drivepop/analysis/distributed/comm.hpp"

namespace drivepop::analysis {

class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  Comm& world();

 private:
  std::unique_ptr<Comm> world_;
};

// The world communicator of the running session, nullptr when there is none.
Comm* mpi_world() noexcept;

// MPI_Abort(MPI_COMM_WORLD, code): ends every rank (a rank's error that the others cannot
// learn of in their collective calls).
[[noreturn]] void mpi_abort(int code);

}  // namespace drivepop::analysis
