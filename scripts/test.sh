#!/usr/bin/env bash
# The README's test command: installs what is missing, then runs the test stages, each timed
# (docs/development.md has their measured times):
#   release  Release build (GCC, warnings as errors) with -DDRIVEPOP_MPI=ON (OpenMPI, parallel
#            HDF5) and the whole suite, the distributed sweep's tests (mpi.*: mpirun -np 2|3
#            against the serial sweep) included, longest tests first. One build serves both:
#            a DRIVEPOP_MPI program runs as one process unless a launcher started it, and the
#            serial-HDF5 build is the asan and tsan stages'
#   mpi      a separate -DDRIVEPOP_MPI=ON build of the distributed sweep's tests alone
#            (scripts/test-mpi.sh build-mpi), for running them without the rest
# .ci/run runs this and then the stages that need clang's sanitizers or take longer:
#   asan     clang-14 build with AddressSanitizer + UndefinedBehaviorSanitizer (findings abort)
#            and the libFuzzer targets; the whole suite but the installed-package consumer and
#            the tests labelled slow_in_sanitizers (tests/test_schedule.cmake names the faster
#            test that runs the same code under the sanitizers)
#   mpiasan  the MPI build under AddressSanitizer (clang-14): one 2-rank sweep against the
#            serial one
#   tsan     clang-14 build with ThreadSanitizer; the tests of every parallel loop (regex below).
#            oneTBB's hand-offs are annotated (engine/parallel.hpp), its internals suppressed by
#            top frame (tests/sanitizers/tsan.supp); any other report fails the test
#   fuzz     every libFuzzer target for DRIVEPOP_FUZZ_RUNS inputs (default 200000) on its
#            committed corpus after replaying its regressions (scripts/fuzz.sh; the asan build)
#   tidy     clang-tidy-14 with the committed .clang-tidy on every library and app source; any
#            finding fails the stage (scripts/tidy.py: a unit whose preprocessed text was found
#            clean before is not checked again)
# DRIVEPOP_CI_STAGES selects stages (default: release). Every ctest call has a --timeout,
# and every stage's failure ends the script with a non-zero status. ccache is used when present.
set -euo pipefail
cd "$(dirname "$0")/.."
stages=${DRIVEPOP_CI_STAGES:-"release"}
case " $stages " in
  *" release "* | *" mpi "* | *" mpiasan "*) bash scripts/install-deps.sh --mpi ;;
  *) bash scripts/install-deps.sh ;;
esac

jobs=$(nproc)
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  # Hits across clones in other folders: paths relative to the clone, and the debug builds'
  # working directory left out of the hash.
  export CCACHE_BASEDIR=$PWD CCACHE_NOHASHDIR=1
fi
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
  # A build directory configured without MPI keeps its serial HDF5 in the cache: start it again.
  if [ -f build/CMakeCache.txt ] && ! grep -q '^DRIVEPOP_MPI:BOOL=ON$' build/CMakeCache.txt; then
    rm -f build/CMakeCache.txt
  fi
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDRIVEPOP_WERROR=ON -DDRIVEPOP_MPI=ON \
    "${launcher[@]}"
  cmake --build build -j"$jobs"
  # OpenMPI refuses to run as root (CI containers) unless told; loopback and shared memory only.
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader \
    ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
}

configure_asan() {
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_WERROR=ON \
    -DDRIVEPOP_FUZZ=ON "${clang[@]}" "${no_bench[@]}" "${launcher[@]}"
}

stage_asan() {
  configure_asan
  cmake --build build-asan -j"$jobs"
  # HDF5 keeps free lists until exit (not leaks of ours): tests/sanitizers/lsan.supp.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp \
    ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE 'package|slow_in_sanitizers' \
    --timeout 1500
}

stage_mpiasan() {
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader \
    ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    DRIVEPOP_MPI_TEST_FILTER='^mpi\.SweepMpi\.RanksWriteTheSameBitsAsTheSerialSweep$' \
    DRIVEPOP_MPI_TARGETS="drivepop drivepop_mpi_tests" \
    DRIVEPOP_MPI_CMAKE_ARGS="-DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_SANITIZE=ON ${clang[*]}" \
    bash scripts/test-mpi.sh build-mpi-asan
}

stage_tsan() {
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_WERROR=ON \
    -DDRIVEPOP_SANITIZE_THREAD=ON "${clang[@]}" "${no_bench[@]}" "${launcher[@]}"
  cmake --build build-tsan -j"$jobs" --target drivepop drivepop_analysis_tests drivepop_app_tests \
    drivepop_engine_tests drivepop_population_tests
  # The tests of every parallel loop (each engine::parallel_loop call site has one whose name
  # says it runs on one and two threads or at any thread count): the sweep (threads, blocks,
  # cancellation, resume), the kernel, the fit's bootstrap, the sampler, the predictive check,
  # simulate, the stability map and boundary, the sensitivity study and its indices, the CLI
  # sweeps and Ctrl-C (the thesis reproduction is left out: ~10x slower under TSan, same
  # parallel code).
  # Left out: SweepTorture and SweepCli.SweepKilledAtSeveralPoints (SIGKILLs timed by the
  # file's progress: tests of crash consistency, not of threads, run by the release and asan
  # stages).
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/sanitizers/tsan.supp" \
    ctest --test-dir build-tsan --output-on-failure -j"$jobs" --timeout 1500 \
    -R 'Sweep|Thread|SameSeedSameBits|Interrupt|Cli\.Simulate' \
    -E 'SweepCli\.SweepKilledAtSeveralPoints|SweepTorture'
}

stage_fuzz() {
  [ -d build-asan ] || stage_asan
  DRIVEPOP_FUZZ_RUNS=${DRIVEPOP_FUZZ_RUNS:-200000} bash scripts/fuzz.sh build-asan
}

stage_tidy() {
  [ -f build-asan/compile_commands.json ] || configure_asan
  python3 scripts/tidy.py build-asan "$jobs"
}

stage_mpi() {
  bash scripts/test-mpi.sh build-mpi
}

for s in $stages; do
  timed "$s" "stage_$s"
done
echo "=== stage times: ${timings[*]} (total $SECONDS s) ==="
