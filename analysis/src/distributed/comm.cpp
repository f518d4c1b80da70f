#include "drivepop/analysis/distributed/comm.hpp"

namespace drivepop::analysis {
namespace {

class SerialComm final : public Comm {
 public:
  int rank() const noexcept override { return 0; }
  int size() const noexcept override { return 1; }
  void barrier() override {}
  std::uint64_t max(std::uint64_t v) override { return v; }
  std::uint64_t sum(std::uint64_t v) override { return v; }
  bool any(bool v) override { return v; }
  void broadcast(std::vector<unsigned char>&, int) override {}
  const void* native() const noexcept override { return nullptr; }
};

}  // namespace

std::string Comm::broadcast_string(std::string s, int root) {
  std::vector<unsigned char> b(s.begin(), s.end());
  broadcast(b, root);
  return std::string(b.begin(), b.end());
}

Comm& serial_comm() {
  static SerialComm c;
  return c;
}

}  // namespace drivepop::analysis
