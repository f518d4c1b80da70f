#include "drivepop/analysis/distributed/mpi_comm.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

#ifdef DRIVEPOP_MPI
#include <mpi.h>

namespace drivepop::analysis {
namespace {

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string(what) + " failed");
}

class MpiComm final : public Comm {
 public:
  MpiComm() : comm_(MPI_COMM_WORLD) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  int rank() const noexcept override { return rank_; }
  int size() const noexcept override { return size_; }
  void barrier() override { check(MPI_Barrier(comm_), "MPI_Barrier"); }
  std::uint64_t max(std::uint64_t v) override {
    std::uint64_t out = 0;
    check(MPI_Allreduce(&v, &out, 1, MPI_UINT64_T, MPI_MAX, comm_), "MPI_Allreduce");
    return out;
  }
  std::uint64_t sum(std::uint64_t v) override {
    std::uint64_t out = 0;
    check(MPI_Allreduce(&v, &out, 1, MPI_UINT64_T, MPI_SUM, comm_), "MPI_Allreduce");
    return out;
  }
  bool any(bool v) override {
    int in = v ? 1 : 0, out = 0;
    check(MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_), "MPI_Allreduce");
    return out != 0;
  }
  void broadcast(std::vector<unsigned char>& bytes, int root) override {
    auto n = static_cast<unsigned long long>(bytes.size());
    check(MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, comm_), "MPI_Bcast");
    bytes.resize(n);
    if (n > 0)
      check(MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_UNSIGNED_CHAR, root, comm_),
            "MPI_Bcast");
  }
  const void* native() const noexcept override { return &comm_; }

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

Comm* g_world = nullptr;

}  // namespace

MpiSession::MpiSession(int* argc, char*** argv) {
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
  if (provided < MPI_THREAD_SERIALIZED)
    throw std::runtime_error("MPI does not provide MPI_THREAD_SERIALIZED");
  world_ = std::make_unique<MpiComm>();
  g_world = world_.get();
}

MpiSession::~MpiSession() {
  g_world = nullptr;
  world_.reset();
  MPI_Finalize();
}

Comm& MpiSession::world() {
  return *world_;
}

Comm* mpi_world() noexcept {
  return g_world;
}

void mpi_abort(int code) {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();
}

}  // namespace drivepop::analysis
#else  // the default build: no MPI

namespace drivepop::analysis {

MpiSession::MpiSession(int*, char***) {
  throw std::logic_error("this drivepop is built without MPI (-DDRIVEPOP_MPI=ON)");
}
MpiSession::~MpiSession() = default;
Comm& MpiSession::world() {
  return serial_comm();
}
Comm* mpi_world() noexcept {
  return nullptr;
}
void mpi_abort(int) {
  std::abort();
}

}  // namespace drivepop::analysis
#endif
