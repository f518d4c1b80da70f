// The lockstep batcher of the thesis's searches (thesis_batch.hpp).
#include "thesis_batch.hpp"

#include <algorithm>
#include <thread>

#include <tbb/global_control.h>

namespace drivepop::analysis::thesis::detail {

McBatcher::McBatcher(const engine::Vehicle& vehicle, const engine::Environment& env,
                     std::size_t clients, std::size_t tokens)
    : vehicle_(vehicle), env_(env), active_(clients), tokens_(std::max<std::size_t>(tokens, 1)) {}

void McBatcher::acquire(std::unique_lock<std::mutex>& lock) {
  cv_.wait(lock, [this] { return tokens_ > 0; });
  --tokens_;
}

void McBatcher::release() {
  ++tokens_;
  cv_.notify_all();
}

void McBatcher::flush_if_complete() {
  if (active_ == 0 || pending_.size() != active_) return;
  std::vector<Pending*> all;
  all.swap(pending_);
  // One batch per McOptions (a RunBatch has one set of simulation options), in the order of
  // the requests' arrival: the order changes no bit.
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i]->done) continue;
    const McOptions* opt = all[i]->opt;
    std::vector<Pending*> group;
    std::vector<McRequest> requests;
    for (std::size_t j = i; j < all.size(); ++j)
      if (!all[j]->done && all[j]->opt == opt) {
        group.push_back(all[j]);
        requests.push_back(*all[j]->request);
        all[j]->done = true;
      }
    try {
      const std::vector<McMeans> means = monte_carlo(vehicle_, env_, *opt, requests);
      for (std::size_t k = 0; k < group.size(); ++k) group[k]->means = means[k];
    } catch (...) {
      for (Pending* p : group) p->error = std::current_exception();
    }
    ++batches_;
    requests_ += group.size();
  }
  cv_.notify_all();
}

McMeans McBatcher::run(const McOptions& opt, const McRequest& q) {
  Pending p{&opt, &q, {}, {}, false};
  std::unique_lock<std::mutex> lock(mutex_);
  pending_.push_back(&p);
  release();
  flush_if_complete();
  cv_.wait(lock, [&p] { return p.done; });
  acquire(lock);
  if (p.error) std::rethrow_exception(p.error);
  return p.means;
}

std::exception_ptr McBatcher::client(const std::function<void()>& body) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    acquire(lock);
  }
  std::exception_ptr error;
  try {
    body();
  } catch (...) {
    error = std::current_exception();
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  --active_;
  release();
  flush_if_complete();
  return error;
}

void run_in_lockstep(const engine::Vehicle& vehicle, const engine::Environment& env,
                     const std::vector<std::function<void(const McFunction&)>>& clients) {
  const std::size_t n = clients.size();
  McBatcher batcher(
      vehicle, env, n,
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  const McFunction mc = [&batcher](const McOptions& o, const McRequest& q) {
    return batcher.run(o, q);
  };
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  threads.reserve(n);
  std::size_t started = 0;
  std::exception_ptr spawn_error;
  try {
    for (; started < n; ++started)
      threads.emplace_back(
          [&, i = started] { errors[i] = batcher.client([&] { clients[i](mc); }); });
  } catch (...) {
    spawn_error = std::current_exception();
  }
  // Clients without a thread end at once (so that the others' batches do not wait for them).
  for (std::size_t i = started; i < n; ++i)
    errors[i] = batcher.client([&] { std::rethrow_exception(spawn_error); });
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace drivepop::analysis::thesis::detail
