#!/usr/bin/env bash
# Installs what is missing, builds Release and runs the main job on its built-in default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
mkdir -p out
./build/app/drivepop simulate --history --out out/simulate.h5
