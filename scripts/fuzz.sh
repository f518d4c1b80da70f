#!/usr/bin/env bash
# Runs every libFuzzer target of tests/fuzz for a bounded effort on its committed seed corpus.
# Usage: scripts/fuzz.sh BUILD_DIR [SECONDS_PER_TARGET]   (BUILD_DIR configured with
# -DDRIVEPOP_FUZZ=ON and clang++-14; scripts/test.sh's asan stage). New inputs go to a scratch
# corpus, not into the committed one; a crash leaves crash-* in the scratch folder and fails.
# Every crash found becomes a regression input under tests/fuzz/regressions/<target>/, which
# this script also replays.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?build dir}
seconds=${2:-60}
# CI bounds each target by a number of inputs (DRIVEPOP_FUZZ_RUNS), not by time, so that its
# effort does not depend on the machine's speed. Even with the fixed seed a run does not repeat
# exactly (measured: two runs of 10^5 inputs end with different coverage; libFuzzer's comparison
# tracing sees addresses), so a crash prints its input in base64 below: CI's log is then enough
# to make it a regression input. DRIVEPOP_FUZZ_RUNS=0 (the default) bounds by SECONDS_PER_TARGET.
runs=${DRIVEPOP_FUZZ_RUNS:-0}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for t in config driver_csv subjects_csv model_file; do
  bin="$build/tests/fuzz/fuzz_$t"
  cmake --build "$build" --target "fuzz_$t" >/dev/null
  mkdir -p "$scratch/$t"
  if [ -d "tests/fuzz/regressions/$t" ] && [ -n "$(ls -A "tests/fuzz/regressions/$t")" ]; then
    "$bin" -runs=0 "tests/fuzz/regressions/$t"/*  # replay: must not crash
  fi
  if [ "$runs" -gt 0 ]; then bound=(-runs="$runs"); else bound=(-max_total_time="$seconds"); fi
  echo "fuzz_$t: ${bound[*]}"
  # A fixed seed (DRIVEPOP_FUZZ_SEED, default 1) keeps CI's run repeatable; set another to explore.
  ASAN_OPTIONS=detect_leaks=0 "$bin" -seed="${DRIVEPOP_FUZZ_SEED:-1}" "${bound[@]}" \
    -max_len=8192 -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$scratch/$t/" \
    "$scratch/$t" "tests/fuzz/corpus/$t" || {
    for f in "$scratch/$t"/crash-* "$scratch/$t"/oom-* "$scratch/$t"/timeout-*; do
      [ -f "$f" ] || continue
      echo "fuzz_$t finding $(basename "$f") (base64; save it under tests/fuzz/regressions/$t/):"
      base64 -w 0 "$f"
      echo
    done
    exit 1
  }
done
