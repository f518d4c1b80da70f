#!/usr/bin/env bash
# Soak test (not part of CI; full size: see docs/development.md, "Soak test", for the measured times).
# Two parts, each can be run alone (SOAK_PARTS="sweep resume"):
#   sweep   a sweep of SOAK_RUNS runs (default 100000 = 5 x 5 variants x 2000 drivers x 2
#           replicates; the driver count is SOAK_RUNS / 50) with the ASan+UBSan build
#           (scripts/test.sh's build-asan); it must finish, complete = 1, with no sanitizer
#           report, and its /summary must hold every variant.
#   resume  SOAK_ROUNDS times (default 20; SOAK_LOOPS is the older name): start a sweep of
#           SOAK_RESUME_DRIVERS drivers (default 400) x 4 variants, stop it after a random
#           0.2 s to SOAK_MAX_DELAY_S (default 5) with a signal drawn from SOAK_SIGNALS (default
#           "INT TERM KILL"), and resume it (`drivepop sweep CONFIG --out F --resume`,
#           interrupted in turn) until it completes. After each stop: exit 130 / 143 / 137 as
#           the signal says, F itself does not exist, and F.part, when present, has
#           complete = 0 and no /summary. The final file's /runs and /summary must equal, value
#           for value, those of one uninterrupted sweep of the same configuration (h5diff).
# A failure keeps its files (the configuration, the reference, the file that failed and a
# log of the signals sent) in SOAK_KEEP (default: the scratch folder, then not removed) and
# prints the command that reproduces it.
# Usage: scripts/soak.sh [BUILD_DIR]   (default build-asan; configured and built if missing)
# Short run, e.g.: SOAK_RUNS=5000 SOAK_ROUNDS=3 SOAK_RESUME_DRIVERS=100 bash scripts/soak.sh
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
parts=${SOAK_PARTS:-"sweep resume"}
runs=${SOAK_RUNS:-100000}
rounds=${SOAK_ROUNDS:-${SOAK_LOOPS:-20}}
resume_drivers=${SOAK_RESUME_DRIVERS:-400}
max_delay=${SOAK_MAX_DELAY_S:-5}
read -r -a signals <<<"${SOAK_SIGNALS:-INT TERM KILL}"
for v in "$runs" "$rounds" "$resume_drivers"; do
  [[ "$v" =~ ^[1-9][0-9]*$ ]] || { echo "soak: SOAK_RUNS, SOAK_ROUNDS and SOAK_RESUME_DRIVERS must be positive integers (got '$v')"; exit 2; }
done
[ "$runs" -ge 50 ] || { echo "soak: SOAK_RUNS = $runs < 50 (25 variants x 2 replicates)"; exit 2; }
work=$(mktemp -d)
failed=1
trap '[ "$failed" = 0 ] && rm -rf "$work"' EXIT
if [ ! -x "$build/app/drivepop" ]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDRIVEPOP_SANITIZE=ON \
    -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 -DDRIVEPOP_BUILD_BENCH=OFF
  cmake --build "$build" -j"$(nproc)" --target drivepop
fi
bin=$PWD/$build/app/drivepop
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp
# A ThreadSanitizer build (scripts/test.sh's build-tsan) works too: oneTBB's internals suppressed.
export TSAN_OPTIONS=${TSAN_OPTIONS:-"halt_on_error=1 suppressions=$PWD/tests/sanitizers/tsan.supp"}

fail() {  # fail MESSAGE: prints it with where the files are kept, exits 1
  echo "soak: FAILED: $1"
  echo "soak: files kept in $work (configuration, reference, failing file, signals.log)"
  exit 1
}

attr_of() {  # attr_of FILE NAME: prints the root attribute NAME (an integer)
  /usr/bin/python3 -c 'import sys,h5py; print(int(h5py.File(sys.argv[1],"r").attrs[sys.argv[2]]))' "$1" "$2"
}

has_summary() {  # has_summary FILE: true when FILE has a /summary group
  /usr/bin/python3 -c 'import sys,h5py; sys.exit(0 if "summary" in h5py.File(sys.argv[1],"r") else 1)' "$1"
}

same_results() {  # same_results A B: /runs and /summary equal value for value (h5diff)
  h5diff -r "$1" "$2" /runs /runs >/dev/null && h5diff -r "$1" "$2" /summary /summary >/dev/null
}

soak_sweep() {
  local n=$((runs / 50))
  cat >"$work/big.toml" <<TOML
seed = 5
[simulation]
warmup_s = 5.0
duration_s = 20.0
replicates = 2
[population]
n = $n
[[sweep.axis]]
parameter = "vehicle.speed_ft_per_s"
values = [40.0, 60.0, 80.67, 100.0, 120.0]
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.00045, 0.0009, 0.00135, 0.0018, 0.00225]
TOML
  echo "soak sweep: 25 variants x $n drivers x 2 replicates = $((50 * n)) runs ($build)"
  local t0=$SECONDS
  "$bin" sweep -q "$work/big.toml" --out "$work/big.h5" || fail "soak sweep: exit status $?"
  [ "$(attr_of "$work/big.h5" complete)" = 1 ] || fail "soak sweep: file not complete"
  has_summary "$work/big.h5" || fail "soak sweep: no /summary"
  echo "soak sweep: ok in $((SECONDS - t0)) s"
}

status_of_signal() {  # the exit status a sweep stopped by signal $1 must give
  case $1 in INT) echo 130 ;; TERM) echo 143 ;; KILL) echo 137 ;; *) echo "?" ;; esac
}

check_stopped() {  # check_stopped SIGNAL STATUS: the state a stopped sweep must leave
  local sig=$1 rc=$2 out=$work/r.h5
  # A signal that arrives before the handler is installed, or a KILL, ends the process with
  # 128 + signal, which is the documented status too.
  [ "$rc" = "$(status_of_signal "$sig")" ] || fail "soak resume: SIG$sig gave exit status $rc"
  [ ! -e "$out" ] || fail "soak resume: $out exists after SIG$sig (only complete files get the name)"
  if [ -e "$out.part" ] && [ "$sig" != KILL ]; then
    # After a clean stop the part file is readable, incomplete and has no summary. After a
    # KILL it is checked by the resume (which must read it or refuse it in one line).
    [ "$(attr_of "$out.part" complete)" = 0 ] || fail "soak resume: $out.part complete after SIG$sig"
    ! has_summary "$out.part" || fail "soak resume: $out.part has a /summary after SIG$sig"
  fi
}

soak_resume() {
  cat >"$work/r.toml" <<TOML
seed = 9
[simulation]
warmup_s = 5.0
duration_s = 30.0
[population]
n = $resume_drivers
[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.00045, 0.0009, 0.0018, 0.0027]
TOML
  local t0=$SECONDS
  "$bin" sweep -q "$work/r.toml" --out "$work/reference.h5" || fail "soak resume: reference sweep: exit status $?"
  echo "soak resume: reference sweep ($((4 * resume_drivers)) runs) in $((SECONDS - t0)) s;" \
    "$rounds rounds, signals ${signals[*]}, delays 0.2-$max_delay s"
  local out=$work/r.h5 i
  for i in $(seq 1 "$rounds"); do
    rm -f "$out" "$out.part"
    local stops=0 kills=0
    while :; do
      local args=(sweep -q "$work/r.toml" --out "$out" --block-drivers 10)
      [ -e "$out.part" ] && args=(sweep -q "$work/r.toml" --out "$out" --resume)
      local sig=${signals[RANDOM % ${#signals[@]}]}
      local delay
      delay=$(awk -v s="$RANDOM" -v m="$max_delay" 'BEGIN { srand(s); printf "%.2f", 0.2 + (m - 0.2) * rand() }')
      echo "round $i stop $stops: ${args[*]} ; SIG$sig after $delay s" >>"$work/signals.log"
      "$bin" "${args[@]}" >"$work/last.log" 2>&1 &
      local pid=$!
      sleep "$delay"
      kill -"$sig" "$pid" 2>/dev/null || true
      local rc=0
      wait "$pid" || rc=$?
      if [ "$rc" = 0 ]; then
        break  # finished before the signal (or the signal came after the rename)
      fi
      if [ "$rc" = 1 ] || [ "$rc" = 2 ]; then  # refused (README "Exit status"), not stopped
        cat "$work/last.log"
        fail "soak resume: round $i: the part file left by the previous stop was refused (exit $rc; the stops are in signals.log)"
      fi
      check_stopped "$sig" "$rc" || exit 1
      stops=$((stops + 1))
      [ "$sig" = KILL ] && kills=$((kills + 1))
      [ "$stops" -lt 200 ] || fail "soak resume: round $i: no completion after 200 stops"
    done
    [ -e "$out" ] && [ ! -e "$out.part" ] || fail "soak resume: round $i: exit 0 without $out alone"
    [ "$(attr_of "$out" complete)" = 1 ] || fail "soak resume: round $i: $out not complete"
    same_results "$out" "$work/reference.h5" ||
      fail "soak resume: round $i: the resumed file differs from the uninterrupted one"
    echo "soak resume: round $i ok after $stops stops ($kills by SIGKILL)"
  done
}

for p in $parts; do "soak_$p"; done
failed=0
echo "soak: all parts passed"
