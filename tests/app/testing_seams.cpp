// The test-only drivepop (target drivepop_testing): the shipped program's own code (app/) with
// the library's test seams set from the environment before main runs. The shipped drivepop reads
// none of these variables.
//   DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK=1  a sweep checkpoints after every block
//                                           (analysis::set_checkpoint_interval(0))
//   DRIVEPOP_TEST_IO_DELAY_US=n             sleeps n microseconds at every h5::io_hook_point():
//                                           after every dataset write, before and after every
//                                           flush, after each block a resume has verified, so
//                                           that a kill or a signal lands inside the write path
// The kill, stop and resume tests of tests/app run it (DRIVEPOP_TESTING_BINARY).

#include <chrono>
#include <cstdlib>
#include <string_view>
#include <thread>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/sweep/sweep.hpp"

namespace {

long g_io_delay_us = 0;

void io_delay() {
  std::this_thread::sleep_for(std::chrono::microseconds(g_io_delay_us));
}

// Runs before main (a static initialiser of this program's own object file).
const bool g_seams_set = [] {
  namespace analysis = drivepop::analysis;
  const char* every = std::getenv("DRIVEPOP_TEST_CHECKPOINT_EVERY_BLOCK");
  if (every && std::string_view(every) == "1") analysis::set_checkpoint_interval(0.0);
  if (const char* delay = std::getenv("DRIVEPOP_TEST_IO_DELAY_US")) {
    g_io_delay_us = std::strtol(delay, nullptr, 10);
    if (g_io_delay_us > 0) analysis::h5::set_io_hook(io_delay);
  }
  return true;
}();

}  // namespace
