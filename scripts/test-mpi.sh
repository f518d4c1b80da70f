#!/usr/bin/env bash
# The distributed sweep's tests (docs/guide/distributed.md): configures a separate build directory
# with -DDRIVEPOP_MPI=ON (OpenMPI + Debian's parallel HDF5, scripts/install-deps.sh --mpi),
# builds drivepop and drivepop_mpi_tests (the sweep's test files alone, tests/CMakeLists.txt),
# and runs its tests: `mpirun -np 2|3 --oversubscribe` against the serial sweep bit for bit,
# plus the serial sweep, writer, resume and kill tests (the kill torture too) in that build,
# one per core at a time, the longest first (tests/test_schedule.cmake).
#   scripts/test-mpi.sh [BUILD_DIR]     (default: build-mpi)
# DRIVEPOP_MPI_CMAKE_ARGS adds configure options (scripts/test.sh's mpiasan stage: a clang
# AddressSanitizer build); DRIVEPOP_MPI_TARGETS and DRIVEPOP_MPI_TEST_FILTER replace the
# targets built and the tests' regex.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-mpi}
# OpenMPI refuses to run as root (CI containers) unless told; loopback and shared memory only.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
read -r -a extra <<<"${DRIVEPOP_MPI_CMAKE_ARGS:-}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DDRIVEPOP_MPI=ON -DDRIVEPOP_MPI_TESTS_ALONE=ON \
  -DDRIVEPOP_WERROR=ON \
  -DDRIVEPOP_BUILD_BENCH=OFF "${launcher[@]}" "${extra[@]}"
# (CMakeLists.txt fails the configure without a parallel HDF5; this says which one it took.)
grep '^HDF5_C_LIBRARY_hdf5:' "$build/CMakeCache.txt"
read -r -a targets <<<"${DRIVEPOP_MPI_TARGETS:-drivepop drivepop_mpi_tests}"
nice cmake --build "$build" -j2 --target "${targets[@]}"
filter=${DRIVEPOP_MPI_TEST_FILTER:-'^mpi\.'}
ctest --test-dir "$build" -R "$filter" --output-on-failure -j"$(nproc)" --timeout 900
