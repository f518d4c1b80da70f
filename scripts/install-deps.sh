#!/usr/bin/env bash
# Installs drivepop's build, test and plotting dependencies from Debian 12's packages.
# Idempotent: installs only what is missing; safe to run again. Needs root (or sudo).
#   scripts/install-deps.sh          the serial build (the default, MPI-free)
#   scripts/install-deps.sh --mpi    also OpenMPI and Debian's parallel HDF5 for
#                                    -DDRIVEPOP_MPI=ON (docs/guide/distributed.md)
set -euo pipefail

with_mpi=0
for arg in "$@"; do
  case "$arg" in
    --mpi) with_mpi=1 ;;
    *) echo "install-deps: unknown option '$arg' (only --mpi)" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libtbb-dev libhdf5-dev hdf5-tools
  libboost-dev libboost-random-dev
  libcli11-dev libtomlplusplus-dev
  libpugixml-dev  # analysis/config/opendrive.cpp: OpenDRIVE road files
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-h5py python3-numpy python3-matplotlib python3-xarray python3-h5netcdf
  python3-scipy  # bench/numpy_peer.py (exact discretisation by scipy.linalg.expm)
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-tqdm python3-pandas  # python/
  python3-numba  # bench/numba_peer.py (the Numba peer of bench/compare_numpy.sh)
  linux-perf     # docs/performance.md profiles
  octave liboctave-dev gnuplot-nox fonts-freefont-otf  # examples/read_results.m run in Octave
  clang-14 libclang-rt-14-dev clang-tidy-14 clang-format
  ccache  # scripts/test.sh: a stage or a clone reuses the compiler calls made before
)
if [ "$with_mpi" -eq 1 ]; then
  packages+=(openmpi-bin libopenmpi-dev libhdf5-openmpi-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
