#!/bin/sh
# Runs the NumPy peer (bench/numpy_peer.py), the Numba peer (bench/numba_peer.py: the same
# model compiled, prange over drivers on every core; skipped with a note if python3-numba is
# missing) and `drivepop bench` side by side, interleaved (NumPy, Numba, drivepop, NumPy, ...),
# ROUNDS times each, and prints every run's rate, the median and best of each side, and the
# ratios of drivepop's medians and bests to each peer's: wall clock (drivepop and Numba on all
# cores, NumPy in one process, which is what a NumPy user gets) and, because the machine may be
# shared, per CPU-second of the timed loop too (all print their process CPU time, NumPy's BLAS
# threads included).
#
# The model on every side: the thesis vehicle at its calibrated defaults, Table 4's drivers
# cycled, driver lag, make-work band-pass, reference drift, the default band-pass noise gust at
# the steering (the same spectrum and the same five noise sources: make-work 2, drift 1, gust 2
# normals a step), exact zero-order-hold discretisation, eq. 5's gates. The peers compute the
# mean squares, SDLP, max |y|, lane exceedance, reversals and divergence; drivepop also the
# field's measures (TLC, filtered SRR, lane departures), so the ratios understate it.
#
# Both sides simulate runs of the same length (DURATION s of simulated time, 10 s of it warm-up,
# dt 0.01 s, the same model and drivers), so their per-driver-step rates compare like with like;
# drivepop runs DP_RUNS of them (default 20000 = 1.2e8 driver-steps, about 0.6 s on two cores)
# so that thread start-up and set-up do not dominate its timing, NumPy NP_DRIVERS (default 2000,
# vectorised across them: 1.2e7 driver-steps, about 2 s). The load average is printed before and
# after: a ratio taken under load is not a quiet-machine ratio.
#
# Usage: bench/compare_numpy.sh [build-dir] [double|float]
# Environment: ROUNDS (3), DURATION (60), NP_DRIVERS (2000), DP_RUNS (20000).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
precision=${2:-double}
rounds=${ROUNDS:-3}
duration=${DURATION:-60}
np_drivers=${NP_DRIVERS:-2000}
dp_runs=${DP_RUNS:-20000}
[ -x "$build/app/drivepop" ] || {
  echo "compare_numpy.sh: $build/app/drivepop not found (build the drivepop target first)" >&2
  exit 2
}
lines=$(mktemp)
trap 'rm -f "$lines"' EXIT
have_numba=1
/usr/bin/python3 -c "import numba" 2>/dev/null || {
  have_numba=0
  echo "compare_numpy.sh: python3-numba is not installed: the Numba peer is skipped"
}
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
i=1
while [ "$i" -le "$rounds" ]; do
  np=$(/usr/bin/python3 "$here/numpy_peer.py" --drivers "$np_drivers" --duration "$duration")
  echo "$np"
  echo "numpy $np" >>"$lines"
  if [ "$have_numba" -eq 1 ]; then
    nb=$(/usr/bin/python3 "$here/numba_peer.py" --drivers "$np_drivers" --duration "$duration")
    echo "$nb"
    echo "numba $nb" >>"$lines"
  fi
  dp=$("$build/app/drivepop" bench --runs "$dp_runs" --duration "$duration" --precision "$precision")
  echo "$dp"
  echo "drivepop $dp" >>"$lines"
  i=$((i + 1))
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$lines" <<'EOF'
import re
import statistics
import sys

pat = re.compile(r"(\d+) driver-steps in ([0-9.]+) s = [0-9.e+]+ driver-steps/s \(cpu ([0-9.]+) s")
runs = {"numpy": [], "numba": [], "drivepop": []}
for line in open(sys.argv[1]):
    side, rest = line.split(" ", 1)
    m = pat.search(rest)
    if not m:
        sys.exit("compare_numpy.sh: cannot read a rate from: " + rest.strip())
    steps, wall, cpu = int(m.group(1)), float(m.group(2)), float(m.group(3))
    runs[side].append((steps / wall, steps / cpu))
stats = {}
for side, r in runs.items():
    if not r:
        continue
    wall = [w for w, _ in r]
    cpu = [c for _, c in r]
    stats[side] = (statistics.median(wall), max(wall), statistics.median(cpu), max(cpu))
    for what, v, k, unit in (("wall", wall, 0, "driver-steps/s"), ("cpu", cpu, 2, "per CPU-second")):
        print("%-8s %-4s %s  median %.3g  best %.3g %s" % (side, what, " ".join("%.3g" % x for x in v),
                                                          stats[side][k], stats[side][k + 1], unit))
d = stats["drivepop"]
for peer in ("numpy", "numba"):
    if peer not in stats:
        continue
    n = stats[peer]
    print("drivepop / %s = %.1f (wall clock, ratio of medians; of bests %.1f)" % (
        peer, d[0] / n[0], d[1] / n[1]))
    print("per CPU-second: %s %.3g, drivepop %.3g driver-steps/s (medians), ratio %.1f "
          "(of bests %.1f)" % (peer, n[2], d[2], d[2] / n[2], d[3] / n[3]))
EOF
