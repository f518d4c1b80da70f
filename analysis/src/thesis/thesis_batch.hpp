#pragma once
// Searches in lockstep: clients (one thread each, e.g. the ten subjects of Phase 2) ask for Monte
// Carlo means one request at a time; the batcher waits until every client still running has
// asked (or ended), then runs all their requests together, one RunBatch per McOptions (full
// SIMD lanes: monte_carlo's batch form), and wakes them with their means. A run's bits never
// depend on its batch, so each client gets the bits its own monte_carlo call would give.
//
// Between batches at most `tokens` clients compute (the oneTBB thread limit, so that --threads
// holds for the searches' own work too); a client gives its token back while it waits. The
// batch runs on the thread of the last client to ask, under the batcher's lock (every other
// client is waiting then). No oneTBB task ever blocks: the clients are std::threads.
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <vector>

#include "drivepop/analysis/thesis/thesis.hpp"

namespace drivepop::analysis::thesis::detail {

class McBatcher {
 public:
  McBatcher(const engine::Vehicle& vehicle, const engine::Environment& env, std::size_t clients,
            std::size_t tokens);
  McBatcher(const McBatcher&) = delete;
  McBatcher& operator=(const McBatcher&) = delete;

  // The means of q under opt (which must outlive the call): blocks until the batch that holds
  // q has run; rethrows what that batch threw. Called by a client holding its token.
  McMeans run(const McOptions& opt, const McRequest& q);

  // A client's life: takes a token, runs body, ends (also when body throws, whose exception is
  // returned, not thrown).
  std::exception_ptr client(const std::function<void()>& body);

  // Batches run and runs in them (for the report of the lanes filled).
  std::size_t batches() const { return batches_; }
  std::size_t requests() const { return requests_; }

 private:
  struct Pending {
    const McOptions* opt;
    const McRequest* request;
    McMeans means{};
    std::exception_ptr error;
    bool done = false;
  };
  void acquire(std::unique_lock<std::mutex>& lock);
  void release();
  void flush_if_complete();  // under the lock

  const engine::Vehicle& vehicle_;
  const engine::Environment& env_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::size_t active_, tokens_;
  std::vector<Pending*> pending_;
  std::size_t batches_ = 0, requests_ = 0;
};

// Runs clients[i]() on clients.size() threads through one batcher (clients[i] receives the
// batcher's run as its Monte Carlo), and rethrows the exception of the first client (by index)
// that threw, after every thread has ended.
using McFunction = std::function<McMeans(const McOptions&, const McRequest&)>;
void run_in_lockstep(const engine::Vehicle& vehicle, const engine::Environment& env,
                     const std::vector<std::function<void(const McFunction&)>>& clients);

}  // namespace drivepop::analysis::thesis::detail
