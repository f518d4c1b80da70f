#pragma once
// oneTBB loops whose hand-offs ThreadSanitizer can see.
//
// Debian's libtbb is not built with -fsanitize=thread: the synchronisation by which its
// scheduler hands a task to a worker thread and back happens inside the library, where TSan
// does not see it, so TSan reports every access to data shared between the caller and a task as
// a race (793 reports in the sweep tests alone). In a ThreadSanitizer build these
// wrappers tell TSan the happens-before edges oneTBB guarantees, and no other: everything before
// the call happens before each body, and each body before the return. Bodies stay unordered
// among themselves, so a race between two of them (two tasks writing one cell, say) is still
// reported. In every other build the annotations are empty and the wrappers are tbb's calls.
// What the annotations cannot reach (oneTBB's own task objects, and a wrapper reading the copy
// of its closure that oneTBB made) is suppressed by top frame in tests/sanitizers/tsan.supp.
// The sweep's pipeline brackets its stages the same way (analysis/src/sweep/sweep.cpp).
#include <cstddef>
#include <utility>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#define DRIVEPOP_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DRIVEPOP_TSAN 1
#endif
#endif

#ifdef DRIVEPOP_TSAN
#include <sanitizer/tsan_interface.h>
#endif

namespace drivepop::engine {

// Happens-before through the address `sync`: what a thread did before tsan_release(sync)
// happens before what any thread does after a later tsan_acquire(sync). No-ops without TSan.
inline void tsan_release([[maybe_unused]] const void* sync) {
#ifdef DRIVEPOP_TSAN
  __tsan_release(const_cast<void*>(sync));
#endif
}
inline void tsan_acquire([[maybe_unused]] const void* sync) {
#ifdef DRIVEPOP_TSAN
  __tsan_acquire(const_cast<void*>(sync));
#endif
}

// The fork and join edges of one parallel loop (two distinct addresses: a body's release at its
// end must not reach another body's start).
class ForkJoinEdges {
 public:
  void fork() const { tsan_release(&fork_); }
  void join() const { tsan_acquire(&join_); }
  // Brackets one body: acquires the fork at construction, releases to the join at destruction
  // (also when the body throws).
  class Body {
   public:
    explicit Body(const ForkJoinEdges& e) : e_(e) { tsan_acquire(&e_.fork_); }
    ~Body() { tsan_release(&e_.join_); }
    Body(const Body&) = delete;
    Body& operator=(const Body&) = delete;

   private:
    const ForkJoinEdges& e_;
  };

 private:
  char fork_ = 0, join_ = 0;
};

// Brackets code that the scheduler runs after the previous bracket on the same address, on
// whatever thread (an invocation of a serial pipeline stage; one stage of one pipeline item):
// what the previous bracket did happens before this one. Acquires at construction, releases at
// destruction (also on an exception).
class HandOff {
 public:
  explicit HandOff(const void* sync) : sync_(sync) { tsan_acquire(sync_); }
  ~HandOff() { tsan_release(sync_); }
  HandOff(const HandOff&) = delete;
  HandOff& operator=(const HandOff&) = delete;

 private:
  const void* sync_;
};

// tbb::parallel_for(first, last, body). (Not named parallel_for: tbb's own unqualified calls
// would find it by argument-dependent lookup on the wrapped body.)
template <class Index, class F>
void parallel_loop(Index first, Index last, const F& body) {
  const ForkJoinEdges edges;
  edges.fork();
  tbb::parallel_for(first, last, [&](Index i) {
    const ForkJoinEdges::Body b(edges);
    body(i);
  });
  edges.join();
}

// tbb::parallel_for(range, body[, partitioner]).
template <class Value, class F, class... Partitioner>
void parallel_loop(const tbb::blocked_range<Value>& range, const F& body,
                   Partitioner&&... partitioner) {
  const ForkJoinEdges edges;
  edges.fork();
  tbb::parallel_for(
      range,
      [&](const tbb::blocked_range<Value>& r) {
        const ForkJoinEdges::Body b(edges);
        body(r);
      },
      std::forward<Partitioner>(partitioner)...);
  edges.join();
}

// A stage of a tbb::parallel_pipeline: calls stage(item...) bracketed as one body of `edges`
// (fork before the pipeline, join after it). `edges` and `stage` must outlive the pipeline.
template <class F>
auto pipeline_stage(const ForkJoinEdges& edges, const F& stage) {
  return [&edges, &stage](auto&&... item) {
    const ForkJoinEdges::Body b(edges);
    return stage(std::forward<decltype(item)>(item)...);
  };
}

}  // namespace drivepop::engine
