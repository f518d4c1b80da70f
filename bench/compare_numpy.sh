#!/bin/sh
# Runs the NumPy peer and `drivepop bench` (same model, same drivers, all cores for drivepop,
# one process for NumPy, which is what a NumPy user gets) one after the other and prints the
# ratio of their driver-steps per second. Usage: bench/compare_numpy.sh [build-dir]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
np_line=$(/usr/bin/python3 "$here/numpy_peer.py" --drivers 2000 --duration 60)
dp_line=$("$build/app/drivepop" bench --runs 2000 --duration 60)
echo "$np_line"
echo "$dp_line"
np_rate=$(echo "$np_line" | sed -n 's/.* = \([0-9.e+]*\) driver-steps\/s.*/\1/p')
dp_rate=$(echo "$dp_line" | sed -n 's/.* = \([0-9.e+]*\) driver-steps\/s.*/\1/p')
/usr/bin/python3 -c "print('drivepop / numpy = %.1f' % ($dp_rate / $np_rate))"
