#!/bin/sh
# Runs the NumPy peer and `drivepop bench` (same model, same drivers, all cores for drivepop,
# one process for NumPy, which is what a NumPy user gets) one after the other and prints the
# ratio of their driver-steps per second: wall clock and, because the machine may be shared,
# per CPU-second of the timed loop too (both print their process CPU time, NumPy's BLAS
# threads included). Usage: bench/compare_numpy.sh [build-dir] [double|float]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
precision=${2:-double}
np_line=$(/usr/bin/python3 "$here/numpy_peer.py" --drivers 2000 --duration 60)
dp_line=$("$build/app/drivepop" bench --runs 2000 --duration 60 --precision "$precision")
echo "$np_line"
echo "$dp_line"
field() { echo "$1" | sed -n "s/$2/\1/p"; }
np_rate=$(field "$np_line" '.* = \([0-9.e+]*\) driver-steps\/s.*')
dp_rate=$(field "$dp_line" '.* = \([0-9.e+]*\) driver-steps\/s.*')
np_steps=$(field "$np_line" '[^0-9]*\([0-9]*\) driver-steps in.*')
dp_steps=$(field "$dp_line" '[^0-9]*\([0-9]*\) driver-steps in.*')
np_cpu=$(field "$np_line" '.*(cpu \([0-9.]*\) s.*')
dp_cpu=$(field "$dp_line" '.*(cpu \([0-9.]*\) s.*')
/usr/bin/python3 -c "
np_rate, dp_rate, np_steps, dp_steps, np_cpu, dp_cpu = $np_rate, $dp_rate, $np_steps, $dp_steps, $np_cpu, $dp_cpu
print('drivepop / numpy = %.1f (wall clock)' % (dp_rate / np_rate))
print('per CPU-second: numpy %.3g, drivepop %.3g driver-steps/s, ratio %.1f'
      % (np_steps / np_cpu, dp_steps / dp_cpu, (dp_steps / dp_cpu) / (np_steps / np_cpu)))"
