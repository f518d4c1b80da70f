// Cancellation of long I/O (CancelScope, cancel_point) and the test seam at every write and
// flush (set_io_hook).
#include "drivepop/analysis/io/h5.hpp"

#include <atomic>
#include <functional>
#include <string>

namespace drivepop::analysis::h5 {

namespace {
std::atomic<void (*)()> g_io_hook{nullptr};
}  // namespace

void set_io_hook(void (*hook)()) noexcept {
  g_io_hook.store(hook);
}

void io_hook_point() {
  if (auto* hook = g_io_hook.load()) hook();
}

namespace {
thread_local const std::function<bool()>* t_cancelled = nullptr;
}  // namespace

CancelScope::CancelScope(std::function<bool()> cancelled)
    : cancelled_(std::move(cancelled)), outer_(t_cancelled) {
  t_cancelled = &cancelled_;
}

CancelScope::~CancelScope() {
  t_cancelled = outer_;
}

void cancel_point(std::string_view what) {
  if (t_cancelled && *t_cancelled && (*t_cancelled)()) throw Cancelled(std::string(what));
}

}  // namespace drivepop::analysis::h5
