#pragma once
// The few collective operations a distributed sweep needs (docs/guide/distributed.md), behind an
// interface so that the default build has no MPI at all: serial_comm() is one rank; with
// -DDRIVEPOP_MPI=ON, MpiSession (mpi_comm.hpp) provides MPI_COMM_WORLD. Every call is
// collective: all ranks make the same calls in the same order, from one thread at a time.

#include <cstdint>
#include <string>
#include <vector>

namespace drivepop::analysis {

class Comm {
 public:
  virtual ~Comm() = default;
  virtual int rank() const noexcept = 0;
  virtual int size() const noexcept = 0;
  virtual void barrier() = 0;
  virtual std::uint64_t max(std::uint64_t value) = 0;
  virtual std::uint64_t sum(std::uint64_t value) = 0;
  virtual bool any(bool value) = 0;
  // Root's bytes to every rank (resized on the others).
  virtual void broadcast(std::vector<unsigned char>& bytes, int root) = 0;
  // The MPI communicator (a pointer to MPI_Comm) for parallel HDF5; nullptr when serial.
  virtual const void* native() const noexcept = 0;
  bool distributed() const noexcept { return size() > 1 || native() != nullptr; }

  std::string broadcast_string(std::string s, int root);
};

// One rank, no MPI: every collective is the identity.
Comm& serial_comm();

}  // namespace drivepop::analysis
