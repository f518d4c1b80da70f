#!/usr/bin/env bash
# Soak test (hours; not part of CI). Two parts, each can be run alone (SOAK_PARTS="sweep resume"):
#   sweep   a sweep of >= 1e5 runs (5 x 5 variants x 2000 drivers x 2 replicates = 1e5) with the
#           ASan+UBSan build (scripts/test.sh's build-asan); it must finish, complete = 1, with
#           no sanitizer report.
#   resume  SOAK_LOOPS times (default 20): start a sweep, interrupt it (SIGINT) after a random
#           0.5-5 s, resume it with `drivepop sweep CONFIG --out F --resume` (possibly
#           interrupting the resume as well) until it completes; the final file's /runs and
#           /summary must equal, value for value, those of one uninterrupted sweep of the same
#           configuration (h5diff, ignoring the timing attributes).
# Usage: scripts/soak.sh [BUILD_DIR]   (default build-asan; configured if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
parts=${SOAK_PARTS:-"sweep resume"}
loops=${SOAK_LOOPS:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ ! -x "$build/app/drivepop" ]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_SANITIZE=ON \
    -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 -DDRIVEPOP_BUILD_BENCH=OFF
  cmake --build "$build" -j"$(nproc)" --target drivepop
fi
bin=$PWD/$build/app/drivepop
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp

complete_of() {  # prints the root attribute `complete` of a results file
  /usr/bin/python3 -c 'import sys,h5py; print(int(h5py.File(sys.argv[1],"r").attrs["complete"]))' "$1"
}

same_results() {  # same_results A B: /runs and /summary equal value for value
  h5diff -r "$1" "$2" /runs /runs >/dev/null && { ! h5ls "$1/summary" >/dev/null 2>&1 ||
    h5diff -r "$1" "$2" /summary /summary >/dev/null; }
}

soak_sweep() {
  cat >"$work/big.toml" <<'TOML'
seed = 5
[simulation]
warmup_s = 5.0
duration_s = 20.0
replicates = 2
[population]
n = 2000
[[sweep.axis]]
parameter = "vehicle.speed_ft_per_s"
values = [40.0, 60.0, 80.67, 100.0, 120.0]
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.00045, 0.0009, 0.00135, 0.0018, 0.00225]
TOML
  echo "soak sweep: 25 variants x 2000 drivers x 2 replicates = 100000 runs under ASan+UBSan"
  "$bin" sweep -q "$work/big.toml" --out "$work/big.h5"
  [ "$(complete_of "$work/big.h5")" = 1 ] || { echo "soak sweep: file not complete"; exit 1; }
  echo "soak sweep: ok"
}

soak_resume() {
  cat >"$work/r.toml" <<'TOML'
seed = 9
[simulation]
warmup_s = 5.0
duration_s = 30.0
[population]
n = 400
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.00045, 0.0009, 0.0018, 0.0027]
TOML
  "$bin" sweep -q "$work/r.toml" --out "$work/reference.h5"
  for i in $(seq 1 "$loops"); do
    rm -f "$work/r.h5"
    local args=(sweep -q "$work/r.toml" --out "$work/r.h5" --block-drivers 10)
    local tries=0
    while :; do
      "$bin" "${args[@]}" &
      local pid=$!
      sleep "$(awk -v s="$RANDOM" 'BEGIN { srand(s); printf "%.2f", 0.5 + 4.5 * rand() }')"
      kill -INT "$pid" 2>/dev/null || true
      local rc=0
      wait "$pid" || rc=$?
      [ "$rc" = 0 ] || [ "$rc" = 130 ] || { echo "soak resume: exit status $rc"; exit 1; }
      [ "$rc" = 0 ] && [ "$(complete_of "$work/r.h5")" = 1 ] && break
      # Interrupted before the file existed: start again; otherwise resume it.
      [ -f "$work/r.h5" ] && args=(sweep -q "$work/r.toml" --out "$work/r.h5" --resume)
      tries=$((tries + 1))
      [ "$tries" -lt 200 ] || { echo "soak resume: no progress after 200 resumes"; exit 1; }
    done
    same_results "$work/r.h5" "$work/reference.h5" ||
      { echo "soak resume: loop $i: resumed file differs from the uninterrupted one"; exit 1; }
    echo "soak resume: loop $i ok after $tries resumes"
  done
}

for p in $parts; do "soak_$p"; done
echo "soak: all parts passed"
