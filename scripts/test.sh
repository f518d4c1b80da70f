#!/usr/bin/env bash
# Installs what is missing, then runs the CI stages, each timed (docs/development.md):
#   release  Release build (GCC, warnings as errors) and the whole suite
#   asan     clang-14 build with AddressSanitizer + UndefinedBehaviorSanitizer (findings abort)
#            and the libFuzzer targets; the whole suite except the installed-package consumer
#   tsan     clang-14 build with ThreadSanitizer; the parallel tests (regex below). oneTBB's
#            hand-offs are annotated (engine/parallel.hpp), its internals suppressed by top frame
#            (tests/sanitizers/tsan.supp); any other report fails the test
#   fuzz     every libFuzzer target for DRIVEPOP_FUZZ_RUNS inputs (default 200000) on its
#            committed corpus after replaying its regressions (scripts/fuzz.sh; the asan build)
#   tidy     clang-tidy-14 with the committed .clang-tidy on every library and app source; any
#            finding fails the stage
#   mpi      a -DDRIVEPOP_MPI=ON build (OpenMPI, parallel HDF5: install-deps.sh --mpi) and the
#            distributed sweep's tests, mpirun -np 2|3 against the serial sweep (scripts/test-mpi.sh)
# DRIVEPOP_CI_STAGES selects stages (default: release mpi asan fuzz tsan tidy); each stage's
# measured time is in docs/development.md, "Stage times". ccache is used when present.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh

stages=${DRIVEPOP_CI_STAGES:-"release mpi asan fuzz tsan tidy"}
jobs=$(nproc)
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
clang=(-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14)
no_bench=(-DDRIVEPOP_BUILD_BENCH=OFF)
timings=()

timed() {  # timed NAME COMMAND...: runs it, records the wall time
  local name=$1 t0=$SECONDS
  shift
  echo "=== stage $name ==="
  "$@"
  timings+=("$name $((SECONDS - t0)) s")
  echo "=== stage $name: $((SECONDS - t0)) s ==="
}

stage_release() {
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDRIVEPOP_WERROR=ON "${launcher[@]}"
  cmake --build build -j"$jobs"
  ctest --test-dir build --output-on-failure -j"$jobs"
}

stage_asan() {
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_WERROR=ON \
    -DDRIVEPOP_FUZZ=ON "${clang[@]}" "${no_bench[@]}" "${launcher[@]}"
  cmake --build build-asan -j"$jobs"
  # HDF5 keeps free lists until exit (not leaks of ours): tests/sanitizers/lsan.supp.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp \
    ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE package --timeout 1500
}

stage_tsan() {
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_WERROR=ON \
    -DDRIVEPOP_SANITIZE_THREAD=ON "${clang[@]}" "${no_bench[@]}" "${launcher[@]}"
  cmake --build build-tsan -j"$jobs" --target drivepop drivepop_analysis_tests drivepop_app_tests \
    drivepop_engine_tests drivepop_population_tests
  # The parallel paths: the sweep (threads, blocks, cancellation, results independent of the
  # thread count), the kernel on one and two threads, the threaded fit and sampler, the CLI
  # sweeps and Ctrl-C (the thesis reproduction is left out: ~10x slower under TSan, same
  # parallel code).
  # Left out: the two CLI tests that stop a sweep at fixed delays (SIGINT 1 s after the part
  # file appears; SIGKILL at 150 and 600 ms): under TSan's slowdown the stop comes before the
  # first block is written and they fail on timing, not on a race. The same stop and resume code
  # runs under TSan in Sweep.Cancelled*, Sweep.Resumed* and Interrupt.SecondCtrlCEndsAtOnce.
  # Also left out: SweepTorture (SIGKILLs timed by the file's progress; a test of crash
  # consistency, not of threads, run by the release and asan stages).
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/sanitizers/tsan.supp" \
    ctest --test-dir build-tsan --output-on-failure -j"$jobs" --timeout 1500 \
    -R 'Sweep|Threads|SameSeedSameBits|Interrupt' \
    -E 'SweepCli\.(InterruptLeaves|SweepKilledAtSeveralPoints)|SweepTorture'
}

stage_fuzz() {
  [ -d build-asan ] || stage_asan
  DRIVEPOP_FUZZ_RUNS=${DRIVEPOP_FUZZ_RUNS:-200000} bash scripts/fuzz.sh build-asan
}

stage_tidy() {
  [ -f build-asan/compile_commands.json ] || cmake -S . -B build-asan -DDRIVEPOP_FUZZ=ON "${clang[@]}" "${no_bench[@]}"
  # Every finding is an error (.clang-tidy: WarningsAsErrors '*'): clang-tidy exits non-zero,
  # xargs with 123, and the stage fails.
  find engine/src population/src analysis/src app -name '*.cpp' -print0 |
    xargs -0 -n 1 -P "$jobs" clang-tidy-14 -p build-asan --quiet \
      --extra-arg=-Wno-unknown-warning-option
}

stage_mpi() {
  bash scripts/install-deps.sh --mpi
  bash scripts/test-mpi.sh build-mpi
}

for s in $stages; do
  timed "$s" "stage_$s"
done
echo "=== stage times: ${timings[*]} (total $SECONDS s) ==="
