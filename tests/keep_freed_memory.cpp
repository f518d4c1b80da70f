// Every test executable keeps freed heap memory for reuse, as the drivepop program does
// (app/main.cpp, keep_freed_memory): glibc would otherwise give the heap's top back to the system
// after each free of a block of about 128 KiB and fault it in again at the next allocation, which
// made the calibration's tests (a Lyapunov solve per loop and evaluation) several times slower.
// Compiled into each test executable outside its unity batches (tests/CMakeLists.txt).
#include <cstdlib>  // defines __GLIBC__ under glibc

#if defined(__GLIBC__)
#include <malloc.h>

namespace {

[[maybe_unused]] const bool kFreedMemoryKept = [] {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  return true;
}();

}  // namespace
#endif
