#!/usr/bin/env bash
# Installs what is missing, builds Release (and installs the Python module), and runs the main
# job on its built-in default: the default population-stability study (docs/guide/sweeps.md)
# into out/results.h5, and its PNG stability maps into out/maps/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
# The Python module (docs/python.md) into /usr/bin/python3's site-packages under /usr/local, when
# it was built (pybind11 and the Python headers found).
if [ -d build/python/drivepop ]; then cmake --install build --component python; fi
mkdir -p out
# --force: a rerun replaces the previous results (only once the new sweep completes).
./build/app/drivepop sweep --force --out out/results.h5
# Debian's python3 has python3-h5py and python3-matplotlib (another python3 may come first).
/usr/bin/python3 examples/plot_stability_maps.py out/results.h5 --outdir out/maps
